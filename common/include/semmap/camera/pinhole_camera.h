#pragma once

#include <array>
#include <optional>

#include <Eigen/Core>

#include "semmap/core/result.h"

namespace semmap {

/// Pinhole intrinsics with optional Brown–Conrady distortion (k1 k2 p1 p2 k3,
/// OpenCV's order). Pixel centres are at integer coordinates: pixel (u, v)
/// covers [u−0.5, u+0.5). Value type; all methods const and thread safe.
///
/// Back-projection of pixel (u,v) with depth d (metres, along the optical
/// axis): p_C = d·((x, y, 1)) with (x, y) the undistorted normalised
/// coordinates; without distortion x = (u−cx)/fx (SPEC §1).
class PinholeCamera {
 public:
  struct Intrinsics {
    int width_px = 640;
    int height_px = 480;
    double fx = 525.0;
    double fy = 525.0;
    double cx = 319.5;
    double cy = 239.5;
    std::array<double, 5> distortion{0, 0, 0, 0, 0};  ///< k1 k2 p1 p2 k3
  };

  /// Largest image side accepted anywhere (a bound for hostile input).
  static constexpr int kMaxImageSidePx = 8192;

  PinholeCamera() = default;
  /// kInvalidArgument for non-positive or absurd sizes/focals, a principal
  /// point far outside the image, or non-finite values.
  static Result<PinholeCamera> create(const Intrinsics& intrinsics);
  /// Convenience for the common distortion-free case.
  static Result<PinholeCamera> create(int width_px, int height_px, double fx, double fy, double cx,
                                      double cy);

  const Intrinsics& intrinsics() const { return k_; }
  int width() const { return k_.width_px; }
  int height() const { return k_.height_px; }
  double fx() const { return k_.fx; }
  double fy() const { return k_.fy; }
  double cx() const { return k_.cx; }
  double cy() const { return k_.cy; }
  bool hasDistortion() const { return has_distortion_; }

  /// Projects p_C to pixel coordinates (continuous). nullopt when z ≤ 0.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_C) const;
  /// As project(), rounded, and nullopt unless inside the image.
  std::optional<Eigen::Vector2i> projectToPixel(const Eigen::Vector3d& p_C) const;
  /// Back-projects pixel coordinates (u, v) at depth_m (z) into the camera.
  Eigen::Vector3d backProject(double u, double v, double depth_m) const;
  /// The unit-depth ray (x, y, 1) through (u, v), undistorted.
  Eigen::Vector3d rayAtUnitDepth(double u, double v) const;

  bool inImage(double u, double v) const {
    return u > -0.5 && v > -0.5 && u < k_.width_px - 0.5 && v < k_.height_px - 0.5;
  }

  /// The same camera for an image resized to width×height (focals and
  /// principal point scaled; distortion coefficients unchanged).
  Result<PinholeCamera> scaled(int width_px, int height_px) const;

  friend bool operator==(const PinholeCamera& a, const PinholeCamera& b);

 private:
  explicit PinholeCamera(const Intrinsics& k);
  Eigen::Vector2d distort(const Eigen::Vector2d& xy) const;
  Eigen::Vector2d undistort(const Eigen::Vector2d& xy_distorted) const;

  Intrinsics k_;
  bool has_distortion_ = false;
};

}  // namespace semmap
