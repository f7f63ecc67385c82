#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"

namespace semmap {

/// Valid depth limits. Depth outside [min_depth_m, max_depth_m], 0, NaN and
/// inf become invalid (SPEC §1).
struct DepthRange {
  static constexpr float kDefaultMinDepthM = 0.1f;
  static constexpr float kDefaultMaxDepthM = 10.0f;
  float min_depth_m = kDefaultMinDepthM;
  float max_depth_m = kDefaultMaxDepthM;
  Status validate() const;
};

/// The one internal marker for invalid depth. 0 (not NaN) so integral images
/// can sum depth without masking, and comparisons stay well defined.
inline constexpr float kInvalidDepth = 0.0f;

inline bool isValidDepth(float depth_m) {
  return depth_m > 0.0f;
}

/// One RGB-D observation. Images are cv::Mat with fixed types:
///   color   CV_8UC3, RGB order (not OpenCV's BGR: readers convert),
///   depth_m CV_32FC1 metres, kInvalidDepth (0) where invalid,
///   labels  CV_16UC1 ClassId per pixel, kIgnoreLabel where unlabelled; empty
///           when the frame has no labels,
///   instances CV_16UC1 instance id, 0 = none; empty when absent.
/// All non-empty images have the camera's size. Labels and depth share the
/// depth camera's pixel grid. cv::Mat shares buffers on copy: use clone() to
/// own a deep copy.
struct RgbdFrame {
  std::string name;  ///< frame id for messages, e.g. "frame-000012" or "learn3"
  double timestamp_s = 0.0;
  cv::Mat color;
  cv::Mat depth_m;
  cv::Mat labels;
  cv::Mat instances;
  PinholeCamera camera;
  std::optional<Eigen::Isometry3d> T_W_C;  ///< camera → world; absent in unposed sets

  int width() const { return depth_m.cols; }
  int height() const { return depth_m.rows; }
  bool hasLabels() const { return !labels.empty(); }

  /// Checks types, sizes against each other and the camera, and the pose.
  Status validate() const;
  RgbdFrame clone() const;
  /// A frame of `camera`'s size with all four images allocated in the types
  /// above, their pixels uninitialised: for code that writes every pixel.
  /// No name, timestamp or pose.
  static RgbdFrame allocate(const PinholeCamera& camera);
};

/// uint16 depth (CV_16UC1) with `units_per_m` (1000 for mm, 5000 for TUM)
/// into metres with invalid = kInvalidDepth.
Result<cv::Mat> depthFromU16(const cv::Mat& raw, double units_per_m, const DepthRange& range = {});
/// float32 metres (CV_32FC1), NaN/inf/out-of-range → kInvalidDepth.
Result<cv::Mat> depthFromFloat(const cv::Mat& raw_m, const DepthRange& range = {});
/// Metres to uint16 with `units_per_m`; invalid and unrepresentable → 0.
cv::Mat depthToU16(const cv::Mat& depth_m, double units_per_m);

/// Raw label-file values (CV_8UC1 or CV_16UC1) to ClassIds through `table`;
/// kInvalidArgument naming `source` and the first unknown value.
Result<cv::Mat> labelsFromFile(const cv::Mat& raw, const ClassTable& table,
                               const std::string& source);
/// ClassIds to file values: CV_8UC1 when every value fits, else CV_16UC1.
cv::Mat labelsToFile(const cv::Mat& labels, const ClassTable& table);

/// Reads an image with OpenCV, converting exceptions and empty results into
/// a Status naming the file. `flags` as cv::imread.
Result<cv::Mat> readImage(const std::string& path, int flags);
/// Writes an image; kInternal naming the file on failure.
Status writeImage(const std::string& path, const cv::Mat& image);

}  // namespace semmap
