#include "semmap/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>

#include "random.h"
#include "semmap/core/strings.h"

namespace semmap::synth {
namespace {

using internal::Rng;

std::array<float, 3> hsvToRgb(double h, double s, double v) {
  const double hh = std::fmod(h, 1.0) * 6.0;
  const int sector = static_cast<int>(hh) % 6;
  const double f = hh - std::floor(hh);
  const double p = v * (1.0 - s);
  const double q = v * (1.0 - s * f);
  const double t = v * (1.0 - s * (1.0 - f));
  double r = v, g = t, b = p;
  switch (sector) {
    case 0:
      r = v;
      g = t;
      b = p;
      break;
    case 1:
      r = q;
      g = v;
      b = p;
      break;
    case 2:
      r = p;
      g = v;
      b = t;
      break;
    case 3:
      r = p;
      g = q;
      b = v;
      break;
    case 4:
      r = t;
      g = p;
      b = v;
      break;
    default:
      r = v;
      g = p;
      b = q;
      break;
  }
  return {static_cast<float>(r), static_cast<float>(g), static_cast<float>(b)};
}

std::array<float, 3> randomColour(Rng& rng) {
  // Value starts near black so some surfaces of every class are dark enough
  // for IR dropout; saturation up to 0.9 keeps some greys.
  const double h = rng.uniform();
  const double s = rng.uniform(0.0, 0.9);
  const double v = rng.uniform(0.04, 0.95);
  return hsvToRgb(h, s, v);
}

// The one material distribution for every surface of every class.
Material randomMaterial(Rng& rng, bool textured) {
  Material m;
  m.albedo_a = randomColour(rng);
  if (rng.bernoulli(0.5)) {
    m.albedo_b = randomColour(rng);
  } else {
    const float k = static_cast<float>(rng.uniform(0.4, 1.6));
    for (int c = 0; c < 3; ++c) m.albedo_b[c] = std::clamp(m.albedo_a[c] * k, 0.0f, 1.0f);
  }
  m.texture = TextureKind::kUniform;
  if (textured) {
    const double u = rng.uniform();
    m.texture = u < 0.3    ? TextureKind::kUniform
                : u < 0.55 ? TextureKind::kStripes
                : u < 0.75 ? TextureKind::kChecker
                           : TextureKind::kNoise;
  }
  m.scale_m = 0.01 * std::pow(15.0, rng.uniform());  // log-uniform 1–15 cm
  m.axis = rng.index(3);
  m.noise_seed = static_cast<std::uint32_t>(rng.next() >> 32);
  return m;
}

ObjectShape randomShape(Rng& rng, ClassId cls) {
  ObjectShape s;
  switch (cls) {
    case kMugClass: {
      s.kind = ShapeKind::kMug;
      s.radius_m = rng.uniform(0.035, 0.05);
      s.height_m = rng.uniform(0.08, 0.11);
      s.wall_m = rng.uniform(0.004, 0.007);
      s.bottom_m = rng.uniform(0.006, 0.01);
      s.handle_minor_m = rng.uniform(0.005, 0.008);
      s.handle_major_m =
          std::min(rng.uniform(0.25, 0.32) * s.height_m, 0.45 * s.height_m - s.handle_minor_m);
      break;
    }
    case kBowlClass: {
      s.kind = ShapeKind::kBowl;
      s.radius_m = rng.uniform(0.06, 0.11);
      s.wall_m = std::max(rng.uniform(0.005, 0.009), 0.08 * s.radius_m);
      s.center_z_m = 0.94 * s.radius_m;  // foot disc of radius ≈ 0.34 R
      s.height_m = s.center_z_m - rng.uniform(0.0, 0.3) * s.radius_m;
      break;
    }
    case kBoxClass: {
      s.kind = ShapeKind::kBox;
      switch (rng.index(4)) {
        case 0: {  // cube-ish
          const double a = rng.uniform(0.06, 0.12);
          s.box_size_m = {a * rng.uniform(0.9, 1.1), a * rng.uniform(0.9, 1.1), a};
          break;
        }
        case 1:  // flat
          s.box_size_m = {rng.uniform(0.12, 0.22), rng.uniform(0.08, 0.16),
                          rng.uniform(0.03, 0.06)};
          break;
        case 2:  // tall
          s.box_size_m = {rng.uniform(0.06, 0.1), rng.uniform(0.04, 0.08), rng.uniform(0.15, 0.25)};
          break;
        default:  // long
          s.box_size_m = {rng.uniform(0.18, 0.28), rng.uniform(0.05, 0.08),
                          rng.uniform(0.05, 0.08)};
          break;
      }
      s.height_m = s.box_size_m.z();
      break;
    }
    default: {
      s.radius_m = rng.uniform(0.03, 0.045);
      if (rng.bernoulli(0.5)) {
        s.kind = ShapeKind::kCan;
        s.height_m = rng.uniform(0.1, 0.16);
      } else {
        s.kind = ShapeKind::kBottle;
        s.height_m = rng.uniform(0.12, 0.2);
        s.neck_radius_m = std::max(0.012, rng.uniform(0.35, 0.5) * s.radius_m);
        s.neck_height_m = rng.uniform(0.04, 0.08);
      }
      break;
    }
  }
  return s;
}

Status notFinite(const std::string& what) {
  return invalidArgumentError(what + " is not finite");
}

bool finite(const Eigen::Vector3d& v) {
  return v.allFinite();
}

void extendRound(Eigen::AlignedBox3d& box, const Eigen::Vector3d& base_W, double r, double z0,
                 double z1) {
  box.extend(base_W + Eigen::Vector3d(-r, -r, z0));
  box.extend(base_W + Eigen::Vector3d(r, r, z1));
}

void extendRotatedBox(Eigen::AlignedBox3d& box, const Eigen::Isometry3d& T_W_O,
                      const Eigen::Vector3d& lo_O, const Eigen::Vector3d& hi_O) {
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner((i & 1) ? hi_O.x() : lo_O.x(), (i & 2) ? hi_O.y() : lo_O.y(),
                                 (i & 4) ? hi_O.z() : lo_O.z());
    box.extend(T_W_O * corner);
  }
}

std::string fmtNum(double v) {
  if (std::abs(v) < 5e-7) v = 0.0;  // no "-0.000000"
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.6f", v);
  return buf;
}

std::string fmtVec(const Eigen::Vector3d& v) {
  std::string out = "[";
  out += fmtNum(v.x());
  out += ", ";
  out += fmtNum(v.y());
  out += ", ";
  out += fmtNum(v.z());
  out += "]";
  return out;
}

Status writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return internalError("cannot open " + path + " for writing");
  out << text;
  out.close();
  if (!out) return internalError("failed writing " + path);
  return okStatus();
}

}  // namespace

