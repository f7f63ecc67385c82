#pragma once

/// @file
/// Per-pixel labellings on the wire (v1::Labelling: argmax, confidence and,
/// by form, the class probabilities quantised or as float32) <-> the
/// engine's one labelling type, ClassProbabilityImage. "No prediction" is
/// kNoPrediction in argmax, which is the engine's kIgnoreLabel.
///
/// Stateless free functions, thread safe, never throw.

#include <cstddef>
#include <cstdint>

#include <opencv2/core.hpp>

#include "semmap/camera/class_probability_image.h"
#include "semmap/core/result.h"
#include "semmap/core/status.h"
#include "semmap/v1/types.pb.h"

namespace semmap::convert {

/// The argmax value for "no prediction" in Labelling.argmax.
inline constexpr std::uint16_t kNoPrediction = 0xFFFF;

/// Encodes a labelling in the requested form: its argmax and confidence as
/// they are (nothing is recomputed), plus the probabilities quantised
/// (QUANTISED) or verbatim (FLOAT). LABELLING_FLOAT whose payload would
/// exceed `max_bytes` returns kResourceExhausted (ask for QUANTISED);
/// `max_bytes` == 0 means no limit. kInvalidArgument when the sizes of
/// probabilities, labels and confidence do not match.
Status labellingToProto(const ClassProbabilityImage& labelling, v1::LabellingForm form,
                        std::size_t max_bytes, v1::Labelling* out);

/// Bytes a Labelling of `form` carries for width x height pixels of
/// `num_classes` classes (argmax 2 + confidence 1 per pixel, plus C bytes for
/// QUANTISED or 4C for FLOAT), so a reply that cannot fit is refused before
/// it is computed. 0 for LABELLING_NONE; unknown forms count as ARGMAX.
std::uint64_t labellingPayloadBytes(std::uint64_t width, std::uint64_t height, int num_classes,
                                    v1::LabellingForm form);

/// An ARGMAX labelling from a label image (CV_16UC1, kIgnoreLabel = none,
/// which is also kNoPrediction) and its confidence (CV_32FC1 in [0,1]).
Status argmaxLabellingToProto(const cv::Mat& labels, const cv::Mat& confidence, int num_classes,
                              v1::Labelling* out);

/// The client-side view of a Labelling, in the engine's one labelling type:
/// labels (kNoPrediction where none), confidence dequantised to [0,1], the
/// probabilities when the form carried them (dequantised for QUANTISED,
/// empty for ARGMAX and NONE), no prior. kInvalidArgument when byte counts
/// do not match the declared sizes.
Result<ClassProbabilityImage> labellingFromProto(const v1::Labelling& labelling);

/// The form a reply uses when the request left it unset: ARGMAX.
inline v1::LabellingForm formOrArgmax(v1::LabellingForm requested) {
  return requested == v1::LABELLING_NONE ? v1::LABELLING_ARGMAX : requested;
}

}  // namespace semmap::convert
