#include "convert/convert.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "semmap/camera/pose.h"

namespace semmap::convert {
namespace {

std::string str(std::string_view s) {
  return std::string(s);
}

std::string sizeText(std::uint64_t w, std::uint64_t h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

// Declared sizes come from the client; bound them before multiplying so a
// hostile 4e9 x 4e9 cannot overflow or allocate.
Status checkDeclaredSize(std::uint32_t w, std::uint32_t h, std::string_view field) {
  if (w == 0 || h == 0) {
    return invalidArgumentError(str(field) + ": size " + sizeText(w, h) + " is empty");
  }
  const auto max_side = static_cast<std::uint32_t>(PinholeCamera::kMaxImageSidePx);
  if (w > max_side || h > max_side) {
    return invalidArgumentError(str(field) + ": size " + sizeText(w, h) + " exceeds the limit of " +
                                std::to_string(max_side) + " pixels per side");
  }
  return okStatus();
}

// cv::imdecode throws on some corrupt inputs and returns empty on others.
Result<cv::Mat> decode(const std::string& bytes, int flags, std::string_view field,
                       std::string_view what) {
  if (bytes.empty()) return invalidArgumentError(str(field) + ": " + str(what) + " data is empty");
  cv::Mat decoded;
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                         const_cast<char*>(bytes.data()));
    decoded = cv::imdecode(buffer, flags);
  } catch (const std::exception&) {
    return invalidArgumentError(str(field) + ": " + str(what) + " data (" +
                                std::to_string(bytes.size()) + " bytes) could not be decoded");
  }
  if (decoded.empty()) {
    return invalidArgumentError(str(field) + ": " + str(what) + " data (" +
                                std::to_string(bytes.size()) + " bytes) could not be decoded");
  }
  return decoded;
}

Status checkDecodedSize(const cv::Mat& m, std::uint32_t w, std::uint32_t h,
                        std::string_view field) {
  if (static_cast<std::uint32_t>(m.cols) != w || static_cast<std::uint32_t>(m.rows) != h) {
    return invalidArgumentError(str(field) + ": declared " + sizeText(w, h) +
                                " but the data decodes to " + sizeText(m.cols, m.rows));
  }
  return okStatus();
}

Result<std::string> encode(const std::string& ext, const cv::Mat& image,
                           const std::vector<int>& params) {
  std::vector<uchar> buf;
  try {
    if (!cv::imencode(ext, image, buf, params)) return internalError("encoding " + ext + " failed");
  } catch (const std::exception& e) {
    return internalError("encoding " + ext + " failed: " + e.what());
  }
  return std::string(buf.begin(), buf.end());
}

std::uint8_t quantise(float p) {
  const float q = std::round(std::clamp(p, 0.0f, 1.0f) * 255.0f);
  return static_cast<std::uint8_t>(q);
}

}  // namespace

// ------------------------------------------------------------ geometry

Result<PinholeCamera> cameraFromProto(const v1::CameraIntrinsics& k, std::string_view field) {
  SEMMAP_RETURN_IF_ERROR(checkDeclaredSize(k.width(), k.height(), field));
  if (k.distortion_size() != 0 && k.distortion_size() != 5) {
    return invalidArgumentError(str(field) +
                                ".distortion: expected 0 or 5 values (k1 k2 p1 p2 k3), got " +
                                std::to_string(k.distortion_size()));
  }
  PinholeCamera::Intrinsics in;
  in.width_px = static_cast<int>(k.width());
  in.height_px = static_cast<int>(k.height());
  in.fx = k.fx();
  in.fy = k.fy();
  in.cx = k.cx();
  in.cy = k.cy();
  for (int i = 0; i < k.distortion_size(); ++i)
    in.distortion[static_cast<std::size_t>(i)] = k.distortion(i);
  Result<PinholeCamera> camera = PinholeCamera::create(in);
  if (!camera.isOk()) return camera.status().withContext(field);
  return camera;
}