const ClassTable& classTable() {
  static const ClassTable table = [] {
    auto result = ClassTable::create({{kBackgroundClass, "background", {80, 80, 80}},
                                      {kMugClass, "mug", {220, 60, 60}},
                                      {kBowlClass, "bowl", {60, 180, 75}},
                                      {kBoxClass, "box", {0, 130, 200}},
                                      {kCanClass, "can", {255, 200, 20}}},
                                     255, "unlabelled");
    SEMMAP_CHECK(result.isOk()) << result.status().toString();
    return *std::move(result);
  }();
  return table;
}

std::string_view textureName(TextureKind kind) {
  switch (kind) {
    case TextureKind::kUniform:
      return "uniform";
    case TextureKind::kStripes:
      return "stripes";
    case TextureKind::kChecker:
      return "checker";
    case TextureKind::kNoise:
      return "noise";
  }
  return "unknown";
}

std::string_view shapeName(ShapeKind kind) {
  switch (kind) {
    case ShapeKind::kMug:
      return "mug";
    case ShapeKind::kBowl:
      return "bowl";
    case ShapeKind::kBox:
      return "box";
    case ShapeKind::kCan:
      return "can";
    case ShapeKind::kBottle:
      return "bottle";
  }
  return "unknown";
}

ClassId shapeClass(ShapeKind kind) {
  switch (kind) {
    case ShapeKind::kMug:
      return kMugClass;
    case ShapeKind::kBowl:
      return kBowlClass;
    case ShapeKind::kBox:
      return kBoxClass;
    case ShapeKind::kCan:
    case ShapeKind::kBottle:
      return kCanClass;
  }
  return kBackgroundClass;
}

