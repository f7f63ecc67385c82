#include "semmap/camera/rgbd_frame.h"

#include <cmath>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "semmap/camera/input_limits.h"

namespace semmap {
namespace {
std::string sizeText(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}
}  // namespace

Status DepthRange::validate() const {
  if (!(min_depth_m >= 0.0f) || !(max_depth_m > min_depth_m) || !std::isfinite(max_depth_m)) {
    return invalidArgumentError("depth range [" + std::to_string(min_depth_m) + ", " +
                                std::to_string(max_depth_m) +
                                "] m must satisfy 0 <= min < max < inf");
  }
  return okStatus();
}

Status RgbdFrame::validate() const {
  const std::string who = name.empty() ? "frame" : "frame " + name;
  if (depth_m.empty()) return invalidArgumentError(who + ": no depth image");
  if (depth_m.type() != CV_32FC1)
    return invalidArgumentError(who + ": depth must be CV_32FC1 metres");
  if (depth_m.cols != camera.width() || depth_m.rows != camera.height()) {
    return invalidArgumentError(who + ": depth image is " + sizeText(depth_m) +
                                " but intrinsics say " + std::to_string(camera.width()) + "x" +
                                std::to_string(camera.height()));
  }
  if (!color.empty()) {
    if (color.type() != CV_8UC3) return invalidArgumentError(who + ": colour must be 8-bit RGB");
    if (color.size() != depth_m.size()) {
      return invalidArgumentError(who + ": colour image is " + sizeText(color) + " but depth is " +
                                  sizeText(depth_m));
    }
  }
  if (!labels.empty() && (labels.type() != CV_16UC1 || labels.size() != depth_m.size())) {
    return invalidArgumentError(who + ": labels must be CV_16UC1 of the depth image's size");
  }
  if (!instances.empty() && (instances.type() != CV_16UC1 || instances.size() != depth_m.size())) {
    return invalidArgumentError(who + ": instances must be CV_16UC1 of the depth image's size");
  }
  if (T_W_C) {
    if (!T_W_C->matrix().allFinite()) return invalidArgumentError(who + ": pose is not finite");
    if (Status t = checkTranslation(T_W_C->translation()); !t.isOk()) return t.withContext(who);
    const Eigen::Matrix3d R = T_W_C->linear();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3) {
      return invalidArgumentError(who + ": pose rotation is not orthonormal");
    }
  }
  return okStatus();
}

RgbdFrame RgbdFrame::allocate(const PinholeCamera& camera) {
  RgbdFrame f;
  f.camera = camera;
  f.color.create(camera.height(), camera.width(), CV_8UC3);
  f.depth_m.create(camera.height(), camera.width(), CV_32FC1);
  f.labels.create(camera.height(), camera.width(), CV_16UC1);
  f.instances.create(camera.height(), camera.width(), CV_16UC1);
  return f;
}

RgbdFrame RgbdFrame::clone() const {
  RgbdFrame f = *this;
  f.color = color.clone();
  f.depth_m = depth_m.clone();
  f.labels = labels.clone();
  f.instances = instances.clone();
  return f;
}

Result<cv::Mat> depthFromU16(const cv::Mat& raw, double units_per_m, const DepthRange& range) {
  SEMMAP_RETURN_IF_ERROR(range.validate());
  if (raw.type() != CV_16UC1) return invalidArgumentError("depth must be uint16 single-channel");
  if (!(units_per_m >= kMinDepthUnitsPerM && units_per_m <= kMaxDepthUnitsPerM)) {
    return invalidArgumentError(
        "depth scale " + std::to_string(units_per_m) + " units per metre must be in [" +
        std::to_string(kMinDepthUnitsPerM) + ", " + std::to_string(kMaxDepthUnitsPerM) + "]");
  }
  cv::Mat out(raw.size(), CV_32FC1);
  const float scale = static_cast<float>(1.0 / units_per_m);
  for (int r = 0; r < raw.rows; ++r) {
    const auto* in = raw.ptr<std::uint16_t>(r);
    auto* o = out.ptr<float>(r);
    for (int c = 0; c < raw.cols; ++c) {
      const float d = static_cast<float>(in[c]) * scale;
      o[c] = (in[c] != 0 && d >= range.min_depth_m && d <= range.max_depth_m) ? d : kInvalidDepth;
    }
  }
  return out;
}

