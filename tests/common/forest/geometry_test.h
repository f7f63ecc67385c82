#pragma once

// Synthetic depth images of known geometry for the geometric feature
// families (issue 23): a tilted plane, a cylinder, and a posed view of a
// floor with a box on it.

#include <cmath>
#include <cstdint>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/camera/rgbd_frame.h"

namespace semmap::testing {

inline PinholeCamera geometryCamera(int w = 160, int h = 120) {
  return PinholeCamera::create(w, h, 525.0 * w / 640.0, 525.0 * w / 640.0, (w - 1) / 2.0,
                               (h - 1) / 2.0)
      .value();
}

/// Depth of the plane n·p_C = c (camera frame) along each pixel's ray; 0
/// where the ray misses it.
inline cv::Mat planeDepth(const PinholeCamera& cam, const Eigen::Vector3d& n, double c) {
  cv::Mat depth(cam.height(), cam.width(), CV_32FC1, cv::Scalar(0.0f));
  for (int v = 0; v < cam.height(); ++v) {
    for (int u = 0; u < cam.width(); ++u) {
      const Eigen::Vector3d r = cam.rayAtUnitDepth(u, v);
      const double d = c / n.dot(r);
      if (d > 0.0) depth.at<float>(v, u) = static_cast<float>(d);
    }
  }
  return depth;
}

/// A vertical cylinder (axis along the camera's y) of radius `radius_m`
/// whose axis passes through (0, ·, axis_z_m): depth of its front surface,
/// 0 where a ray misses it.
inline cv::Mat cylinderDepth(const PinholeCamera& cam, double radius_m, double axis_z_m) {
  cv::Mat depth(cam.height(), cam.width(), CV_32FC1, cv::Scalar(0.0f));
  for (int v = 0; v < cam.height(); ++v) {
    for (int u = 0; u < cam.width(); ++u) {
      const double a = cam.rayAtUnitDepth(u, v).x();
      // (d·a)² + (d − z0)² = R²
      const double A = a * a + 1.0, B = -2.0 * axis_z_m,
                   C = axis_z_m * axis_z_m - radius_m * radius_m;
      const double disc = B * B - 4.0 * A * C;
      if (disc < 0.0) continue;
      depth.at<float>(v, u) = static_cast<float>((-B - std::sqrt(disc)) / (2.0 * A));
    }
  }
  return depth;
}

/// A posed frame over a floor at world height `floor_z_m` (up = +z), seen
/// from `camera_z_m` looking forward and down; pixels in the box
/// [u0, u1) × [v0, v1) see a horizontal box top at `box_z_m` instead.
/// Grey colour; labels 1 on the box, 0 on the floor.
inline RgbdFrame floorFrame(double floor_z_m, double camera_z_m, double box_z_m, int u0, int u1,
                            int v0, int v1, int w = 160, int h = 120) {
  RgbdFrame f;
  f.name = "floor";
  f.camera = geometryCamera(w, h);
  const Eigen::Vector3d forward = Eigen::Vector3d(0.0, 1.0, -1.2).normalized();
  const Eigen::Vector3d x_C = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d y_C = forward.cross(x_C);
  Eigen::Matrix3d R;
  R.col(0) = x_C;
  R.col(1) = y_C;
  R.col(2) = forward;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(0.3, -0.2, camera_z_m);
  f.T_W_C = T;
  f.color = cv::Mat(h, w, CV_8UC3, cv::Scalar(120, 120, 120));
  f.depth_m = cv::Mat(h, w, CV_32FC1, cv::Scalar(0.0f));
  f.labels = cv::Mat(h, w, CV_16UC1, cv::Scalar(0));
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const bool box = u >= u0 && u < u1 && v >= v0 && v < v1;
      const double z = box ? box_z_m : floor_z_m;
      const Eigen::Vector3d dir = R * f.camera.rayAtUnitDepth(u, v);
      if (!(dir.z() < 0.0)) continue;
      const double d = (z - camera_z_m) / dir.z();
      if (d > 0.1 && d < 10.0) f.depth_m.at<float>(v, u) = static_cast<float>(d);
      if (box) {
        f.labels.at<std::uint16_t>(v, u) = 1;
        f.color.at<cv::Vec3b>(v, u) = cv::Vec3b(200, 40, 40);
      }
    }
  }
  return f;
}

}  // namespace semmap::testing