double ObjectShape::topZ() const {
  switch (kind) {
    case ShapeKind::kBox:
      return box_size_m.z();
    case ShapeKind::kBottle:
      return height_m + neck_height_m;
    default:
      return height_m;
  }
}

double ObjectShape::footprintRadius() const {
  switch (kind) {
    case ShapeKind::kMug: {
      // Outer end of the handle: ring centre + ring radius + tube radius.
      const double outer = radius_m + 2.0 * handle_major_m - 0.5 * wall_m + handle_minor_m;
      return std::max(radius_m, outer);
    }
    case ShapeKind::kBowl: {
      if (height_m >= center_z_m) return radius_m;
      const double dz = center_z_m - height_m;
      return std::sqrt(std::max(0.0, radius_m * radius_m - dz * dz));
    }
    case ShapeKind::kBox:
      return 0.5 * std::hypot(box_size_m.x(), box_size_m.y());
    case ShapeKind::kCan:
    case ShapeKind::kBottle:
      return radius_m;
  }
  return radius_m;
}

Status ObjectShape::validate() const {
  const std::string name(shapeName(kind));
  auto positive = [&](double v, const char* field) -> Status {
    if (!std::isfinite(v) || v <= 0.0) {
      return invalidArgumentError(name + " " + field + " must be positive and finite, got " +
                                  std::to_string(v));
    }
    return okStatus();
  };
  switch (kind) {
    case ShapeKind::kMug:
      SEMMAP_RETURN_IF_ERROR(positive(radius_m, "radius_m"));
      SEMMAP_RETURN_IF_ERROR(positive(height_m, "height_m"));
      SEMMAP_RETURN_IF_ERROR(positive(wall_m, "wall_m"));
      SEMMAP_RETURN_IF_ERROR(positive(bottom_m, "bottom_m"));
      SEMMAP_RETURN_IF_ERROR(positive(handle_major_m, "handle_major_m"));
      SEMMAP_RETURN_IF_ERROR(positive(handle_minor_m, "handle_minor_m"));
      if (wall_m >= radius_m) return invalidArgumentError("mug wall_m must be below radius_m");
      if (bottom_m >= height_m) return invalidArgumentError("mug bottom_m must be below height_m");
      if (handle_minor_m >= handle_major_m) {
        return invalidArgumentError("mug handle_minor_m must be below handle_major_m");
      }
      if (handle_major_m + handle_minor_m > 0.5 * height_m) {
        return invalidArgumentError("mug handle (major + minor radius) exceeds half the height");
      }
      break;
    case ShapeKind::kBowl:
      SEMMAP_RETURN_IF_ERROR(positive(radius_m, "radius_m"));
      SEMMAP_RETURN_IF_ERROR(positive(height_m, "height_m"));
      SEMMAP_RETURN_IF_ERROR(positive(wall_m, "wall_m"));
      SEMMAP_RETURN_IF_ERROR(positive(center_z_m, "center_z_m"));
      if (wall_m >= radius_m) return invalidArgumentError("bowl wall_m must be below radius_m");
      if (center_z_m >= radius_m) {
        return invalidArgumentError("bowl center_z_m must be below radius_m (the foot cut)");
      }
      if (height_m > center_z_m + radius_m) {
        return invalidArgumentError("bowl height_m is above the sphere top");
      }
      if (center_z_m - (radius_m - wall_m) <= 0.0) {
        return invalidArgumentError("bowl inner surface reaches below its foot (wall_m too thin)");
      }
      break;
    case ShapeKind::kBox:
      if (!box_size_m.allFinite() || (box_size_m.array() <= 0.0).any()) {
        return invalidArgumentError("box box_size_m must be positive and finite");
      }
      break;
    case ShapeKind::kCan:
      SEMMAP_RETURN_IF_ERROR(positive(radius_m, "radius_m"));
      SEMMAP_RETURN_IF_ERROR(positive(height_m, "height_m"));
      break;
    case ShapeKind::kBottle:
      SEMMAP_RETURN_IF_ERROR(positive(radius_m, "radius_m"));
      SEMMAP_RETURN_IF_ERROR(positive(height_m, "height_m"));
      SEMMAP_RETURN_IF_ERROR(positive(neck_radius_m, "neck_radius_m"));
      SEMMAP_RETURN_IF_ERROR(positive(neck_height_m, "neck_height_m"));
      if (neck_radius_m > radius_m) {
        return invalidArgumentError("bottle neck_radius_m exceeds radius_m");
      }
      break;
  }
  return okStatus();
}

