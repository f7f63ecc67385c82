#include "ray_cast.h"

#include <algorithm>
#include <cmath>

namespace semmap::internal {
namespace {

using Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();

// A ray's entry and exit of a solid, with the solid's outward normals there.
struct Span {
  double t0 = -kInf, t1 = kInf;
  Vector3d n0 = Vector3d::Zero(), n1 = Vector3d::Zero();
  bool empty() const { return !(t0 <= t1); }
};

Span emptySpan() {
  Span s;
  s.t0 = kInf;
  s.t1 = -kInf;
  return s;
}

Span intersect(const Span& a, const Span& b) {
  Span s = a;
  if (b.t0 > s.t0) {
    s.t0 = b.t0;
    s.n0 = b.n0;
  }
  if (b.t1 < s.t1) {
    s.t1 = b.t1;
    s.n1 = b.n1;
  }
  return s;
}

Span boxSpan(const Vector3d& o, const Vector3d& d, const Vector3d& lo, const Vector3d& hi) {
  Span s;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (o[a] < lo[a] || o[a] > hi[a]) return emptySpan();
      continue;
    }
    const double inv = 1.0 / d[a];
    double ta = (lo[a] - o[a]) * inv;
    double tb = (hi[a] - o[a]) * inv;
    double sa = -1.0, sb = 1.0;  // outward normal signs at lo / hi
    if (ta > tb) {
      std::swap(ta, tb);
      std::swap(sa, sb);
    }
    if (ta > s.t0) {
      s.t0 = ta;
      s.n0 = Vector3d::Zero();
      s.n0[a] = sa;
    }
    if (tb < s.t1) {
      s.t1 = tb;
      s.n1 = Vector3d::Zero();
      s.n1[a] = sb;
    }
    if (s.t0 > s.t1) return emptySpan();
  }
  return s;
}

Span slabZSpan(const Vector3d& o, const Vector3d& d, double z0, double z1) {
  if (std::abs(d.z()) < 1e-15) {
    if (o.z() < z0 || o.z() > z1) return emptySpan();
    return Span{};
  }
  Span s;
  const double inv = 1.0 / d.z();
  double ta = (z0 - o.z()) * inv, tb = (z1 - o.z()) * inv;
  Vector3d na(0, 0, -1), nb(0, 0, 1);
  if (ta > tb) {
    std::swap(ta, tb);
    std::swap(na, nb);
  }
  s.t0 = ta;
  s.t1 = tb;
  s.n0 = na;
  s.n1 = nb;
  return s;
}

// The real roots t0 <= t1 of a t^2 + b t + c (a > 0), computed without the
// cancellation of the textbook formula; false when there are none.
bool quadraticRoots(double a, double b, double c, double& t0, double& t1) {
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0) return false;
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  t0 = q / a;
  t1 = (q != 0.0) ? c / q : t0;
  if (t0 > t1) std::swap(t0, t1);
  return true;
}

// Infinite cylinder about the z axis through the origin.
Span cylinderSpan(const Vector3d& o, const Vector3d& d, double r) {
  const double a = d.x() * d.x() + d.y() * d.y();
  const double c = o.x() * o.x() + o.y() * o.y() - r * r;
  if (a < 1e-30) return c <= 0.0 ? Span{} : emptySpan();
  const double b = 2.0 * (o.x() * d.x() + o.y() * d.y());
  double t0, t1;
  if (!quadraticRoots(a, b, c, t0, t1)) return emptySpan();
  Span s;
  s.t0 = t0;
  s.t1 = t1;
  const Vector3d p0 = o + t0 * d, p1 = o + t1 * d;
  s.n0 = Vector3d(p0.x(), p0.y(), 0.0);
  s.n1 = Vector3d(p1.x(), p1.y(), 0.0);
  return s;
}

Span sphereSpan(const Vector3d& o, const Vector3d& d, const Vector3d& centre, double r) {
  const Vector3d oc = o - centre;
  const double a = d.squaredNorm();
  const double b = 2.0 * oc.dot(d);
  const double c = oc.squaredNorm() - r * r;
  double t0, t1;
  if (!quadraticRoots(a, b, c, t0, t1)) return emptySpan();
  Span s;
  s.t0 = t0;
  s.t1 = t1;
  s.n0 = oc + t0 * d;
  s.n1 = oc + t1 * d;
  return s;
}

