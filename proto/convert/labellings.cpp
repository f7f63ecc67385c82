#include "convert/labellings.h"

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "convert/internal.h"
#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/class_table.h"

namespace semmap::convert {

using internal::quantise;
using internal::sizeText;

namespace {

// Sizes only: the values are the producer's (the labellers, the map's
// views), and LabelBatch encodes frames the map never sees.
Status checkLabellingSizes(const ClassProbabilityImage& l) {
  const std::size_t n = static_cast<std::size_t>(std::max(0, l.width)) *
                        static_cast<std::size_t>(std::max(0, l.height));
  if (l.width <= 0 || l.height <= 0 || l.num_classes <= 0 ||
      l.probabilities.size() != n * static_cast<std::size_t>(l.num_classes)) {
    return invalidArgumentError("labelling: " + std::to_string(l.probabilities.size()) +
                                " values for " + sizeText(l.width, l.height) + " x " +
                                std::to_string(l.num_classes) + " classes");
  }
  if (l.labels.type() != CV_16UC1 || l.labels.cols != l.width || l.labels.rows != l.height ||
      l.confidence.type() != CV_32FC1 || l.confidence.cols != l.width ||
      l.confidence.rows != l.height) {
    return invalidArgumentError("labelling: labels must be CV_16UC1 and confidence CV_32FC1 of " +
                                sizeText(l.width, l.height));
  }
  return okStatus();
}

// The producer's argmax and confidence as they are (CV_16UC1 and CV_32FC1
// of one size); confidence 0 where there is no prediction.
void setArgmax(const cv::Mat& labels, const cv::Mat& confidence, v1::Labelling* out) {
  const std::size_t n = labels.total();
  std::string argmax(n * sizeof(std::uint16_t), '\0');
  std::string conf(n, '\0');
  std::size_t i = 0;
  for (int y = 0; y < labels.rows; ++y) {
    const auto* l = labels.ptr<std::uint16_t>(y);
    const auto* c = confidence.ptr<float>(y);
    for (int x = 0; x < labels.cols; ++x, ++i) {
      std::memcpy(argmax.data() + i * sizeof(std::uint16_t), &l[x], sizeof(std::uint16_t));
      conf[i] = static_cast<char>(l[x] == kIgnoreLabel ? 0 : quantise(c[x]));
    }
  }
  out->set_argmax(std::move(argmax));
  out->set_confidence(std::move(conf));
}

}  // namespace

Status labellingToProto(const ClassProbabilityImage& labelling, v1::LabellingForm form,
                        std::size_t max_bytes, v1::Labelling* out) {
  static_assert(kNoPrediction == kIgnoreLabel, "one marker for 'no class' on both sides");
  SEMMAP_RETURN_IF_ERROR(checkLabellingSizes(labelling));
  out->Clear();
  out->set_width(static_cast<std::uint32_t>(labelling.width));
  out->set_height(static_cast<std::uint32_t>(labelling.height));
  out->set_num_classes(static_cast<std::uint32_t>(labelling.num_classes));
  out->set_form(form);
  if (form == v1::LABELLING_NONE) return okStatus();
  if (form != v1::LABELLING_ARGMAX && form != v1::LABELLING_QUANTISED &&
      form != v1::LABELLING_FLOAT) {
    return invalidArgumentError("labelling: unknown form " +
                                std::to_string(static_cast<int>(form)));
  }
  const std::size_t n = static_cast<std::size_t>(labelling.width) * labelling.height;
  const std::size_t c = static_cast<std::size_t>(labelling.num_classes);
  if (form == v1::LABELLING_FLOAT && max_bytes != 0) {
    const std::size_t payload = n * c * sizeof(float) + n * 3;
    if (payload > max_bytes) {
      return resourceExhaustedError("labelling: float probabilities need " +
                                    std::to_string(payload) +
                                    " bytes, more than the message limit of " +
                                    std::to_string(max_bytes) + "; ask for LABELLING_QUANTISED");
    }
  }
  setArgmax(labelling.labels, labelling.confidence, out);
  const std::vector<float>& data = labelling.probabilities;
  if (form == v1::LABELLING_QUANTISED) {
    std::string q(n * c, '\0');
    for (std::size_t k = 0; k < n * c; ++k) q[k] = static_cast<char>(quantise(data[k]));
    out->set_probabilities_u8(std::move(q));
  } else if (form == v1::LABELLING_FLOAT) {
    out->set_probabilities_f32(reinterpret_cast<const char*>(data.data()), n * c * sizeof(float));
  }
  return okStatus();
}

Status argmaxLabellingToProto(const cv::Mat& labels, const cv::Mat& confidence, int num_classes,
                              v1::Labelling* out) {
  if (labels.type() != CV_16UC1 || confidence.type() != CV_32FC1 ||
      labels.size() != confidence.size() || labels.empty() || num_classes <= 0) {
    return invalidArgumentError(
        "labelling: labels must be CV_16UC1 and confidence CV_32FC1 of one size");
  }
  out->Clear();
  out->set_width(static_cast<std::uint32_t>(labels.cols));
  out->set_height(static_cast<std::uint32_t>(labels.rows));
  out->set_num_classes(static_cast<std::uint32_t>(num_classes));
  out->set_form(v1::LABELLING_ARGMAX);
  setArgmax(labels, confidence, out);
  return okStatus();
}

Result<ClassProbabilityImage> labellingFromProto(const v1::Labelling& l) {
  const std::uint64_t w = l.width();
  const std::uint64_t h = l.height();
  const std::uint64_t c = l.num_classes();
  if (w == 0 || h == 0 || c == 0 ||
      w > static_cast<std::uint64_t>(PinholeCamera::kMaxImageSidePx) ||
      h > static_cast<std::uint64_t>(PinholeCamera::kMaxImageSidePx) ||
      c > static_cast<std::uint64_t>(kMaxClasses)) {
    return invalidArgumentError("labelling: bad size " + sizeText(w, h) + " x " +
                                std::to_string(c) + " classes");
  }
  const std::size_t n = w * h;
  ClassProbabilityImage out;
  out.width = static_cast<int>(w);
  out.height = static_cast<int>(h);
  out.num_classes = static_cast<int>(c);
  if (l.form() == v1::LABELLING_NONE) return out;
  if (l.argmax().size() != n * 2 || l.confidence().size() != n) {
    return invalidArgumentError(
        "labelling: argmax/confidence sizes " + std::to_string(l.argmax().size()) + "/" +
        std::to_string(l.confidence().size()) + " do not match " + sizeText(w, h));
  }
  out.labels = cv::Mat(static_cast<int>(h), static_cast<int>(w), CV_16UC1);
  std::memcpy(out.labels.data, l.argmax().data(), n * 2);
  out.confidence = cv::Mat(static_cast<int>(h), static_cast<int>(w), CV_32FC1);
  auto* conf = out.confidence.ptr<float>();
  for (std::size_t i = 0; i < n; ++i)
    conf[i] = static_cast<std::uint8_t>(l.confidence()[i]) / 255.0f;
  if (l.form() == v1::LABELLING_QUANTISED || l.form() == v1::LABELLING_FLOAT) {
    std::vector<float>& p = out.probabilities;
    p.resize(n * c);
    if (l.form() == v1::LABELLING_QUANTISED) {
      if (l.probabilities_u8().size() != n * c) {
        return invalidArgumentError("labelling: probabilities_u8 has " +
                                    std::to_string(l.probabilities_u8().size()) +
                                    " bytes, expected " + std::to_string(n * c));
      }
      for (std::size_t i = 0; i < n * c; ++i) {
        p[i] = static_cast<std::uint8_t>(l.probabilities_u8()[i]) / 255.0f;
      }
    } else {
      if (l.probabilities_f32().size() != n * c * sizeof(float)) {
        return invalidArgumentError("labelling: probabilities_f32 has " +
                                    std::to_string(l.probabilities_f32().size()) +
                                    " bytes, expected " + std::to_string(n * c * sizeof(float)));
      }
      std::memcpy(p.data(), l.probabilities_f32().data(), n * c * sizeof(float));
    }
  }
  return out;
}

std::uint64_t labellingPayloadBytes(std::uint64_t width, std::uint64_t height, int num_classes,
                                    v1::LabellingForm form) {
  const std::uint64_t n = width * height;
  const auto c = static_cast<std::uint64_t>(std::max(num_classes, 0));
  switch (form) {
    case v1::LABELLING_NONE:
      return 0;
    case v1::LABELLING_QUANTISED:
      return n * (3 + c);
    case v1::LABELLING_FLOAT:
      return n * (3 + c * sizeof(float));
    default:
      return n * 3;
  }
}

}  // namespace semmap::convert