Eigen::Isometry3d SceneObject::T_W_O() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = position_W;
  return T;
}

const SceneObject* Scene::findObject(int instance_id) const {
  for (const auto& o : objects) {
    if (o.instance_id == instance_id) return &o;
  }
  return nullptr;
}

Status Scene::validate() const {
  if (!room.half_extent_m.allFinite() || (room.half_extent_m.array() <= 0.0).any() ||
      !std::isfinite(room.height_m) || room.height_m <= 0.0) {
    return invalidArgumentError("room extents must be positive and finite");
  }
  const Eigen::Vector2d& t = table.top_half_extent_m;
  if (!t.allFinite() || (t.array() <= 0.0).any() || !std::isfinite(table.top_z_m) ||
      !std::isfinite(table.thickness_m) || !std::isfinite(table.leg_m) ||
      table.thickness_m <= 0.0 || table.leg_m <= 0.0 || table.top_z_m <= table.thickness_m) {
    return invalidArgumentError(
        "table dimensions must be positive and finite, top above thickness");
  }
  if (t.x() >= room.half_extent_m.x() || t.y() >= room.half_extent_m.y() ||
      table.top_z_m >= room.height_m) {
    return invalidArgumentError("table does not fit inside the room");
  }
  if (2.0 * table.leg_m >= std::min(t.x(), t.y())) {
    return invalidArgumentError("table leg_m too large for the table top");
  }
  std::set<int> ids;
  for (const auto& o : objects) {
    const std::string what = "object " + std::to_string(o.instance_id);
    if (o.instance_id <= 0 || o.instance_id >= 0xFFFF) {
      return invalidArgumentError(what + ": instance_id must be in 1..65534");
    }
    if (!ids.insert(o.instance_id).second)
      return invalidArgumentError(what + ": duplicate instance_id");
    if (o.class_id != shapeClass(o.shape.kind)) {
      return invalidArgumentError(what + ": class_id " + std::to_string(o.class_id) +
                                  " does not match shape " + std::string(shapeName(o.shape.kind)));
    }
    if (!finite(o.position_W)) return notFinite(what + " position_W");
    if (!std::isfinite(o.yaw_rad)) return notFinite(what + " yaw_rad");
    const Status s = o.shape.validate();
    if (!s.isOk()) return s.withContext(what);
  }
  return okStatus();
}

Status SceneOptions::validate() const {
  if (num_objects < 0 || num_objects > kMaxObjects) {
    return invalidArgumentError("num_objects must be in 0.." + std::to_string(kMaxObjects) +
                                ", got " + std::to_string(num_objects));
  }
  if (!std::isfinite(min_gap_m) || min_gap_m < 0.0) {
    return invalidArgumentError("min_gap_m must be ≥ 0, got " + std::to_string(min_gap_m));
  }
  if (!std::isfinite(edge_margin_m) || edge_margin_m < 0.0) {
    return invalidArgumentError("edge_margin_m must be ≥ 0, got " + std::to_string(edge_margin_m));
  }
  return okStatus();
}