// First entry into `s` inside (t_min, t_max).
bool firstEntry(const Span& s, double t_min, double t_max, double& t, Vector3d& n) {
  if (s.empty() || s.t0 <= t_min || s.t0 >= t_max) return false;
  t = s.t0;
  n = s.n0;
  return true;
}

// First entry into a − b.
bool firstEntryDifference(const Span& a, const Span& b, double t_min, double t_max, double& t,
                          Vector3d& n) {
  if (a.empty()) return false;
  if (b.empty() || b.t1 <= a.t0 || b.t0 >= a.t1) return firstEntry(a, t_min, t_max, t, n);
  if (a.t0 < b.t0) {
    Span piece = a;
    piece.t1 = b.t0;
    piece.n1 = -b.n0;
    if (firstEntry(piece, t_min, t_max, t, n)) return true;
  }
  if (b.t1 < a.t1) {
    Span piece = a;
    if (b.t1 > a.t0) {
      piece.t0 = b.t1;
      piece.n0 = -b.n1;
    }
    if (firstEntry(piece, t_min, t_max, t, n)) return true;
  }
  return false;
}

// Slab test with a precomputed inverse direction: the entry t into the box
// and the axis/sign of the entered face; false when the entry is not inside
// (t_min, t_max). Camera rays never start inside objects or the table.
bool fastBoxEntry(const Vector3d& o, const Vector3d& inv_d, const Vector3d& lo, const Vector3d& hi,
                  double t_min, double t_max, double& t, Vector3d* n) {
  double t0 = -kInf, t1 = kInf;
  int axis = 0;
  double sign = -1.0;
  for (int a = 0; a < 3; ++a) {
    double ta = (lo[a] - o[a]) * inv_d[a];
    double tb = (hi[a] - o[a]) * inv_d[a];
    double sa = -1.0;
    if (ta > tb) {
      std::swap(ta, tb);
      sa = 1.0;
    }
    // NaN (0·inf, ray in the face plane) compares false and leaves the bounds.
    if (ta > t0) {
      t0 = ta;
      axis = a;
      sign = sa;
    }
    if (tb < t1) t1 = tb;
  }
  if (!(t0 <= t1) || t0 <= t_min || t0 >= t_max) return false;
  t = t0;
  if (n) {
    *n = Vector3d::Zero();
    (*n)[axis] = sign;
  }
  return true;
}

// Whether the ray overlaps the box anywhere in (t_min, t_max).
bool overlapsBox(const Vector3d& o, const Vector3d& inv_d, const Vector3d& lo, const Vector3d& hi,
                 double t_min, double t_max) {
  double t0 = t_min, t1 = t_max;
  for (int a = 0; a < 3; ++a) {
    double ta = (lo[a] - o[a]) * inv_d[a];
    double tb = (hi[a] - o[a]) * inv_d[a];
    if (ta > tb) std::swap(ta, tb);
    if (ta > t0) t0 = ta;
    if (tb < t1) t1 = tb;
  }
  return t0 <= t1;
}

double torusSdf(const Vector3d& q, double major, double minor) {
  const double k = std::hypot(q.x(), q.z()) - major;
  return std::hypot(k, q.y()) - minor;
}

// Torus about the local y axis, by sphere tracing inside its bounding box.
bool hitTorus(const Vector3d& o, const Vector3d& d, double major, double minor, double t_min,
              double t_max, double& t, Vector3d& n) {
  const double ext = major + minor;
  const Span box = boxSpan(o, d, Vector3d(-ext, -minor, -ext), Vector3d(ext, minor, ext));
  if (box.empty()) return false;
  const double len = d.norm();
  const Vector3d dir = d / len;
  double s = std::max(box.t0, t_min) * len;
  const double s_end = std::min(box.t1, t_max) * len;
  constexpr double kEpsM = 1e-6;
  for (int i = 0; i < 160 && s <= s_end; ++i) {
    const Vector3d q = o + s * dir;
    const double f = torusSdf(q, major, minor);
    if (f < kEpsM) {
      t = s / len;
      if (t <= t_min || t >= t_max) return false;
      const double k = std::hypot(q.x(), q.z());
      const Vector3d ring = k > 1e-12 ? Vector3d(q.x() * major / k, 0.0, q.z() * major / k)
                                      : Vector3d(major, 0.0, 0.0);
      n = q - ring;
      return true;
    }
    s += f;
  }
  return false;
}

}  // namespace