void cameraToProto(const PinholeCamera& camera, v1::CameraIntrinsics* out) {
  const auto& k = camera.intrinsics();
  out->set_width(static_cast<std::uint32_t>(k.width_px));
  out->set_height(static_cast<std::uint32_t>(k.height_px));
  out->set_fx(k.fx);
  out->set_fy(k.fy);
  out->set_cx(k.cx);
  out->set_cy(k.cy);
  out->clear_distortion();
  if (camera.hasDistortion()) {
    for (double d : k.distortion) out->add_distortion(d);
  }
}

Result<Eigen::Isometry3d> poseFromProto(const v1::Pose& pose, std::string_view field) {
  if (!pose.has_rotation()) return invalidArgumentError(str(field) + ".rotation: missing");
  const auto& q = pose.rotation();
  SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d t,
                          finiteVecFromProto(pose.translation(), str(field) + ".translation"));
  const double values[4] = {q.x(), q.y(), q.z(), q.w()};
  for (double v : values) {
    if (!std::isfinite(v)) return invalidArgumentError(str(field) + ".rotation: not finite");
  }
  const double norm = std::sqrt(q.x() * q.x() + q.y() * q.y() + q.z() * q.z() + q.w() * q.w());
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    return invalidArgumentError(str(field) + ".rotation: quaternion norm " + num(norm) +
                                " is not 1 (tolerance " + num(kQuaternionNormTolerance) + ")");
  }
  Result<Eigen::Isometry3d> T = poseFromTranslationQuaternion(t, q.x(), q.y(), q.z(), q.w());
  if (!T.isOk()) return T.status().withContext(field);
  return T;
}

void poseToProto(const Eigen::Isometry3d& T, v1::Pose* out) {
  vecToProto(T.translation(), out->mutable_translation());
  const Eigen::Vector4d q = quaternionXyzw(T);
  auto* r = out->mutable_rotation();
  r->set_x(q[0]);
  r->set_y(q[1]);
  r->set_z(q[2]);
  r->set_w(q[3]);
}

Eigen::Vector3d vecFromProto(const v1::Vec3& v) {
  return {v.x(), v.y(), v.z()};
}

