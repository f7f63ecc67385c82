#pragma once
// Helpers shared by the dataset readers and the writer (private to
// common/src/datasets). Every function returns a Status naming the file.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"

namespace semmap::datasets_internal {

/// The whole file as text; kNotFound when it cannot be opened.
Result<std::string> readTextFile(const std::string& path);

/// Whitespace-separated fields of `line` after stripping a `#` comment.
std::vector<std::string> fieldsOf(std::string_view line);

/// Splits text into lines (handles \r\n).
std::vector<std::string> linesOf(const std::string& text);

bool isFile(const std::filesystem::path& path);
bool isDirectory(const std::filesystem::path& path);

/// Colour image as CV_8UC3 RGB (files hold BGR for OpenCV; grey is expanded).
Result<cv::Mat> readColorRgb(const std::string& path);
/// A uint16 depth PNG in metres with `units_per_m`; a non-16-bit file is an
/// error naming the file (8-bit depth would silently lose range).
Result<cv::Mat> readDepthU16(const std::string& path, double units_per_m, const DepthRange& range);
/// Raw single-channel 8- or 16-bit image (labels, instances).
Result<cv::Mat> readSingleChannel(const std::string& path, std::string_view what);
/// `raw` (CV_8UC1 or CV_16UC1) widened to CV_16UC1.
cv::Mat toU16(const cv::Mat& raw);

/// kInvalidArgument "<path>: <what> is WxH but <other> is WxH".
Status checkSameSize(const cv::Mat& image, const cv::Mat& reference, const std::string& path,
                     std::string_view what, std::string_view reference_what);

std::string sizeText(const cv::Mat& image);
std::string sizeText(int width, int height);

/// Natural order: digit runs compare as numbers ("learn2" < "learn10").
bool naturalLess(const std::string& a, const std::string& b);

}  // namespace semmap::datasets_internal