Result<cv::Mat> depthFromFloat(const cv::Mat& raw_m, const DepthRange& range) {
  SEMMAP_RETURN_IF_ERROR(range.validate());
  if (raw_m.type() != CV_32FC1)
    return invalidArgumentError("depth must be float32 single-channel metres");
  cv::Mat out(raw_m.size(), CV_32FC1);
  for (int r = 0; r < raw_m.rows; ++r) {
    const auto* in = raw_m.ptr<float>(r);
    auto* o = out.ptr<float>(r);
    for (int c = 0; c < raw_m.cols; ++c) {
      const float d = in[c];
      o[c] = (std::isfinite(d) && d > 0.0f && d >= range.min_depth_m && d <= range.max_depth_m)
                 ? d
                 : kInvalidDepth;
    }
  }
  return out;
}

cv::Mat depthToU16(const cv::Mat& depth_m, double units_per_m) {
  SEMMAP_CHECK(depth_m.type() == CV_32FC1) << "depthToU16 needs CV_32FC1";
  cv::Mat out(depth_m.size(), CV_16UC1);
  for (int r = 0; r < depth_m.rows; ++r) {
    const auto* in = depth_m.ptr<float>(r);
    auto* o = out.ptr<std::uint16_t>(r);
    for (int c = 0; c < depth_m.cols; ++c) {
      const double v = std::round(static_cast<double>(in[c]) * units_per_m);
      o[c] = (isValidDepth(in[c]) && std::isfinite(in[c]) && v >= 1.0 && v <= 65535.0)
                 ? static_cast<std::uint16_t>(v)
                 : 0;
    }
  }
  return out;
}

Result<cv::Mat> labelsFromFile(const cv::Mat& raw, const ClassTable& table,
                               const std::string& source) {
  if (raw.type() != CV_8UC1 && raw.type() != CV_16UC1) {
    return invalidArgumentError(source + ": label image must be 8- or 16-bit single-channel");
  }
  cv::Mat out(raw.size(), CV_16UC1);
  for (int r = 0; r < raw.rows; ++r) {
    auto* o = out.ptr<std::uint16_t>(r);
    for (int c = 0; c < raw.cols; ++c) {
      const int v =
          raw.type() == CV_8UC1 ? raw.ptr<std::uint8_t>(r)[c] : raw.ptr<std::uint16_t>(r)[c];
      const auto id = table.fromFileValue(v);
      if (!id) {
        return invalidArgumentError(
            source + ": label value " + std::to_string(v) + " at (" + std::to_string(c) + ", " +
            std::to_string(r) + ") is not in the class table (" + std::to_string(table.size()) +
            " classes, ignore " + std::to_string(table.fileIgnoreValue()) + ")");
      }
      o[c] = *id;
    }
  }
  return out;
}

cv::Mat labelsToFile(const cv::Mat& labels, const ClassTable& table) {
  SEMMAP_CHECK(labels.type() == CV_16UC1) << "labelsToFile needs CV_16UC1";
  const bool fits8 = table.fileIgnoreValue() <= 255 && table.size() <= 255;
  cv::Mat out(labels.size(), fits8 ? CV_8UC1 : CV_16UC1);
  for (int r = 0; r < labels.rows; ++r) {
    const auto* in = labels.ptr<std::uint16_t>(r);
    for (int c = 0; c < labels.cols; ++c) {
      const int v = table.toFileValue(in[c]);
      if (fits8) {
        out.ptr<std::uint8_t>(r)[c] = static_cast<std::uint8_t>(v);
      } else {
        out.ptr<std::uint16_t>(r)[c] = static_cast<std::uint16_t>(v);
      }
    }
  }
  return out;
}

Result<cv::Mat> readImage(const std::string& path, int flags) {
  try {
    cv::Mat image = cv::imread(path, flags);
    if (image.empty())
      return invalidArgumentError("cannot read image " + path + " (missing or not a valid image)");
    return image;
  } catch (const cv::Exception& e) {
    return invalidArgumentError("cannot decode image " + path + ": " + e.what());
  }
}

Status writeImage(const std::string& path, const cv::Mat& image) {
  try {
    if (!cv::imwrite(path, image)) return internalError("cannot write image " + path);
  } catch (const cv::Exception& e) {
    return internalError("cannot write image " + path + ": " + e.what());
  }
  return okStatus();
}

}  // namespace semmap