void vecToProto(const Eigen::Vector3d& v, v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

Result<Eigen::Vector3d> finiteVecFromProto(const v1::Vec3& v, std::string_view field) {
  const Eigen::Vector3d p = vecFromProto(v);
  if (!p.allFinite()) {
    return invalidArgumentError(str(field) + ": (" + num(p.x()) + ", " + num(p.y()) + ", " +
                                num(p.z()) + ") is not finite");
  }
  return p;
}

// ------------------------------------------------------------- images

Result<cv::Mat> colorFromProto(const v1::ColorImage& image, std::string_view field) {
  SEMMAP_RETURN_IF_ERROR(checkDeclaredSize(image.width(), image.height(), field));
  const int w = static_cast<int>(image.width());
  const int h = static_cast<int>(image.height());
  switch (image.encoding()) {
    case v1::ColorImage::RAW_RGB8: {
      const std::size_t expected = static_cast<std::size_t>(w) * h * 3;
      if (image.data().size() != expected) {
        return invalidArgumentError(str(field) + ": RAW_RGB8 data is " +
                                    std::to_string(image.data().size()) + " bytes, expected " +
                                    sizeText(w, h) + "x3 = " + std::to_string(expected));
      }
      cv::Mat rgb(h, w, CV_8UC3);
      std::memcpy(rgb.data, image.data().data(), expected);
      return rgb;
    }
    case v1::ColorImage::PNG:
    case v1::ColorImage::JPEG: {
      const char* what = image.encoding() == v1::ColorImage::PNG ? "PNG" : "JPEG";
      SEMMAP_ASSIGN_OR_RETURN(cv::Mat bgr, decode(image.data(), cv::IMREAD_COLOR, field, what));
      SEMMAP_RETURN_IF_ERROR(checkDecodedSize(bgr, image.width(), image.height(), field));
      cv::Mat rgb;
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      return rgb;
    }
    default:
      return invalidArgumentError(str(field) + ": unknown colour encoding " +
                                  std::to_string(static_cast<int>(image.encoding())) +
                                  " (use RAW_RGB8, PNG or JPEG)");
  }
}

Result<cv::Mat> depthFromProto(const v1::DepthImage& image, const DepthRange& range,
                               std::string_view field) {
  SEMMAP_RETURN_IF_ERROR(checkDeclaredSize(image.width(), image.height(), field));
  const int w = static_cast<int>(image.width());
  const int h = static_cast<int>(image.height());
  const bool is_u16 =
      image.encoding() == v1::DepthImage::RAW_U16 || image.encoding() == v1::DepthImage::PNG_U16;
  if (is_u16 && !(image.units_per_m() > 0.0 && std::isfinite(image.units_per_m()))) {
    return invalidArgumentError(str(field) + ".units_per_m: " + num(image.units_per_m()) +
                                " must be positive for uint16 depth (1000 = mm, 5000 = TUM)");
  }
  Result<cv::Mat> metres = invalidArgumentError("unset");
  switch (image.encoding()) {
    case v1::DepthImage::RAW_U16:
    case v1::DepthImage::RAW_F32: {
      const bool u16 = image.encoding() == v1::DepthImage::RAW_U16;
      const std::size_t bpp = u16 ? 2 : 4;
      const std::size_t expected = static_cast<std::size_t>(w) * h * bpp;
      if (image.data().size() != expected) {
        return invalidArgumentError(str(field) + ": " + (u16 ? "RAW_U16" : "RAW_F32") +
                                    " data is " + std::to_string(image.data().size()) +
                                    " bytes, expected " + sizeText(w, h) + "x" +
                                    std::to_string(bpp) + " = " + std::to_string(expected));
      }
      cv::Mat raw(h, w, u16 ? CV_16UC1 : CV_32FC1);
      std::memcpy(raw.data, image.data().data(), expected);
      metres = u16 ? depthFromU16(raw, image.units_per_m(), range) : depthFromFloat(raw, range);
      break;
    }
    case v1::DepthImage::PNG_U16: {
      SEMMAP_ASSIGN_OR_RETURN(cv::Mat raw,
                              decode(image.data(), cv::IMREAD_ANYDEPTH, field, "PNG_U16"));
      SEMMAP_RETURN_IF_ERROR(checkDecodedSize(raw, image.width(), image.height(), field));
      if (raw.type() != CV_16UC1) {
        return invalidArgumentError(str(field) +
                                    ": PNG_U16 data is not a 16-bit single-channel PNG");
      }
      metres = depthFromU16(raw, image.units_per_m(), range);
      break;
    }
    default:
      return invalidArgumentError(str(field) + ": unknown depth encoding " +
                                  std::to_string(static_cast<int>(image.encoding())) +
                                  " (use RAW_U16, RAW_F32 or PNG_U16)");
  }
  if (!metres.isOk()) return metres.status().withContext(field);
  return metres;
}

Status colorToProto(const cv::Mat& rgb, v1::ColorImage::Encoding encoding, v1::ColorImage* out) {
  if (rgb.type() != CV_8UC3) return invalidArgumentError("colour must be CV_8UC3 RGB");
  out->set_width(static_cast<std::uint32_t>(rgb.cols));
  out->set_height(static_cast<std::uint32_t>(rgb.rows));
  out->set_encoding(encoding);
  switch (encoding) {
    case v1::ColorImage::RAW_RGB8: {
      const cv::Mat c = rgb.isContinuous() ? rgb : rgb.clone();
      out->set_data(reinterpret_cast<const char*>(c.data), c.total() * 3);
      return okStatus();
    }
    case v1::ColorImage::PNG:
    case v1::ColorImage::JPEG: {
      cv::Mat bgr;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      const bool png = encoding == v1::ColorImage::PNG;
      SEMMAP_ASSIGN_OR_RETURN(std::string bytes,
                              encode(png ? ".png" : ".jpg", bgr,
                                     png ? std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 1}
                                         : std::vector<int>{cv::IMWRITE_JPEG_QUALITY, 95}));
      out->set_data(std::move(bytes));
      return okStatus();
    }
    default:
      return invalidArgumentError("unknown colour encoding " +
                                  std::to_string(static_cast<int>(encoding)));
  }
}

