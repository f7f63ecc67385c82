#pragma once

// Independent geometry for the synth tests: signed distance functions of
// the object shapes, written from the shape documentation in scene.h rather
// than from the renderer's ray casting, so the tests can catch its bugs.

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "semmap/synth/scene.h"

namespace semmap::synth::testing {

inline double sdfBox(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                     const Eigen::Vector3d& hi) {
  const Eigen::Vector3d c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  const Eigen::Vector3d q = (p - c).cwiseAbs() - h;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

/// Capped cylinder about z, radius r, z in [z0, z1].
inline double sdfCylinder(const Eigen::Vector3d& p, double r, double z0, double z1) {
  const double dx = std::hypot(p.x(), p.y()) - r;
  const double dz = std::abs(p.z() - 0.5 * (z0 + z1)) - 0.5 * (z1 - z0);
  return std::min(std::max(dx, dz), 0.0) + std::hypot(std::max(dx, 0.0), std::max(dz, 0.0));
}

inline double sdfSphere(const Eigen::Vector3d& p, const Eigen::Vector3d& c, double r) {
  return (p - c).norm() - r;
}

inline double sdfSlabZ(const Eigen::Vector3d& p, double z0, double z1) {
  return std::abs(p.z() - 0.5 * (z0 + z1)) - 0.5 * (z1 - z0);
}

/// Signed distance of p_O (object frame) to the solid of `s`.
inline double sdfShape(const ObjectShape& s, const Eigen::Vector3d& p) {
  switch (s.kind) {
    case ShapeKind::kBox: {
      const Eigen::Vector3d half(0.5 * s.box_size_m.x(), 0.5 * s.box_size_m.y(), 0.0);
      return sdfBox(p, -half, Eigen::Vector3d(half.x(), half.y(), s.box_size_m.z()));
    }
    case ShapeKind::kCan:
      return sdfCylinder(p, s.radius_m, 0.0, s.height_m);
    case ShapeKind::kBottle:
      return std::min(sdfCylinder(p, s.radius_m, 0.0, s.height_m),
                      sdfCylinder(p, s.neck_radius_m, s.height_m, s.height_m + s.neck_height_m));
    case ShapeKind::kMug: {
      const double body =
          std::max(sdfCylinder(p, s.radius_m, 0.0, s.height_m),
                   -sdfCylinder(p, s.radius_m - s.wall_m, s.bottom_m, s.height_m + 1.0));
      const Eigen::Vector3d q = p - Eigen::Vector3d(s.radius_m + s.handle_major_m - 0.5 * s.wall_m,
                                                    0.0, 0.5 * s.height_m);
      const double torus =
          std::hypot(std::hypot(q.x(), q.z()) - s.handle_major_m, q.y()) - s.handle_minor_m;
      return std::min(body, torus);
    }
    case ShapeKind::kBowl: {
      const Eigen::Vector3d c(0.0, 0.0, s.center_z_m);
      return std::max({sdfSphere(p, c, s.radius_m), -sdfSphere(p, c, s.radius_m - s.wall_m),
                       sdfSlabZ(p, 0.0, s.height_m)});
    }
  }
  return 1e9;
}

/// Distance of a world point to the background surfaces (room inside, table
/// top and legs).
inline double backgroundDistance(const Scene& scene, const Eigen::Vector3d& p) {
  const Room& r = scene.room;
  double d = std::min({std::abs(p.x() - r.half_extent_m.x()), std::abs(p.x() + r.half_extent_m.x()),
                       std::abs(p.y() - r.half_extent_m.y()), std::abs(p.y() + r.half_extent_m.y()),
                       std::abs(p.z()), std::abs(p.z() - r.height_m)});
  const Table& t = scene.table;
  const double hx = t.top_half_extent_m.x(), hy = t.top_half_extent_m.y();
  d = std::min(d, std::abs(sdfBox(p, {-hx, -hy, t.top_z_m - t.thickness_m}, {hx, hy, t.top_z_m})));
  for (int i = 0; i < 4; ++i) {
    const double cx = ((i & 1) ? 1 : -1) * (hx - t.leg_m), cy = ((i & 2) ? 1 : -1) * (hy - t.leg_m);
    const double h = 0.5 * t.leg_m;
    d = std::min(
        d, std::abs(sdfBox(p, {cx - h, cy - h, 0.0}, {cx + h, cy + h, t.top_z_m - t.thickness_m})));
  }
  return d;
}

}  // namespace semmap::synth::testing
