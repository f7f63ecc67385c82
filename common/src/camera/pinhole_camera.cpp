#include "semmap/camera/pinhole_camera.h"

#include <cmath>
#include <string>

#include "semmap/camera/input_limits.h"

namespace semmap {

PinholeCamera::PinholeCamera(const Intrinsics& k) : k_(k) {
  has_distortion_ = false;
  for (double d : k_.distortion) has_distortion_ |= d != 0.0;
}

Result<PinholeCamera> PinholeCamera::create(const Intrinsics& k) {
  auto bad = [](const std::string& m) { return invalidArgumentError("intrinsics: " + m); };
  if (k.width_px <= 0 || k.height_px <= 0 || k.width_px > kMaxImageSidePx ||
      k.height_px > kMaxImageSidePx) {
    return bad("image size " + std::to_string(k.width_px) + "x" + std::to_string(k.height_px) +
               " must be in 1.." + std::to_string(kMaxImageSidePx));
  }
  const auto focal_ok = [](double f) { return f >= kMinFocalPx && f <= kMaxFocalPx; };
  if (!focal_ok(k.fx) || !focal_ok(k.fy)) {
    return bad("focal lengths fx=" + std::to_string(k.fx) + " fy=" + std::to_string(k.fy) +
               " must be in [" + std::to_string(kMinFocalPx) + ", " + std::to_string(kMaxFocalPx) +
               "] pixels");
  }
  if (!std::isfinite(k.cx) || !std::isfinite(k.cy) || k.cx < -k.width_px ||
      k.cx > 2.0 * k.width_px || k.cy < -k.height_px || k.cy > 2.0 * k.height_px) {
    return bad("principal point (" + std::to_string(k.cx) + ", " + std::to_string(k.cy) +
               ") is far outside the " + std::to_string(k.width_px) + "x" +
               std::to_string(k.height_px) + " image");
  }
  for (double d : k.distortion) {
    if (!std::isfinite(d) || std::abs(d) > 100.0)
      return bad("distortion coefficient not finite or absurd");
  }
  return PinholeCamera(k);
}

Result<PinholeCamera> PinholeCamera::create(int width_px, int height_px, double fx, double fy,
                                            double cx, double cy) {
  Intrinsics k;
  k.width_px = width_px;
  k.height_px = height_px;
  k.fx = fx;
  k.fy = fy;
  k.cx = cx;
  k.cy = cy;
  return create(k);
}

Eigen::Vector2d PinholeCamera::distort(const Eigen::Vector2d& xy) const {
  const auto& d = k_.distortion;
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  const double dx = 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x);
  const double dy = d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y;
  return {x * radial + dx, y * radial + dy};
}

Eigen::Vector2d PinholeCamera::undistort(const Eigen::Vector2d& xy_d) const {
  // Fixed-point iteration as in OpenCV's undistortPoints; converges in a few
  // steps for the mild distortion of RGB-D sensors.
  Eigen::Vector2d xy = xy_d;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector2d err = distort(xy) - xy_d;
    xy -= err;
    if (err.squaredNorm() < 1e-24) break;
  }
  return xy;
}

std::optional<Eigen::Vector2d> PinholeCamera::project(const Eigen::Vector3d& p_C) const {
  if (!(p_C.z() > 0.0)) return std::nullopt;
  Eigen::Vector2d xy(p_C.x() / p_C.z(), p_C.y() / p_C.z());
  if (has_distortion_) xy = distort(xy);
  return Eigen::Vector2d(k_.fx * xy.x() + k_.cx, k_.fy * xy.y() + k_.cy);
}

std::optional<Eigen::Vector2i> PinholeCamera::projectToPixel(const Eigen::Vector3d& p_C) const {
  auto uv = project(p_C);
  if (!uv || !inImage(uv->x(), uv->y())) return std::nullopt;
  return Eigen::Vector2i(static_cast<int>(std::lround(uv->x())),
                         static_cast<int>(std::lround(uv->y())));
}

Eigen::Vector3d PinholeCamera::rayAtUnitDepth(double u, double v) const {
  Eigen::Vector2d xy((u - k_.cx) / k_.fx, (v - k_.cy) / k_.fy);
  if (has_distortion_) xy = undistort(xy);
  return {xy.x(), xy.y(), 1.0};
}

Eigen::Vector3d PinholeCamera::backProject(double u, double v, double depth_m) const {
  return depth_m * rayAtUnitDepth(u, v);
}

Result<PinholeCamera> PinholeCamera::scaled(int width_px, int height_px) const {
  Intrinsics k = k_;
  const double sx = static_cast<double>(width_px) / k_.width_px;
  const double sy = static_cast<double>(height_px) / k_.height_px;
  k.width_px = width_px;
  k.height_px = height_px;
  k.fx *= sx;
  k.fy *= sy;
  // Pixel centres at integers: the image edge (−0.5) is what scales.
  k.cx = (k_.cx + 0.5) * sx - 0.5;
  k.cy = (k_.cy + 0.5) * sy - 0.5;
  return create(k);
}

bool operator==(const PinholeCamera& a, const PinholeCamera& b) {
  return a.k_.width_px == b.k_.width_px && a.k_.height_px == b.k_.height_px && a.k_.fx == b.k_.fx &&
         a.k_.fy == b.k_.fy && a.k_.cx == b.k_.cx && a.k_.cy == b.k_.cy &&
         a.k_.distortion == b.k_.distortion;
}

}  // namespace semmap
