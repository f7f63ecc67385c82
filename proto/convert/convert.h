#pragma once

/// @file
/// The one translation layer between the wire types (semmap.v1 protobuf) and
/// engine types (semmap::RgbdFrame, PinholeCamera, poses, class tables).
/// Everything arriving from a client is validated here, and every failure is
/// kInvalidArgument (or kResourceExhausted for size limits) with a message
/// that names the field and the offending value, e.g.
/// "frame.depth: RAW_U16 data is 1000 bytes, expected 640x480x2 = 614400".
///
/// Stateless free functions; all thread safe. They never throw: OpenCV
/// decoder exceptions are caught and reported as kInvalidArgument.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"
#include "semmap/core/status.h"
#include "semmap/v1/mapping_service.pb.h"
#include "semmap/v1/types.pb.h"

namespace semmap::convert {

/// The argmax value for "no prediction" in Labelling.argmax.
inline constexpr std::uint16_t kNoPrediction = 0xFFFF;

/// What frameFromProto accepts.
struct FrameOptions {
  DepthRange depth_range;    ///< depth outside becomes invalid (0)
  bool require_pose = true;  ///< fusion needs T_W_C; batch labelling does not
  Status validate() const { return depth_range.validate(); }
};

// ------------------------------------------------------------ geometry

/// `field` prefixes error messages ("frame.intrinsics").
Result<PinholeCamera> cameraFromProto(const v1::CameraIntrinsics& intrinsics,
                                      std::string_view field);
void cameraToProto(const PinholeCamera& camera, v1::CameraIntrinsics* out);

/// Rejects non-finite values and quaternions off unit norm by more than
/// kQuaternionNormTolerance; a missing rotation (all zero) is rejected too.
Result<Eigen::Isometry3d> poseFromProto(const v1::Pose& pose, std::string_view field);
void poseToProto(const Eigen::Isometry3d& T, v1::Pose* out);

Eigen::Vector3d vecFromProto(const v1::Vec3& v);
void vecToProto(const Eigen::Vector3d& v, v1::Vec3* out);
/// kInvalidArgument for non-finite components.
Result<Eigen::Vector3d> finiteVecFromProto(const v1::Vec3& v, std::string_view field);

// ------------------------------------------------------------- images

/// Decodes to CV_8UC3 RGB; checks the declared size against the data.
Result<cv::Mat> colorFromProto(const v1::ColorImage& image, std::string_view field);
/// Decodes to CV_32FC1 metres with invalid = 0.
Result<cv::Mat> depthFromProto(const v1::DepthImage& image, const DepthRange& range,
                               std::string_view field);

/// `rgb` must be CV_8UC3 RGB. kInternal when encoding fails.
Status colorToProto(const cv::Mat& rgb, v1::ColorImage::Encoding encoding, v1::ColorImage* out);
/// `depth_m` must be CV_32FC1 metres; `units_per_m` is used by the U16
/// encodings (depth beyond 65535 units becomes 0 = invalid).
Status depthToProto(const cv::Mat& depth_m, v1::DepthImage::Encoding encoding, double units_per_m,
                    v1::DepthImage* out);

// ------------------------------------------------------------- frames

/// Converts and validates a whole frame: both images present and decodable,
/// colour and depth the same size, intrinsics the same size as the images,
/// pose present and valid (when required).
Result<RgbdFrame> frameFromProto(const v1::Frame& frame, const FrameOptions& options);

/// Encodes an engine frame (colour, depth, camera, pose if any).
Status frameToProto(const RgbdFrame& frame, v1::ColorImage::Encoding color_encoding,
                    v1::DepthImage::Encoding depth_encoding, double depth_units_per_m,
                    v1::Frame* out);

// ---------------------------------------------------------- labellings

/// Per-pixel class probabilities of one frame: pixel-major float32
/// (`num_classes` values for pixel 0, then pixel 1, ...). A pixel whose
/// values are all zero has no prediction. Owns its data; move-only by
/// convention of the callers (copies are allowed but large).
struct ClassProbabilities {
  int width = 0;
  int height = 0;
  int num_classes = 0;
  std::vector<float> data;

  std::size_t pixelCount() const { return static_cast<std::size_t>(width) * height; }
  std::span<const float> pixel(std::size_t i) const {
    return {data.data() + i * num_classes, static_cast<std::size_t>(num_classes)};
  }
  /// kInvalidArgument unless data.size() == width*height*num_classes.
  Status validate() const;
};

/// Fills `out` in the requested form. LABELLING_FLOAT whose payload would
/// exceed `max_bytes` returns kResourceExhausted (ask for QUANTISED);
/// `max_bytes` == 0 means no limit.
Status labellingToProto(const ClassProbabilities& probabilities, v1::LabellingForm form,
                        std::size_t max_bytes, v1::Labelling* out);
/// The same from borrowed pixel-major data (no copy of the input).
Status labellingToProto(int width, int height, int num_classes,
                        std::span<const float> probabilities, v1::LabellingForm form,
                        std::size_t max_bytes, v1::Labelling* out);

/// An ARGMAX labelling from a label image (CV_16UC1, kIgnoreLabel = none,
/// which is also kNoPrediction) and its confidence (CV_32FC1 in [0,1]).
Status argmaxLabellingToProto(const cv::Mat& labels, const cv::Mat& confidence, int num_classes,
                              v1::Labelling* out);

/// The client-side view of a Labelling: argmax as CV_16UC1 (kNoPrediction
/// where none), confidence as CV_32FC1 in [0,1], and the probabilities when
/// the form carried them (dequantised for QUANTISED).
struct DecodedLabelling {
  cv::Mat argmax;
  cv::Mat confidence;
  ClassProbabilities probabilities;  ///< empty for ARGMAX
};
/// kInvalidArgument when byte counts do not match the declared sizes.
Result<DecodedLabelling> labellingFromProto(const v1::Labelling& labelling);

// ------------------------------------------------------------ classes

void classTableToProto(const ClassTable& table,
                       google::protobuf::RepeatedPtrField<v1::ClassInfo>* out);
Result<ClassTable> classTableFromProto(const google::protobuf::RepeatedPtrField<v1::ClassInfo>& in);

// ------------------------------------------------------------- status

/// Canonical code number for in-message error fields (FrameAck.code).
inline std::int32_t codeToProto(StatusCode code) {
  return static_cast<std::int32_t>(code);
}
/// The inverse; unknown numbers become kUnknown.
StatusCode codeFromProto(std::int32_t code);

}  // namespace semmap::convert
