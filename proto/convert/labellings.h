#pragma once

/// @file
/// Per-pixel labellings on the wire (v1::Labelling: argmax, confidence and,
/// by form, the class probabilities quantised or as float32) <-> engine
/// class probabilities. "No prediction" is kNoPrediction in argmax, which is
/// the engine's kIgnoreLabel.
///
/// Stateless free functions, thread safe, never throw.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/core/result.h"
#include "semmap/core/status.h"
#include "semmap/v1/types.pb.h"

namespace semmap::convert {

/// The argmax value for "no prediction" in Labelling.argmax.
inline constexpr std::uint16_t kNoPrediction = 0xFFFF;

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

/// The form a reply uses when the request left it unset: ARGMAX.
inline v1::LabellingForm formOrArgmax(v1::LabellingForm requested) {
  return requested == v1::LABELLING_NONE ? v1::LABELLING_ARGMAX : requested;
}

}  // namespace semmap::convert