Result<Scene> generateScene(const SceneOptions& options, std::uint64_t seed) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  Rng rng(seed);
  Scene scene;
  scene.seed = seed;
  scene.room.half_extent_m = {rng.uniform(2.2, 3.2), rng.uniform(2.2, 3.2)};
  scene.room.height_m = rng.uniform(2.4, 2.9);
  scene.room.floor = randomMaterial(rng, options.textured);
  scene.room.walls = randomMaterial(rng, options.textured);
  scene.room.ceiling = randomMaterial(rng, options.textured);
  scene.table.top_half_extent_m = {rng.uniform(0.5, 0.75), rng.uniform(0.35, 0.5)};
  scene.table.top_z_m = rng.uniform(0.70, 0.78);
  scene.table.thickness_m = rng.uniform(0.025, 0.05);
  scene.table.leg_m = 0.05;
  scene.table.material = randomMaterial(rng, options.textured);

  std::array<ClassId, 4> deck{kMugClass, kBowlClass, kBoxClass, kCanClass};
  for (int i = 3; i > 0; --i) std::swap(deck[i], deck[rng.index(i + 1)]);

  for (int k = 0; k < options.num_objects; ++k) {
    SceneObject object;
    object.instance_id = k + 1;
    object.class_id = deck[k % 4];
    object.shape = randomShape(rng, object.class_id);
    object.yaw_rad = rng.uniform(0.0, 2.0 * std::numbers::pi);
    object.material = randomMaterial(rng, options.textured);
    object.position_W = {0.0, 0.0, scene.table.top_z_m};
    scene.objects.push_back(object);
  }
  // Random sequential placement; when an object finds no free spot the
  // whole layout is redrawn, since an early unlucky position can block it.
  constexpr int kLayouts = 50;
  constexpr int kAttemptsPerObject = 200;
  bool placed_all = options.num_objects == 0;
  for (int layout = 0; layout < kLayouts && !placed_all; ++layout) {
    std::vector<std::pair<Eigen::Vector2d, double>> placed;
    placed_all = true;
    for (SceneObject& object : scene.objects) {
      const double r = object.shape.footprintRadius();
      const double free_x = scene.table.top_half_extent_m.x() - options.edge_margin_m - r;
      const double free_y = scene.table.top_half_extent_m.y() - options.edge_margin_m - r;
      bool ok = false;
      for (int attempt = 0; attempt < kAttemptsPerObject && free_x > 0.0 && free_y > 0.0;
           ++attempt) {
        const Eigen::Vector2d xy(rng.uniform(-free_x, free_x), rng.uniform(-free_y, free_y));
        ok = std::all_of(placed.begin(), placed.end(), [&](const auto& p) {
          return (p.first - xy).norm() >= p.second + r + options.min_gap_m;
        });
        if (ok) {
          placed.emplace_back(xy, r);
          object.position_W = {xy.x(), xy.y(), scene.table.top_z_m};
          break;
        }
      }
      if (!ok) {
        placed_all = false;
        break;
      }
    }
  }
  if (!placed_all) {
    char buf[160];
    std::snprintf(
        buf, sizeof(buf),
        "could not place %d objects on a %.2f x %.2f m table (seed %llu); use fewer objects",
        options.num_objects, 2 * scene.table.top_half_extent_m.x(),
        2 * scene.table.top_half_extent_m.y(), static_cast<unsigned long long>(seed));
    return resourceExhaustedError(buf);
  }
  SEMMAP_RETURN_IF_ERROR(scene.validate());
  return scene;
}

Result<Scene> withObjectMoved(const Scene& scene, int instance_id,
                              const Eigen::Vector3d& new_position_W) {
  if (!finite(new_position_W)) return notFinite("new_position_W");
  Scene moved = scene;
  for (auto& o : moved.objects) {
    if (o.instance_id == instance_id) {
      o.position_W = new_position_W;
      return moved;
    }
  }
  return notFoundError("no object with instance id " + std::to_string(instance_id));
}

Result<Scene> withObjectRemoved(const Scene& scene, int instance_id) {
  Scene out = scene;
  const auto it = std::find_if(out.objects.begin(), out.objects.end(),
                               [&](const SceneObject& o) { return o.instance_id == instance_id; });
  if (it == out.objects.end()) {
    return notFoundError("no object with instance id " + std::to_string(instance_id));
  }
  out.objects.erase(it);
  return out;
}