Status depthToProto(const cv::Mat& depth_m, v1::DepthImage::Encoding encoding, double units_per_m,
                    v1::DepthImage* out) {
  if (depth_m.type() != CV_32FC1) return invalidArgumentError("depth must be CV_32FC1 metres");
  out->set_width(static_cast<std::uint32_t>(depth_m.cols));
  out->set_height(static_cast<std::uint32_t>(depth_m.rows));
  out->set_encoding(encoding);
  switch (encoding) {
    case v1::DepthImage::RAW_F32: {
      const cv::Mat c = depth_m.isContinuous() ? depth_m : depth_m.clone();
      out->set_units_per_m(0.0);
      out->set_data(reinterpret_cast<const char*>(c.data), c.total() * sizeof(float));
      return okStatus();
    }
    case v1::DepthImage::RAW_U16:
    case v1::DepthImage::PNG_U16: {
      if (!(units_per_m > 0.0) || !std::isfinite(units_per_m)) {
        return invalidArgumentError("depth units per metre " + num(units_per_m) +
                                    " must be positive");
      }
      const cv::Mat raw = depthToU16(depth_m, units_per_m);
      out->set_units_per_m(units_per_m);
      if (encoding == v1::DepthImage::RAW_U16) {
        out->set_data(reinterpret_cast<const char*>(raw.data), raw.total() * sizeof(std::uint16_t));
        return okStatus();
      }
      SEMMAP_ASSIGN_OR_RETURN(std::string bytes,
                              encode(".png", raw, {cv::IMWRITE_PNG_COMPRESSION, 1}));
      out->set_data(std::move(bytes));
      return okStatus();
    }
    default:
      return invalidArgumentError("unknown depth encoding " +
                                  std::to_string(static_cast<int>(encoding)));
  }
}

// ------------------------------------------------------------- frames

Result<RgbdFrame> frameFromProto(const v1::Frame& frame, const FrameOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (!frame.has_intrinsics()) return invalidArgumentError("frame.intrinsics: missing");
  if (!frame.has_depth()) return invalidArgumentError("frame.depth: missing");
  if (!frame.has_color()) return invalidArgumentError("frame.color: missing");
  RgbdFrame out;
  out.name = frame.name();
  out.timestamp_s = frame.timestamp_s();
  SEMMAP_ASSIGN_OR_RETURN(out.camera, cameraFromProto(frame.intrinsics(), "frame.intrinsics"));
  SEMMAP_ASSIGN_OR_RETURN(out.depth_m,
                          depthFromProto(frame.depth(), options.depth_range, "frame.depth"));
  SEMMAP_ASSIGN_OR_RETURN(out.color, colorFromProto(frame.color(), "frame.color"));
  if (out.color.size() != out.depth_m.size()) {
    return invalidArgumentError("frame: colour image is " +
                                sizeText(out.color.cols, out.color.rows) + " but depth is " +
                                sizeText(out.depth_m.cols, out.depth_m.rows));
  }
  if (out.depth_m.cols != out.camera.width() || out.depth_m.rows != out.camera.height()) {
    return invalidArgumentError(
        "frame: images are " + sizeText(out.depth_m.cols, out.depth_m.rows) +
        " but frame.intrinsics say " + sizeText(out.camera.width(), out.camera.height()));
  }
  if (frame.has_t_w_c()) {
    SEMMAP_ASSIGN_OR_RETURN(out.T_W_C, poseFromProto(frame.t_w_c(), "frame.T_W_C"));
  } else if (options.require_pose) {
    return invalidArgumentError("frame.T_W_C: missing (fusion needs the camera pose)");
  }
  SEMMAP_RETURN_IF_ERROR(out.validate());
  return out;
}

