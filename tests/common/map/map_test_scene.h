#pragma once

// Analytic test scenes for the map: a floor plane and axis-aligned boxes,
// ray cast exactly, so every test knows where each surface and class is.

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "semmap/camera/class_probability_image.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/check.h"

namespace semmap::testing {

struct SceneBox {
  Eigen::Vector3d min_W;
  Eigen::Vector3d max_W;
  ClassId cls = 0;
};

struct MapScene {
  bool has_floor = true;  ///< plane z = 0
  ClassId floor_class = 1;
  std::vector<SceneBox> boxes;
};

/// Camera at `eye_W` looking at `target_W`, image x to the right, y down,
/// z forward (optical frame), world up = +z.
inline Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W) {
  const Eigen::Vector3d z = (target_W - eye_W).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = eye_W;
  return T;
}

/// `count` poses on a circle of `radius_m` around `center_W` at `height_m`,
/// all looking at center_W.
inline std::vector<Eigen::Isometry3d> orbitPoses(const Eigen::Vector3d& center_W, double radius_m,
                                                 double height_m, int count, double start_rad = 0.3,
                                                 double span_rad = 2.0 * M_PI) {
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < count; ++i) {
    const double a = start_rad + span_rad * i / count;
    const Eigen::Vector3d eye =
        center_W + Eigen::Vector3d(radius_m * std::cos(a), radius_m * std::sin(a), height_m);
    poses.push_back(lookAt(eye, center_W));
  }
  return poses;
}

inline bool rayBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const SceneBox& box,
                   double& t_hit) {
  double t0 = 0.0;
  double t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < box.min_W[a] || o[a] > box.max_W[a]) return false;
      continue;
    }
    double ta = (box.min_W[a] - o[a]) / d[a];
    double tb = (box.max_W[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  t_hit = t0;
  return t0 > 0.0;
}

struct RenderedView {
  RgbdFrame frame;  ///< depth_m, labels (kIgnoreLabel where nothing was hit), camera, pose
};

/// Exact depth (z in the camera) and labels of `scene` seen from T_W_C.
inline RenderedView renderScene(const MapScene& scene, const PinholeCamera& camera,
                                const Eigen::Isometry3d& T_W_C) {
  RenderedView view;
  RgbdFrame& f = view.frame;
  f.camera = camera;
  f.T_W_C = T_W_C;
  f.depth_m = cv::Mat(camera.height(), camera.width(), CV_32FC1, cv::Scalar(0));
  f.labels = cv::Mat(camera.height(), camera.width(), CV_16UC1, cv::Scalar(kIgnoreLabel));
  f.color = cv::Mat(camera.height(), camera.width(), CV_8UC3, cv::Scalar(128, 128, 128));
  const Eigen::Vector3d o = T_W_C.translation();
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      const Eigen::Vector3d ray_C = camera.rayAtUnitDepth(u, v);  // z = 1
      const Eigen::Vector3d d = T_W_C.linear() * ray_C;
      double best = std::numeric_limits<double>::infinity();
      ClassId cls = kIgnoreLabel;
      if (scene.has_floor && d.z() < -1e-9) {
        const double t = -o.z() / d.z();
        if (t > 0 && t < best) {
          best = t;
          cls = scene.floor_class;
        }
      }
      for (const SceneBox& box : scene.boxes) {
        double t = 0;
        if (rayBox(o, d, box, t) && t < best) {
          best = t;
          cls = box.cls;
        }
      }
      if (std::isfinite(best)) {
        f.depth_m.at<float>(v, u) = static_cast<float>(best);  // ray has unit z
        f.labels.at<std::uint16_t>(v, u) = cls;
      }
    }
  }
  return view;
}

/// Soft distributions from labels: p(true) = p_true, the rest shared evenly.
inline ClassProbabilityImage softFromLabels(const cv::Mat& labels, int num_classes, float p_true) {
  ClassProbabilityImage image =
      ClassProbabilityImage::create(labels.cols, labels.rows, num_classes);
  const float rest = (1.0f - p_true) / static_cast<float>(std::max(1, num_classes - 1));
  for (int v = 0; v < labels.rows; ++v) {
    for (int u = 0; u < labels.cols; ++u) {
      const ClassId cls = labels.at<std::uint16_t>(v, u);
      if (cls == kIgnoreLabel || cls >= num_classes) continue;
      float* p = image.pixel(u, v);
      for (int c = 0; c < num_classes; ++c) p[c] = c == cls ? p_true : rest;
      image.setPrediction(u, v);
    }
  }
  return image;
}

inline PinholeCamera smallCamera(int width = 64, int height = 48, double f = 50.0) {
  auto camera = PinholeCamera::create(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0);
  SEMMAP_CHECK(camera.isOk()) << camera.status().toString();
  return *camera;
}

}  // namespace semmap::testing