Eigen::AlignedBox3d objectBoxW(const SceneObject& object) {
  const ObjectShape& s = object.shape;
  const Eigen::Isometry3d T_W_O = object.T_W_O();
  const Eigen::Vector3d& p = object.position_W;
  Eigen::AlignedBox3d box;
  switch (s.kind) {
    case ShapeKind::kMug: {
      extendRound(box, p, s.radius_m, 0.0, s.height_m);
      const double a = s.handle_major_m, r = s.handle_minor_m;
      const double cx = s.radius_m + a - 0.5 * s.wall_m;
      const double zc = 0.5 * s.height_m;
      extendRotatedBox(box, T_W_O, {s.radius_m - 0.5 * s.wall_m, -r, zc - a - r},
                       {cx + a + r, r, zc + a + r});
      break;
    }
    case ShapeKind::kBowl:
      extendRound(box, p, s.footprintRadius(), 0.0, s.height_m);
      break;
    case ShapeKind::kBox:
      extendRotatedBox(box, T_W_O, {-0.5 * s.box_size_m.x(), -0.5 * s.box_size_m.y(), 0.0},
                       {0.5 * s.box_size_m.x(), 0.5 * s.box_size_m.y(), s.box_size_m.z()});
      break;
    case ShapeKind::kCan:
      extendRound(box, p, s.radius_m, 0.0, s.height_m);
      break;
    case ShapeKind::kBottle:
      extendRound(box, p, s.radius_m, 0.0, s.height_m + s.neck_height_m);
      break;
  }
  return box;
}

std::vector<GroundTruthObject> groundTruthObjects(const Scene& scene) {
  std::vector<GroundTruthObject> out;
  out.reserve(scene.objects.size());
  for (const auto& o : scene.objects) {
    GroundTruthObject g;
    g.instance_id = o.instance_id;
    g.class_id = o.class_id;
    g.class_name = classTable().name(o.class_id);
    g.box_W = objectBoxW(o);
    g.centroid_W = g.box_W.center();
    out.push_back(std::move(g));
  }
  return out;
}

Status writeObjectsJson(const Scene& scene, const std::string& path) {
  std::ostringstream js;
  js << "{\n  \"seed\": " << scene.seed << ",\n  \"scene\": \"tabletop\",\n";
  js << "  \"frame\": \"world, metres, z up, floor at z = 0\",\n";
  js << "  \"classes\": [";
  const auto& classes = classTable().classes();
  for (std::size_t i = 0; i < classes.size(); ++i) {
    js << (i ? ", " : "") << "\"" << classes[i].name << "\"";
  }
  js << "],\n";
  js << "  \"room\": {\"half_extent_m\": [" << fmtNum(scene.room.half_extent_m.x()) << ", "
     << fmtNum(scene.room.half_extent_m.y()) << "], \"height_m\": " << fmtNum(scene.room.height_m)
     << "},\n";
  js << "  \"table\": {\"top_half_extent_m\": [" << fmtNum(scene.table.top_half_extent_m.x())
     << ", " << fmtNum(scene.table.top_half_extent_m.y())
     << "], \"top_z_m\": " << fmtNum(scene.table.top_z_m)
     << ", \"thickness_m\": " << fmtNum(scene.table.thickness_m) << "},\n";
  js << "  \"objects\": [";
  const auto truth = groundTruthObjects(scene);
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    const GroundTruthObject& g = truth[i];
    const ObjectShape& s = o.shape;
    js << (i ? ",\n" : "\n") << "    {\"instance\": " << o.instance_id
       << ", \"class_id\": " << o.class_id << ", \"class\": \"" << g.class_name
       << "\", \"shape\": \"" << shapeName(s.kind) << "\",\n";
    js << "     \"position_W\": " << fmtVec(o.position_W) << ", \"yaw_rad\": " << fmtNum(o.yaw_rad)
       << ",\n";
    js << "     \"centroid_W\": " << fmtVec(g.centroid_W)
       << ", \"box_min_W\": " << fmtVec(g.box_W.min())
       << ", \"box_max_W\": " << fmtVec(g.box_W.max()) << ",\n";
    js << "     \"dimensions\": {";
    switch (s.kind) {
      case ShapeKind::kMug:
        js << "\"radius_m\": " << fmtNum(s.radius_m) << ", \"height_m\": " << fmtNum(s.height_m)
           << ", \"wall_m\": " << fmtNum(s.wall_m) << ", \"bottom_m\": " << fmtNum(s.bottom_m)
           << ", \"handle_major_m\": " << fmtNum(s.handle_major_m)
           << ", \"handle_minor_m\": " << fmtNum(s.handle_minor_m);
        break;
      case ShapeKind::kBowl:
        js << "\"radius_m\": " << fmtNum(s.radius_m) << ", \"height_m\": " << fmtNum(s.height_m)
           << ", \"wall_m\": " << fmtNum(s.wall_m) << ", \"center_z_m\": " << fmtNum(s.center_z_m);
        break;
      case ShapeKind::kBox:
        js << "\"size_m\": " << fmtVec(s.box_size_m);
        break;
      case ShapeKind::kCan:
        js << "\"radius_m\": " << fmtNum(s.radius_m) << ", \"height_m\": " << fmtNum(s.height_m);
        break;
      case ShapeKind::kBottle:
        js << "\"radius_m\": " << fmtNum(s.radius_m) << ", \"height_m\": " << fmtNum(s.height_m)
           << ", \"neck_radius_m\": " << fmtNum(s.neck_radius_m)
           << ", \"neck_height_m\": " << fmtNum(s.neck_height_m);
        break;
    }
    js << "},\n     \"texture\": \"" << textureName(o.material.texture) << "\"}";
  }
  js << (scene.objects.empty() ? "]\n}\n" : "\n  ]\n}\n");
  return writeText(path, js.str());
}

