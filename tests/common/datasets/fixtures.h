#pragma once
// Small synthetic frames and files for the reader tests, written at test
// time (no committed fixtures).

#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"

namespace semmap::testing {

inline constexpr int kFixtureWidth = 8;
inline constexpr int kFixtureHeight = 6;

/// An 8x6 frame whose pixel values depend on `seed`: colour gradient, depth
/// 0.5..2.5 m on a 1/5000 m grid with one invalid pixel, labels cycling over
/// `num_classes` with one ignore pixel, instances cycling over 0..3, and a
/// pose (rotation about a tilted axis) when `with_pose`.
RgbdFrame makeFrame(int seed, double timestamp_s, int num_classes = 3, bool with_pose = true);

/// A class table {background, a, b, ...} with `num_classes` classes.
ClassTable makeClasses(int num_classes = 3);

/// Writes `text` to `path`, creating parents.
void writeText(const std::filesystem::path& path, const std::string& text);
/// Writes an image with cv::imwrite (BGR order for colour), creating parents.
void writePng(const std::filesystem::path& path, const cv::Mat& image);
/// uint16 image filled with `value`.
cv::Mat u16(int width, int height, int value);

}  // namespace semmap::testing
