#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/class_table.h"
#include "semmap/core/result.h"

/// Synthetic indoor tabletop scenes with exact ground truth.
///
/// World frame W: metres, z up, the floor is z = 0 and the table is centred
/// on the z axis with its edges parallel to x and y. A scene is a closed
/// room (floor, four walls, ceiling), one table (top slab and four legs) and
/// K objects resting on the table top. Everything is a plain value so tests
/// may build or edit scenes by hand (e.g. a bare wall for noise statistics);
/// generateScene() draws a random one from a seed.
///
/// Classes (classTable()): 0 background (room and table), 1 mug (cylindrical
/// cup with a torus handle), 2 bowl (spherical shell cut flat at the foot and
/// at the rim), 3 box (four aspect-ratio families: cube, flat, tall, long),
/// 4 can (closed cylinder, or a bottle: body cylinder plus a narrow neck).
/// Every surface, background included, draws its material from the same
/// colour/texture distribution, so colour alone cannot separate the classes
/// and a classifier has to use shape (depth).
namespace semmap::synth {

inline constexpr ClassId kBackgroundClass = 0;
inline constexpr ClassId kMugClass = 1;
inline constexpr ClassId kBowlClass = 2;
inline constexpr ClassId kBoxClass = 3;
inline constexpr ClassId kCanClass = 4;
inline constexpr int kNumClasses = 5;

/// The synthetic class table: `0 background 80 80 80`, `1 mug 220 60 60`,
/// `2 bowl 60 180 75`, `3 box 0 130 200`, `4 can 255 200 20`, ignore value
/// 255 ("unlabelled"), so label PNGs are 8-bit.
const ClassTable& classTable();

/// Solid (3-D) procedural textures, evaluated at the surface point in the
/// surface's own frame (object frame for objects, world for the room and
/// table), so a texture moves with its object.
enum class TextureKind : std::uint8_t {
  kUniform,  ///< albedo_a everywhere
  kStripes,  ///< albedo_a / albedo_b bands of period scale_m along `axis`
  kChecker,  ///< 3-D checkerboard of cell scale_m
  kNoise,    ///< smooth value noise of cell scale_m blending a and b
};
std::string_view textureName(TextureKind kind);

/// A diffuse material. Albedos are RGB in [0, 1], used directly as 8-bit
/// sRGB-like values after shading (no gamma model).
struct Material {
  std::array<float, 3> albedo_a{0.5f, 0.5f, 0.5f};
  std::array<float, 3> albedo_b{0.5f, 0.5f, 0.5f};
  TextureKind texture = TextureKind::kUniform;
  double scale_m = 0.05;         ///< stripe period / checker cell / noise cell
  int axis = 2;                  ///< stripes: 0 x, 1 y, 2 z of the surface frame
  std::uint32_t noise_seed = 0;  ///< kNoise lattice seed
};

/// Shapes of the object classes. Object frame O: origin at the centre of
/// the base (the point resting on the table), z up; rotated by yaw about z.
enum class ShapeKind : std::uint8_t { kMug, kBowl, kBox, kCan, kBottle };
std::string_view shapeName(ShapeKind kind);
ClassId shapeClass(ShapeKind kind);

/// Parameters of one object shape, all in metres in frame O. Only the fields
/// of `kind` matter:
///  - kMug: body cylinder radius_m × height_m, open at the top, wall_m
///    thick, bottom_m thick floor; handle = torus in the xz plane, centred at
///    x = radius_m + handle_major_m − wall_m/2, z = height_m/2, ring radius
///    handle_major_m, tube radius handle_minor_m, clipped inside the wall.
///  - kBowl: spherical shell of outer radius radius_m, thickness wall_m,
///    sphere centre at z = center_z_m, cut flat at z = 0 (foot) and at
///    z = height_m (rim).
///  - kBox: box_size_m (x, y, z) full extents, base at z = 0.
///  - kCan: closed cylinder radius_m × height_m.
///  - kBottle: body cylinder radius_m × height_m plus neck cylinder
///    neck_radius_m × neck_height_m on top.
struct ObjectShape {
  ShapeKind kind = ShapeKind::kBox;
  double radius_m = 0.04;
  double height_m = 0.1;
  Eigen::Vector3d box_size_m{0.1, 0.1, 0.1};
  double wall_m = 0.005;
  double bottom_m = 0.008;
  double handle_major_m = 0.025;
  double handle_minor_m = 0.006;
  double center_z_m = 0.0;
  double neck_radius_m = 0.012;
  double neck_height_m = 0.05;

  /// Total height above the base, metres.
  double topZ() const;
  /// Radius of the smallest z-axis circle around the base centre that
  /// contains the shape's footprint (handle included), metres.
  double footprintRadius() const;
  /// kInvalidArgument naming the field for non-positive or inconsistent
  /// sizes (e.g. a mug wall thicker than its radius).
  Status validate() const;
};

struct SceneObject {
  int instance_id = 1;  ///< 1..K, unique in the scene; 0 means "none"
  ClassId class_id = kBoxClass;
  ObjectShape shape;
  Eigen::Vector3d position_W = Eigen::Vector3d::Zero();  ///< base centre
  double yaw_rad = 0.0;                                  ///< rotation of O about world z
  Material material;