Status writeObjectsCsv(const Scene& scene, const std::string& path) {
  std::ostringstream csv;
  csv << "instance,class_id,class,cx,cy,cz,min_x,min_y,min_z,max_x,max_y,max_z\n";
  for (const auto& g : groundTruthObjects(scene)) {
    csv << g.instance_id << "," << g.class_id << "," << g.class_name;
    for (const Eigen::Vector3d* v : {&g.centroid_W, &g.box_W.min(), &g.box_W.max()}) {
      for (int i = 0; i < 3; ++i) csv << "," << fmtNum((*v)[i]);
    }
    csv << "\n";
  }
  return writeText(path, csv.str());
}

Result<std::vector<GroundTruthObject>> readObjectsCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return notFoundError("cannot open " + path);
  std::vector<GroundTruthObject> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string_view text = trim(line);
    if (text.empty() || line_no == 1) continue;  // header
    const auto fields = split(text, ',');
    const std::string where = path + ":" + std::to_string(line_no);
    if (fields.size() != 12) {
      return invalidArgumentError(where + ": expected 12 fields, got " +
                                  std::to_string(fields.size()));
    }
    GroundTruthObject g;
    SEMMAP_ASSIGN_OR_RETURN(const long long id, parseInt(fields[0], where + " instance"));
    SEMMAP_ASSIGN_OR_RETURN(const long long cls, parseInt(fields[1], where + " class_id"));
    if (id <= 0 || id >= 0xFFFF) return invalidArgumentError(where + ": instance out of range");
    if (cls < 0 || cls >= kMaxClasses)
      return invalidArgumentError(where + ": class_id out of range");
    g.instance_id = static_cast<int>(id);
    g.class_id = static_cast<ClassId>(cls);
    g.class_name = std::string(trim(fields[2]));
    double v[9];
    static const char* kNames[9] = {"cx",    "cy",    "cz",    "min_x", "min_y",
                                    "min_z", "max_x", "max_y", "max_z"};
    for (int i = 0; i < 9; ++i) {
      SEMMAP_ASSIGN_OR_RETURN(v[i], parseDouble(trim(fields[3 + i]), where + " " + kNames[i]));
    }
    g.centroid_W = {v[0], v[1], v[2]};
    g.box_W =
        Eigen::AlignedBox3d(Eigen::Vector3d(v[3], v[4], v[5]), Eigen::Vector3d(v[6], v[7], v[8]));
    out.push_back(std::move(g));
  }
  return out;
}

}  // namespace semmap::synth
