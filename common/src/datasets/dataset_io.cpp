#include "dataset_io.h"

#include <cctype>
#include <fstream>
#include <sstream>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace semmap::internal {

Result<std::string> readTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return notFoundError("cannot open " + path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return dataLossError("error while reading " + path);
  return buffer.str();
}

std::vector<std::string> fieldsOf(std::string_view line) {
  if (auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
  std::vector<std::string> fields;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    std::size_t j = i;
    while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
    if (j > i) fields.emplace_back(line.substr(i, j - i));
    i = j;
  }
  return fields;
}

std::vector<std::string> linesOf(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(std::move(line));
  }
  return lines;
}

bool isFile(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

bool isDirectory(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_directory(path, ec);
}

Result<cv::Mat> readColorRgb(const std::string& path) {
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat bgr, readImage(path, cv::IMREAD_COLOR));
  try {
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    return rgb;
  } catch (const cv::Exception& e) {
    return invalidArgumentError("cannot convert colour image " + path + ": " + e.what());
  }
}

Result<cv::Mat> readDepthU16(const std::string& path, double units_per_m, const DepthRange& range) {
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat raw, readImage(path, cv::IMREAD_UNCHANGED));
  if (raw.type() != CV_16UC1) {
    return invalidArgumentError("depth image " + path + " must be 16-bit single-channel, got " +
                                std::to_string(raw.channels()) + " channel(s) of " +
                                std::to_string(8 * raw.elemSize1()) + " bit");
  }
  auto depth = depthFromU16(raw, units_per_m, range);
  if (!depth.isOk()) return depth.status().withContext(path);
  return depth;
}

Result<PinholeCamera> documentedCameraForDepth(const PinholeCamera& documented,
                                               const std::string& depth_path, double units_per_m,
                                               const DepthRange& range) {
  SEMMAP_ASSIGN_OR_RETURN(const cv::Mat first, readDepthU16(depth_path, units_per_m, range));
  auto scaled = documented.scaled(first.cols, first.rows);
  if (!scaled.isOk()) return scaled.status().withContext(depth_path);
  return *scaled;
}

Result<PinholeCamera> kinectDefaultCamera() {
  return PinholeCamera::create(640, 480, 525.0, 525.0, 319.5, 239.5);
}

Result<cv::Mat> readSingleChannel(const std::string& path, std::string_view what) {
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat raw, readImage(path, cv::IMREAD_UNCHANGED));
  if (raw.type() != CV_8UC1 && raw.type() != CV_16UC1) {
    return invalidArgumentError(std::string(what) + " image " + path +
                                " must be 8- or 16-bit single-channel, got " +
                                std::to_string(raw.channels()) + " channel(s) of " +
                                std::to_string(8 * raw.elemSize1()) + " bit");
  }
  return raw;
}

cv::Mat toU16(const cv::Mat& raw) {
  if (raw.type() == CV_16UC1) return raw;
  cv::Mat out;
  raw.convertTo(out, CV_16UC1);
  return out;
}

std::string sizeText(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}
std::string sizeText(const cv::Mat& image) {
  return sizeText(image.cols, image.rows);
}

Status checkSameSize(const cv::Mat& image, const cv::Mat& reference, const std::string& path,
                     std::string_view what, std::string_view reference_what) {
  if (image.size() == reference.size()) return okStatus();
  return invalidArgumentError(path + ": " + std::string(what) + " is " + sizeText(image) + " but " +
                              std::string(reference_what) + " is " + sizeText(reference));
}

bool naturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool db = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (da && db) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      // Compare digit runs as numbers without overflow: strip leading zeros,
      // then longer is larger, then lexicographic.
      std::size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      const std::string_view na(a.data() + is, ie - is), nb(b.data() + js, je - js);
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      if ((ie - i) != (je - j)) return (ie - i) < (je - j);
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return (a.size() - i) < (b.size() - j);
}

Result<cv::Mat> readDepthForCamera(const std::string& path, double units_per_m,
                                   const DepthRange& range, const PinholeCamera& camera,
                                   const std::string& camera_says) {
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat depth_m, readDepthU16(path, units_per_m, range));
  if (depth_m.cols != camera.width() || depth_m.rows != camera.height()) {
    std::string message = path;
    message += ": depth image is " + sizeText(depth_m);
    message += " but " + camera_says + " " + sizeText(camera.width(), camera.height());
    return invalidArgumentError(message);
  }
  return depth_m;
}

Result<cv::Mat> readColorForDepth(const std::string& path, const cv::Mat& depth_m,
                                  const std::string& depth_path) {
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat color, readColorRgb(path));
  SEMMAP_RETURN_IF_ERROR(
      checkSameSize(color, depth_m, path, "colour image", "depth image " + depth_path));
  return color;
}

Result<cv::Mat> readSingleChannelForDepth(const std::string& path, std::string_view what,
                                          const cv::Mat& depth_m) {
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat raw, readSingleChannel(path, what));
  SEMMAP_RETURN_IF_ERROR(
      checkSameSize(raw, depth_m, path, std::string(what) + " image", "depth image"));
  return raw;
}

Result<cv::Mat> readLabelsForDepth(const std::string& path, const ClassTable& table,
                                   const cv::Mat& depth_m) {
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat raw, readSingleChannelForDepth(path, "label", depth_m));
  return labelsFromFile(raw, table, path);
}

Result<cv::Mat> readInstancesForDepth(const std::string& path, const cv::Mat& depth_m) {
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat raw, readSingleChannelForDepth(path, "instance", depth_m));
  return toU16(raw);
}

std::string frameIndexMessage(const std::string& dir, std::size_t index, std::size_t count) {
  std::string message = dir;
  message += ": frame index " + std::to_string(index);
  message += " out of range (" + std::to_string(count) + " frames)";
  return message;
}

}  // namespace semmap::internal