bool hitShape(const ObjectShape& shape, const Vector3d& o, const Vector3d& d, double t_min,
              double t_max, double& t, Vector3d& n) {
  switch (shape.kind) {
    case ShapeKind::kBox: {
      const Vector3d half(0.5 * shape.box_size_m.x(), 0.5 * shape.box_size_m.y(), 0.0);
      return firstEntry(boxSpan(o, d, -half, Vector3d(half.x(), half.y(), shape.box_size_m.z())),
                        t_min, t_max, t, n);
    }
    case ShapeKind::kCan:
      return firstEntry(
          intersect(cylinderSpan(o, d, shape.radius_m), slabZSpan(o, d, 0.0, shape.height_m)),
          t_min, t_max, t, n);
    case ShapeKind::kBottle: {
      bool hit = firstEntry(
          intersect(cylinderSpan(o, d, shape.radius_m), slabZSpan(o, d, 0.0, shape.height_m)),
          t_min, t_max, t, n);
      double t2;
      Vector3d n2;
      if (firstEntry(
              intersect(cylinderSpan(o, d, shape.neck_radius_m),
                        slabZSpan(o, d, shape.height_m, shape.height_m + shape.neck_height_m)),
              t_min, hit ? t : t_max, t2, n2)) {
        t = t2;
        n = n2;
        hit = true;
      }
      return hit;
    }
    case ShapeKind::kMug: {
      const Span outer =
          intersect(cylinderSpan(o, d, shape.radius_m), slabZSpan(o, d, 0.0, shape.height_m));
      // The cavity reaches above the rim so the top stays open.
      const Span cavity = intersect(cylinderSpan(o, d, shape.radius_m - shape.wall_m),
                                    slabZSpan(o, d, shape.bottom_m, shape.height_m + 1.0));
      bool hit = firstEntryDifference(outer, cavity, t_min, t_max, t, n);
      const Vector3d centre(shape.radius_m + shape.handle_major_m - 0.5 * shape.wall_m, 0.0,
                            0.5 * shape.height_m);
      double th;
      Vector3d nh;
      if (hitTorus(o - centre, d, shape.handle_major_m, shape.handle_minor_m, t_min,
                   hit ? t : t_max, th, nh)) {
        // The half of the ring inside the body is hidden by the wall (or lies
        // in the cavity, where a real handle has no material).
        const Vector3d p = o + th * d;
        if (p.x() >= shape.radius_m - 0.5 * shape.wall_m) {
          t = th;
          n = nh;
          hit = true;
        }
      }
      return hit;
    }
    case ShapeKind::kBowl: {
      const Vector3d c(0.0, 0.0, shape.center_z_m);
      const Span outer =
          intersect(sphereSpan(o, d, c, shape.radius_m), slabZSpan(o, d, 0.0, shape.height_m));
      const Span inner = sphereSpan(o, d, c, shape.radius_m - shape.wall_m);
      return firstEntryDifference(outer, inner, t_min, t_max, t, n);
    }
  }
  return false;
}