Status frameToProto(const RgbdFrame& frame, v1::ColorImage::Encoding color_encoding,
                    v1::DepthImage::Encoding depth_encoding, double depth_units_per_m,
                    v1::Frame* out) {
  SEMMAP_RETURN_IF_ERROR(colorToProto(frame.color, color_encoding, out->mutable_color()));
  SEMMAP_RETURN_IF_ERROR(
      depthToProto(frame.depth_m, depth_encoding, depth_units_per_m, out->mutable_depth()));
  cameraToProto(frame.camera, out->mutable_intrinsics());
  if (frame.T_W_C) {
    poseToProto(*frame.T_W_C, out->mutable_t_w_c());
  } else {
    out->clear_t_w_c();
  }
  out->set_timestamp_s(frame.timestamp_s);
  out->set_name(frame.name);
  return okStatus();
}

// ---------------------------------------------------------- labellings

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

// ------------------------------------------------------------ classes

void classTableToProto(const ClassTable& table,
                       google::protobuf::RepeatedPtrField<v1::ClassInfo>* out) {
  out->Clear();
  for (const ClassInfo& c : table.classes()) {
    v1::ClassInfo* info = out->Add();
    info->set_index(c.index);
    info->set_name(c.name);
    info->set_r(c.rgb[0]);
    info->set_g(c.rgb[1]);
    info->set_b(c.rgb[2]);
  }
}

Result<ClassTable> classTableFromProto(
    const google::protobuf::RepeatedPtrField<v1::ClassInfo>& in) {
  std::vector<ClassInfo> classes;
  classes.reserve(static_cast<std::size_t>(in.size()));
  for (const v1::ClassInfo& c : in) {
    if (c.r() > 255 || c.g() > 255 || c.b() > 255 ||
        c.index() >= static_cast<std::uint32_t>(kMaxClasses)) {
      return invalidArgumentError("classes: entry '" + c.name() +
                                  "' has an out-of-range index or colour");
    }
    ClassInfo info;
    info.index = static_cast<ClassId>(c.index());
    info.name = c.name();
    info.rgb = {static_cast<std::uint8_t>(c.r()), static_cast<std::uint8_t>(c.g()),
                static_cast<std::uint8_t>(c.b())};
    classes.push_back(std::move(info));
  }
  return ClassTable::create(std::move(classes));
}

// ------------------------------------------------------------- status

StatusCode codeFromProto(std::int32_t code) {
  switch (code) {
    case 0:
      return StatusCode::kOk;
    case 1:
      return StatusCode::kCancelled;
    case 2:
      return StatusCode::kUnknown;
    case 3:
      return StatusCode::kInvalidArgument;
    case 4:
      return StatusCode::kDeadlineExceeded;
    case 5:
      return StatusCode::kNotFound;
    case 6:
      return StatusCode::kAlreadyExists;
    case 7:
      return StatusCode::kPermissionDenied;
    case 8:
      return StatusCode::kResourceExhausted;
    case 9:
      return StatusCode::kFailedPrecondition;
    case 10:
      return StatusCode::kAborted;
    case 11:
      return StatusCode::kOutOfRange;
    case 12:
      return StatusCode::kUnimplemented;
    case 13:
      return StatusCode::kInternal;
    case 14:
      return StatusCode::kUnavailable;
    case 15:
      return StatusCode::kDataLoss;
    case 16:
      return StatusCode::kUnauthenticated;
    default:
      return StatusCode::kUnknown;
  }
}

}  // namespace semmap::convert
