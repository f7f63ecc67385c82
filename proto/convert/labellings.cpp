#include "convert/labellings.h"

#include <cstring>
#include <string>

#include "convert/internal.h"
#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/class_table.h"

namespace semmap::convert {

using internal::quantise;
using internal::sizeText;

Status ClassProbabilities::validate() const {
  if (width <= 0 || height <= 0 || num_classes <= 0) {
    return invalidArgumentError("class probabilities: empty size " + sizeText(width, height) +
                                " x " + std::to_string(num_classes) + " classes");
  }
  if (data.size() != pixelCount() * static_cast<std::size_t>(num_classes)) {
    return invalidArgumentError("class probabilities: " + std::to_string(data.size()) +
                                " values for " + sizeText(width, height) + " x " +
                                std::to_string(num_classes) + " classes");
  }
  return okStatus();
}

Status labellingToProto(const ClassProbabilities& p, v1::LabellingForm form, std::size_t max_bytes,
                        v1::Labelling* out) {
  SEMMAP_RETURN_IF_ERROR(p.validate());
  return labellingToProto(p.width, p.height, p.num_classes, p.data, form, max_bytes, out);
}

Status labellingToProto(int width, int height, int num_classes, std::span<const float> data,
                        v1::LabellingForm form, std::size_t max_bytes, v1::Labelling* out) {
  if (width <= 0 || height <= 0 || num_classes <= 0 ||
      data.size() != static_cast<std::size_t>(width) * height * num_classes) {
    return invalidArgumentError("labelling: " + std::to_string(data.size()) + " values for " +
                                sizeText(width, height) + " x " + std::to_string(num_classes) +
                                " classes");
  }
  out->Clear();
  out->set_width(static_cast<std::uint32_t>(width));
  out->set_height(static_cast<std::uint32_t>(height));
  out->set_num_classes(static_cast<std::uint32_t>(num_classes));
  out->set_form(form);
  if (form == v1::LABELLING_NONE) return okStatus();
  if (form != v1::LABELLING_ARGMAX && form != v1::LABELLING_QUANTISED &&
      form != v1::LABELLING_FLOAT) {
    return invalidArgumentError("labelling: unknown form " +
                                std::to_string(static_cast<int>(form)));
  }
  const std::size_t n = static_cast<std::size_t>(width) * height;
  const std::size_t c = static_cast<std::size_t>(num_classes);
  if (form == v1::LABELLING_FLOAT && max_bytes != 0) {
    const std::size_t payload = n * c * sizeof(float) + n * 3;
    if (payload > max_bytes) {
      return resourceExhaustedError("labelling: float probabilities need " +
                                    std::to_string(payload) +
                                    " bytes, more than the message limit of " +
                                    std::to_string(max_bytes) + "; ask for LABELLING_QUANTISED");
    }
  }
  std::string argmax(n * sizeof(std::uint16_t), '\0');
  std::string confidence(n, '\0');
  for (std::size_t i = 0; i < n; ++i) {
    const float* v = data.data() + i * c;
    std::size_t best = 0;
    float best_p = v[0];
    float sum = v[0];
    for (std::size_t k = 1; k < c; ++k) {
      sum += v[k];
      if (v[k] > best_p) {
        best_p = v[k];
        best = k;
      }
    }
    const std::uint16_t label = sum > 0.0f ? static_cast<std::uint16_t>(best) : kNoPrediction;
    std::memcpy(argmax.data() + i * sizeof(std::uint16_t), &label, sizeof(label));
    confidence[i] = static_cast<char>(sum > 0.0f ? quantise(best_p) : 0);
  }
  out->set_argmax(std::move(argmax));
  out->set_confidence(std::move(confidence));
  if (form == v1::LABELLING_QUANTISED) {
    std::string q(n * c, '\0');
    for (std::size_t i = 0; i < n * c; ++i) q[i] = static_cast<char>(quantise(data[i]));
    out->set_probabilities_u8(std::move(q));
  } else if (form == v1::LABELLING_FLOAT) {
    out->set_probabilities_f32(reinterpret_cast<const char*>(data.data()), n * c * sizeof(float));
  }
  return okStatus();
}

Status argmaxLabellingToProto(const cv::Mat& labels, const cv::Mat& confidence, int num_classes,
                              v1::Labelling* out) {
  static_assert(kNoPrediction == kIgnoreLabel, "one marker for 'no class' on both sides");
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
  return okStatus();
}

Result<DecodedLabelling> labellingFromProto(const v1::Labelling& l) {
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
  DecodedLabelling out;
  if (l.form() == v1::LABELLING_NONE) return out;
  if (l.argmax().size() != n * 2 || l.confidence().size() != n) {
    return invalidArgumentError(
        "labelling: argmax/confidence sizes " + std::to_string(l.argmax().size()) + "/" +
        std::to_string(l.confidence().size()) + " do not match " + sizeText(w, h));
  }
  out.argmax = cv::Mat(static_cast<int>(h), static_cast<int>(w), CV_16UC1);
  std::memcpy(out.argmax.data, l.argmax().data(), n * 2);
  out.confidence = cv::Mat(static_cast<int>(h), static_cast<int>(w), CV_32FC1);
  auto* conf = out.confidence.ptr<float>();
  for (std::size_t i = 0; i < n; ++i)
    conf[i] = static_cast<std::uint8_t>(l.confidence()[i]) / 255.0f;
  if (l.form() == v1::LABELLING_QUANTISED || l.form() == v1::LABELLING_FLOAT) {
    auto& p = out.probabilities;
    p.width = static_cast<int>(w);
    p.height = static_cast<int>(h);
    p.num_classes = static_cast<int>(c);
    p.data.resize(n * c);
    if (l.form() == v1::LABELLING_QUANTISED) {
      if (l.probabilities_u8().size() != n * c) {
        return invalidArgumentError("labelling: probabilities_u8 has " +
                                    std::to_string(l.probabilities_u8().size()) +
                                    " bytes, expected " + std::to_string(n * c));
      }
      for (std::size_t i = 0; i < n * c; ++i) {
        p.data[i] = static_cast<std::uint8_t>(l.probabilities_u8()[i]) / 255.0f;
      }
    } else {
      if (l.probabilities_f32().size() != n * c * sizeof(float)) {
        return invalidArgumentError("labelling: probabilities_f32 has " +
                                    std::to_string(l.probabilities_f32().size()) +
                                    " bytes, expected " + std::to_string(n * c * sizeof(float)));
      }
      std::memcpy(p.data.data(), l.probabilities_f32().data(), n * c * sizeof(float));
    }
  }
  return out;
}

}  // namespace semmap::convert
