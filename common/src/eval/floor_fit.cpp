#include "semmap/eval/floor_fit.h"

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

namespace semmap {

Status FloorFitOptions::validate() const {
  if (pixel_step < 1 || pixel_step > 64) {
    return invalidArgumentError("floor fit: pixel_step must be in 1..64, got " +
                                std::to_string(pixel_step));
  }
  if (!(inlier_distance_m > 0.0) || !std::isfinite(inlier_distance_m)) {
    return invalidArgumentError("floor fit: inlier_distance_m must be positive and finite");
  }
  return okStatus();
}

namespace {

struct Plane {
  Eigen::Vector3d normal;
  Eigen::Vector3d centroid;
};

// Least-squares plane of the points whose distance from `prior` is at most
// `max_distance` (all of them without a prior).
std::optional<Plane> fitPlane(const std::vector<Eigen::Vector3f>& points,
                              const std::optional<Plane>& prior, double max_distance) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  std::size_t n = 0;
  for (const Eigen::Vector3f& pf : points) {
    const Eigen::Vector3d p = pf.cast<double>();
    if (prior && std::abs(prior->normal.dot(p - prior->centroid)) > max_distance) continue;
    sum += p;
    outer += p * p.transpose();
    ++n;
  }
  if (n < 3) return std::nullopt;
  const Eigen::Vector3d mean = sum / static_cast<double>(n);
  const Eigen::Matrix3d cov = outer / static_cast<double>(n) - mean * mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  if (solver.info() != Eigen::Success) return std::nullopt;
  // Eigenvalues ascending: column 0 is the direction of least spread.
  return Plane{solver.eigenvectors().col(0).normalized(), mean};
}

}  // namespace

Result<FloorFit> fitFloor(const FrameSource& source, ClassId floor_class,
                          const FloorFitOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (!source.hasPoses()) {
    return invalidArgumentError("floor fit: " + source.path() +
                                " has no poses (the floor is fitted in the world frame)");
  }
  if (!source.classTable().has_value()) {
    return invalidArgumentError("floor fit: " + source.path() +
                                " has no labels (give the label folder, e.g. --labels)");
  }
  std::vector<Eigen::Vector3f> points;
  Eigen::Vector3d camera_sum = Eigen::Vector3d::Zero();
  std::size_t posed = 0;
  FloorFit fit;
  const int step = options.pixel_step;
  for (std::size_t i = 0; i < source.size(); ++i) {
    SEMMAP_ASSIGN_OR_RETURN(const RgbdFrame frame, source.read(i));
    if (!frame.T_W_C.has_value() || frame.labels.empty() || frame.depth_m.empty()) continue;
    const Eigen::Isometry3d& T = *frame.T_W_C;
    camera_sum += T.translation();
    ++posed;
    std::size_t seen = 0;
    for (int v = 0; v < frame.depth_m.rows; v += step) {
      const float* d = frame.depth_m.ptr<float>(v);
      const std::uint16_t* l = frame.labels.ptr<std::uint16_t>(v);
      for (int u = 0; u < frame.depth_m.cols; u += step) {
        if (l[u] != floor_class || !(d[u] > 0.0f)) continue;
        points.push_back((T * frame.camera.backProject(u, v, d[u])).cast<float>());
        ++seen;
      }
    }
    if (seen > 0) ++fit.frames;
  }
  constexpr std::size_t kMinPoints = 100;
  if (points.size() < kMinPoints) {
    return failedPreconditionError("floor fit: " + std::to_string(points.size()) +
                                   " floor pixels in " + std::to_string(source.size()) +
                                   " frames of " + source.path() + ", need at least " +
                                   std::to_string(kMinPoints));
  }
  std::optional<Plane> plane = fitPlane(points, std::nullopt, 0.0);
  if (plane) plane = fitPlane(points, plane, options.inlier_distance_m);
  if (!plane) return failedPreconditionError("floor fit: the floor points span no plane");
  const Eigen::Vector3d cameras = camera_sum / static_cast<double>(posed);
  // The cameras look at the floor from above it.
  if (plane->normal.dot(cameras - plane->centroid) < 0.0) plane->normal = -plane->normal;
  fit.up_W = plane->normal;
  fit.floor_height_m = plane->normal.dot(plane->centroid);
  double sq = 0.0;
  for (const Eigen::Vector3f& pf : points) {
    const double dist = plane->normal.dot(pf.cast<double>() - plane->centroid);
    if (std::abs(dist) > options.inlier_distance_m) continue;
    sq += dist * dist;
    ++fit.points;
  }
  fit.rms_m = fit.points > 0 ? std::sqrt(sq / static_cast<double>(fit.points)) : 0.0;
  return fit;
}

}  // namespace semmap
