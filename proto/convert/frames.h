#pragma once

/// @file
/// Wire frames and images <-> engine frames (semmap::RgbdFrame): colour as
/// CV_8UC3 RGB, depth as CV_32FC1 metres with invalid = 0. Everything from a
/// client is validated, and every failure is kInvalidArgument with a message
/// that names the field and the offending value, e.g.
/// "frame.depth: RAW_U16 data is 1000 bytes, expected 640x480x2 = 614400".
/// Also the error forms of the per-frame replies (FrameAck, LabelResult).
///
/// Stateless free functions, thread safe. They never throw: OpenCV decoder
/// exceptions are caught and reported as kInvalidArgument.

#include <cstdint>
#include <string_view>

#include <opencv2/core.hpp>

#include "convert/geometry.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"
#include "semmap/core/status.h"
#include "semmap/v1/mapping_service.pb.h"
#include "semmap/v1/types.pb.h"

namespace semmap::convert {

/// What frameFromProto accepts.
struct FrameOptions {
  DepthRange depth_range;    ///< depth outside becomes invalid (0)
  bool require_pose = true;  ///< fusion needs T_W_C; batch labelling does not
  Status validate() const { return depth_range.validate(); }
};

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

// ------------------------------------------------------ per-frame replies

/// The ack of a frame that was not fused: its sequence, code and message.
v1::FrameAck frameErrorAck(std::uint64_t sequence, const Status& status);
/// The result of a batch frame that was not labelled.
v1::LabelResult labelErrorResult(int index, const Status& status);

}  // namespace semmap::convert