RayCaster::RayCaster(const Scene& scene) : scene_(scene) {
  const Table& table = scene.table;
  const double hx = table.top_half_extent_m.x(), hy = table.top_half_extent_m.y();
  table_boxes_W_.push_back(
      {Vector3d(-hx, -hy, table.top_z_m - table.thickness_m), Vector3d(hx, hy, table.top_z_m)});
  const double leg_top = table.top_z_m - table.thickness_m;
  for (int i = 0; i < 4; ++i) {
    const double sx = (i & 1) ? 1.0 : -1.0, sy = (i & 2) ? 1.0 : -1.0;
    const double cx = sx * (hx - table.leg_m), cy = sy * (hy - table.leg_m);
    const double h = 0.5 * table.leg_m;
    table_boxes_W_.push_back({Vector3d(cx - h, cy - h, 0.0), Vector3d(cx + h, cy + h, leg_top)});
  }
  Eigen::AlignedBox3d cluster(Vector3d(-hx, -hy, 0.0), Vector3d(hx, hy, table.top_z_m));
  for (const SceneObject& object : scene.objects) {
    PreparedObject p;
    p.object = &object;
    p.R_W_O = Eigen::AngleAxisd(object.yaw_rad, Vector3d::UnitZ()).toRotationMatrix();
    p.R_O_W = p.R_W_O.transpose();
    const Eigen::AlignedBox3d box_W = objectBoxW(object);
    p.lo_W = box_W.min().array() - 1e-6;
    p.hi_W = box_W.max().array() + 1e-6;
    cluster.extend(box_W);
    objects_.push_back(p);
  }
  cluster_lo_W_ = cluster.min().array() - 1e-6;
  cluster_hi_W_ = cluster.max().array() + 1e-6;
}

bool RayCaster::cast(const Vector3d& o_W, const Vector3d& d_W, double t_min,
                     SurfaceHit& hit) const {
  const Vector3d inv_d = d_W.cwiseInverse();
  const Room& room = scene_.room;
  const Vector3d room_lo(-room.half_extent_m.x(), -room.half_extent_m.y(), 0.0);
  const Vector3d room_hi(room.half_extent_m.x(), room.half_extent_m.y(), room.height_m);
  // From inside the room the ray leaves through the nearest exit plane.
  double best = kInf;
  int exit_axis = -1;
  for (int a = 0; a < 3; ++a) {
    if (d_W[a] == 0.0) continue;
    const double t = ((d_W[a] > 0.0 ? room_hi[a] : room_lo[a]) - o_W[a]) * inv_d[a];
    if (t < best) {
      best = t;
      exit_axis = a;
    }
  }
  bool found = false;
  if (exit_axis >= 0 && best > t_min && best < kInf) {
    found = true;
    hit.t = best;
    hit.normal_W = Vector3d::Zero();
    hit.normal_W[exit_axis] = d_W[exit_axis] > 0.0 ? -1.0 : 1.0;  // inner side
    hit.p_texture = o_W + best * d_W;
    hit.material = exit_axis != 2 ? &room.walls : (d_W.z() > 0.0 ? &room.ceiling : &room.floor);
    hit.class_id = kBackgroundClass;
    hit.instance_id = 0;
  } else {
    best = kInf;
  }
  if (!overlapsBox(o_W, inv_d, cluster_lo_W_, cluster_hi_W_, t_min, best)) return found;

  double t;
  Vector3d n;
  for (const auto& box : table_boxes_W_) {
    if (fastBoxEntry(o_W, inv_d, box.first, box.second, t_min, best, t, &n)) {
      best = t;
      found = true;
      hit.t = t;
      hit.normal_W = n;
      hit.p_texture = o_W + t * d_W;
      hit.material = &scene_.table.material;
      hit.class_id = kBackgroundClass;
      hit.instance_id = 0;
    }
  }
  for (const PreparedObject& p : objects_) {
    if (!overlapsBox(o_W, inv_d, p.lo_W, p.hi_W, t_min, best)) continue;
    const Vector3d o_O = p.R_O_W * (o_W - p.object->position_W);
    const Vector3d d_O = p.R_O_W * d_W;
    if (hitShape(p.object->shape, o_O, d_O, t_min, best, t, n)) {
      best = t;
      found = true;
      hit.t = t;
      hit.normal_W = p.R_W_O * n;
      hit.p_texture = o_O + t * d_O;
      hit.material = &p.object->material;
      hit.class_id = p.object->class_id;
      hit.instance_id = static_cast<std::uint16_t>(p.object->instance_id);
    }
  }
  if (found) hit.normal_W.normalize();
  return found;
}

}  // namespace semmap::internal