  /// T_W_O: object frame into world.
  Eigen::Isometry3d T_W_O() const;
};

/// The room is the inside of the box [−hx, hx] × [−hy, hy] × [0, height].
struct Room {
  Eigen::Vector2d half_extent_m{3.0, 3.0};
  double height_m = 2.6;
  Material floor, walls, ceiling;
};

/// Table top: [−hx, hx] × [−hy, hy] × [top_z − thickness, top_z]; four
/// square legs of side leg_m under the corners, inset by leg_m / 2.
struct Table {
  Eigen::Vector2d top_half_extent_m{0.6, 0.4};
  double top_z_m = 0.75;
  double thickness_m = 0.04;
  double leg_m = 0.05;
  Material material;
};

/// A complete scene. Value type, cheap to copy (a few hundred bytes per
/// object). Thread safe for concurrent reads.
struct Scene {
  std::uint64_t seed = 0;  ///< the seed it was generated from (informative)
  Room room;
  Table table;
  std::vector<SceneObject> objects;

  /// nullptr when no object has that instance id.
  const SceneObject* findObject(int instance_id) const;
  /// Checks shapes, unique positive instance ids, classes matching shapes,
  /// the table inside the room. kInvalidArgument naming the object.
  Status validate() const;
};

/// Options of generateScene().
struct SceneOptions {
  static constexpr int kMaxObjects = 16;

  /// Objects on the table. Classes are dealt round-robin from a shuffled
  /// {mug, bowl, box, can} so any K ≥ 4 contains every class. Up to 8
  /// always fit (seeds 0–199); at 10, 12, 14 and 16 objects 0.5 %, 6 %,
  /// 22 % and 45 % of seeds return kResourceExhausted.
  int num_objects = 6;
  /// Minimum free gap between the footprint circles of two objects.
  double min_gap_m = 0.03;
  /// Minimum distance between a footprint circle and the table edge.
  double edge_margin_m = 0.04;
  /// false: every material is kUniform (same colour distribution).
  bool textured = true;

  Status validate() const;
};

/// Draws a random tabletop scene: room half extents 2.2–3.2 m, height
/// 2.4–2.9 m; table top half extents 0.5–0.75 × 0.35–0.5 m at 0.70–0.78 m;
/// objects at random non-overlapping positions with random yaw and sizes
/// (mug radius 3.5–5 cm, height 8–11 cm; bowl radius 6–11 cm; boxes 3–28 cm
/// sides; cans radius 3–4.5 cm, height 10–20 cm). Deterministic in `seed`
/// on every platform (own generator, no std distributions).
/// kInvalidArgument for bad options; kResourceExhausted when the objects do
/// not fit on the drawn table.
Result<Scene> generateScene(const SceneOptions& options, std::uint64_t seed);

/// The same scene with object `instance_id`'s base centre at new_position_W
/// (everything else, including its yaw and material, unchanged). No overlap
/// check: the caller chooses the position. kNotFound for an unknown id.
Result<Scene> withObjectMoved(const Scene& scene, int instance_id,
                              const Eigen::Vector3d& new_position_W);
/// The same scene without object `instance_id`. kNotFound for an unknown id.
Result<Scene> withObjectRemoved(const Scene& scene, int instance_id);

/// Ground truth of one object in world coordinates.
struct GroundTruthObject {
  int instance_id = 0;
  ClassId class_id = 0;
  std::string class_name;
  /// Centre of box_W. (Chosen over the volume centroid because a map of
  /// observed surfaces cannot see volumes; the box centre is what both a
  /// robot and a test can reproduce.)
  Eigen::Vector3d centroid_W = Eigen::Vector3d::Zero();
  Eigen::AlignedBox3d box_W;  ///< tight axis-aligned box of the solid
};

/// Tight world axis-aligned box of an object (exact for the rotated
/// primitives that make it up; the mug handle uses its own rotated box).
Eigen::AlignedBox3d objectBoxW(const SceneObject& object);
std::vector<GroundTruthObject> groundTruthObjects(const Scene& scene);

/// objects.json: {"seed", "classes", "table", "objects": [{instance,
/// class_id, class, shape, position_W, yaw_rad, centroid_W, box_min_W,
/// box_max_W, dimensions}]}. Numbers with 6 decimals (micrometres), so
/// output is byte-identical for the same scene. kInternal naming the file.
Status writeObjectsJson(const Scene& scene, const std::string& path);
/// objects.csv: header line, then
/// `instance,class_id,class,cx,cy,cz,min_x,min_y,min_z,max_x,max_y,max_z`.
Status writeObjectsCsv(const Scene& scene, const std::string& path);
/// Reads objects.csv back; kInvalidArgument naming file, line and field.
Result<std::vector<GroundTruthObject>> readObjectsCsv(const std::string& path);

}  // namespace semmap::synth
