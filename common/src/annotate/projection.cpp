#include "semmap/annotate/projection.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace semmap::annotate {

std::string_view toString(SeedSkip skip) {
  switch (skip) {
    case SeedSkip::kNone:
      return "applied";
    case SeedSkip::kNoSeedDepth:
      return "no depth at the seed";
    case SeedSkip::kBehindCamera:
      return "behind the camera";
    case SeedSkip::kOutsideImage:
      return "outside the image";
    case SeedSkip::kNoDepthThere:
      return "no depth where it lands";
    case SeedSkip::kDifferentSurface:
      return "different surface";
    case SeedSkip::kSeedUnusable:
      return "seed pixel unusable";
  }
  return "unknown";
}

Status SurfaceTolerance::validate() const {
  if (!(absolute_m >= 0.0f) || !(absolute_m <= 10.0f))
    return invalidArgumentError("surface tolerance absolute_m must be in [0, 10] m");
  if (!(relative >= 0.0f) || !(relative <= 1.0f))
    return invalidArgumentError("surface tolerance relative must be in [0, 1]");
  return okStatus();
}

std::optional<Eigen::Vector3d> seedPointW(const Eigen::Vector2i& seed_px, const cv::Mat& depth_m,
                                          const PinholeCamera& camera,
                                          const Eigen::Isometry3d& T_W_C) {
  if (seed_px.x() < 0 || seed_px.y() < 0 || seed_px.x() >= depth_m.cols ||
      seed_px.y() >= depth_m.rows)
    return std::nullopt;
  const float d = depth_m.at<float>(seed_px.y(), seed_px.x());
  if (!(d > 0.0f)) return std::nullopt;
  return T_W_C * camera.backProject(seed_px.x(), seed_px.y(), d);
}

ProjectedSeed projectSeed(const Eigen::Vector3d& p_W, const PinholeCamera& camera,
                          const Eigen::Isometry3d& T_W_C, const cv::Mat& depth_m,
                          const SurfaceTolerance& tolerance) {
  ProjectedSeed out;
  const Eigen::Vector3d p_C = T_W_C.inverse() * p_W;
  out.z_m = p_C.z();
  if (!(p_C.z() > 1e-6)) {
    out.skip = SeedSkip::kBehindCamera;
    return out;
  }
  const auto uv = camera.project(p_C);
  if (!uv || !camera.inImage(uv->x(), uv->y())) {
    out.skip = SeedSkip::kOutsideImage;
    return out;
  }
  const int u = std::clamp(static_cast<int>(std::lround(uv->x())), 0, camera.width() - 1);
  const int v = std::clamp(static_cast<int>(std::lround(uv->y())), 0, camera.height() - 1);
  out.px = {u, v};
  const float d = depth_m.at<float>(v, u);
  if (!(d > 0.0f)) {
    out.skip = SeedSkip::kNoDepthThere;
    return out;
  }
  if (std::abs(static_cast<double>(d) - p_C.z()) > tolerance.at(p_C.z())) {
    out.skip = SeedSkip::kDifferentSurface;
    return out;
  }
  return out;
}

std::vector<Eigen::Vector3d> boxPointsW(const cv::Rect& box_px, const cv::Mat& depth_m,
                                        const PinholeCamera& camera, const Eigen::Isometry3d& T_W_C,
                                        int stride_px) {
  std::vector<Eigen::Vector3d> points;
  const cv::Rect box = box_px & cv::Rect(0, 0, depth_m.cols, depth_m.rows);
  const int s = std::max(1, stride_px);
  for (int v = box.y; v < box.y + box.height; v += s) {
    const float* d = depth_m.ptr<float>(v);
    for (int u = box.x; u < box.x + box.width; u += s) {
      if (d[u] > 0.0f) points.push_back(T_W_C * camera.backProject(u, v, d[u]));
    }
  }
  return points;
}

std::optional<cv::Rect> projectBox(const std::vector<Eigen::Vector3d>& points_W,
                                   const PinholeCamera& camera, const Eigen::Isometry3d& T_W_C,
                                   std::size_t min_points, SeedSkip* reason) {
  const Eigen::Isometry3d T_C_W = T_W_C.inverse();
  std::size_t in_front = 0, inside = 0;
  int u0 = camera.width(), v0 = camera.height(), u1 = -1, v1 = -1;
  for (const Eigen::Vector3d& p_W : points_W) {
    const Eigen::Vector3d p_C = T_C_W * p_W;
    if (!(p_C.z() > 1e-6)) continue;
    ++in_front;
    const auto uv = camera.project(p_C);
    if (!uv || !camera.inImage(uv->x(), uv->y())) continue;
    ++inside;
    const int u = std::clamp(static_cast<int>(std::lround(uv->x())), 0, camera.width() - 1);
    const int v = std::clamp(static_cast<int>(std::lround(uv->y())), 0, camera.height() - 1);
    u0 = std::min(u0, u);
    v0 = std::min(v0, v);
    u1 = std::max(u1, u);
    v1 = std::max(v1, v);
  }
  const std::size_t need = std::max<std::size_t>(1, min_points);
  if (inside < need) {
    if (reason) *reason = in_front < need ? SeedSkip::kBehindCamera : SeedSkip::kOutsideImage;
    if (points_W.empty() && reason) *reason = SeedSkip::kNoSeedDepth;
    return std::nullopt;
  }
  if (reason) *reason = SeedSkip::kNone;
  return cv::Rect(u0, v0, u1 - u0 + 1, v1 - v0 + 1);
}

}  // namespace semmap::annotate
