#include "convert/frames.h"

#include <cmath>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "convert/internal.h"
#include "convert/status.h"
#include "semmap/camera/image_decode.h"
#include "semmap/camera/input_limits.h"

namespace semmap::convert {
namespace {

using internal::checkDeclaredSize;
using internal::num;
using internal::sizeText;
using internal::str;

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

}  // namespace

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
      ImageExpectation expected;
      expected.format =
          image.encoding() == v1::ColorImage::PNG ? ImageFormat::kPng : ImageFormat::kJpeg;
      expected.width_px = image.width();
      expected.height_px = image.height();
      SEMMAP_ASSIGN_OR_RETURN(cv::Mat bgr,
                              decodeImage(image.data(), expected, cv::IMREAD_COLOR, field));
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
  if (is_u16 &&
      !(image.units_per_m() >= kMinDepthUnitsPerM && image.units_per_m() <= kMaxDepthUnitsPerM)) {
    return invalidArgumentError(str(field) + ".units_per_m: " + num(image.units_per_m()) +
                                " must be in [" + num(kMinDepthUnitsPerM) + ", " +
                                num(kMaxDepthUnitsPerM) +
                                "] for uint16 depth (1000 = mm, 5000 = TUM)");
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
      ImageExpectation expected;
      expected.format = ImageFormat::kPng;
      expected.width_px = image.width();
      expected.height_px = image.height();
      expected.channels = 1;
      expected.bit_depth = 16;
      SEMMAP_ASSIGN_OR_RETURN(cv::Mat raw,
                              decodeImage(image.data(), expected, cv::IMREAD_ANYDEPTH, field));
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

// ------------------------------------------------------ per-frame replies

v1::FrameAck frameErrorAck(std::uint64_t sequence, const Status& status) {
  v1::FrameAck ack;
  ack.set_sequence(sequence);
  ack.set_code(codeToProto(status.code()));
  ack.set_message(status.message());
  return ack;
}

v1::LabelResult labelErrorResult(int index, const Status& status) {
  v1::LabelResult r;
  r.set_index(static_cast<std::uint32_t>(index));
  r.set_code(codeToProto(status.code()));
  r.set_message(status.message());
  return r;
}

}  // namespace semmap::convert
