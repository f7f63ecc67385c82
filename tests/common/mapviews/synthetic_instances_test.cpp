// Instances, not blobs (issue 22), on a rendered synthetic scene fused
// through the map as a stream would be: two mugs whose bodies touch, a third
// mug whose label a classifier smears onto the table top it stands on, and a
// box. The "classifier" is the rendered ground truth made soft (every
// pixel's class at 0.8), with the smear of the kind a forest makes: the
// table top beside mug C gets a weak mug distribution. The plain
// query merges the touching mugs and drags mug C towards its smear; the
// belief-valley and geometric splits return each mug once, at its place.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/camera/class_probability_image.h"
#include "semmap/core/check.h"
#include "semmap/map/map_index.h"
#include "semmap/map/map_query.h"
#include "semmap/map/semantic_map.h"
#include "semmap/synth/scene.h"
#include "semmap/synth/sequence.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

constexpr double kVoxelM = 0.02;
// One mug's largest principal extent, handle included, is 0.12-0.14 m in
// this map; two side by side are 0.32 m. The split is given the class's
// size with a margin (docs/views.md: the calibration's class extents).
constexpr double kSplitExtentM = 0.2;
constexpr int kMugA = 1, kMugB = 2, kMugC = 3, kBox = 4;

struct FusedScene {
  synth::SyntheticSequence sequence;
  SemanticMap map;
  std::optional<MapIndex> index;
};

// A mug of the generator's sizes with its handle pointing along yaw.
synth::SceneObject mug(int id, const synth::ObjectShape& shape, const Eigen::Vector3d& base_W,
                       double yaw_rad) {
  synth::SceneObject o;
  o.instance_id = id;
  o.class_id = synth::kMugClass;
  o.shape = shape;
  o.position_W = base_W;
  o.yaw_rad = yaw_rad;
  return o;
}

// The table top beside mug C (world x, y) where the "classifier" smears
// the mug label weakly, as a forest does onto the surface a mug stands on.
constexpr double kSmearX0 = 0.30, kSmearX1 = 0.42, kSmearY0 = -0.20, kSmearY1 = -0.10;

// The soft "classifier" described at the top of the file.
ClassProbabilityImage softTruth(const RgbdFrame& frame, double table_top_z_m) {
  const int w = frame.depth_m.cols, h = frame.depth_m.rows;
  constexpr int k = synth::kNumClasses;
  ClassProbabilityImage p = ClassProbabilityImage::create(w, h, k);
  p.prior.assign(k, 1.0f / k);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::uint16_t label = frame.labels.at<std::uint16_t>(y, x);
      const float z = frame.depth_m.at<float>(y, x);
      if (label >= k || !(z > 0.0f)) continue;  // no surface: no prediction
      const Eigen::Vector3d p_W = *frame.T_W_C * frame.camera.backProject(x, y, z);
      const bool smear = label == synth::kBackgroundClass &&
                         std::abs(p_W.z() - table_top_z_m) < 0.01 && p_W.x() >= kSmearX0 &&
                         p_W.x() < kSmearX1 && p_W.y() >= kSmearY0 && p_W.y() < kSmearY1;
      float* d = p.pixel(x, y);
      for (int c = 0; c < k; ++c) d[c] = 0.2f / (k - 1);
      if (smear) {
        d[synth::kMugClass] = 0.5f;
        d[synth::kBackgroundClass] = 0.35f;
        for (int c : {synth::kBowlClass, synth::kBoxClass, synth::kCanClass}) d[c] = 0.05f;
      } else {
        d[label] = 0.8f;
      }
      p.setPrediction(x, y);
    }
  }
  return p;
}

// The scene of the file comment fused frame by frame; full_ray_cast also
// casts OctoMap-style free space.
std::unique_ptr<FusedScene> fuse(bool full_ray_cast) {
  synth::SequenceOptions so;
  so.width_px = 320;
  so.height_px = 240;
  so.scene.num_objects = 4;  // one of each class; the mug lends its shape
  so.trajectory.num_frames = 24;
  so.trajectory.radius_m = 0.9;
  auto seq = synth::makeSequence(so, 7);
  SEMMAP_CHECK(seq.isOk()) << seq.status().toString();
  synth::Scene& scene = seq->scene;
  const auto template_mug =
      std::find_if(scene.objects.begin(), scene.objects.end(),
                   [](const synth::SceneObject& o) { return o.class_id == synth::kMugClass; });
  const auto template_box =
      std::find_if(scene.objects.begin(), scene.objects.end(),
                   [](const synth::SceneObject& o) { return o.class_id == synth::kBoxClass; });
  SEMMAP_CHECK(template_mug != scene.objects.end() && template_box != scene.objects.end());
  const synth::ObjectShape shape = template_mug->shape;
  synth::SceneObject box = *template_box;
  const double z = scene.table.top_z_m, r = shape.radius_m;
  // A and B: bodies touching at x = 0, handles pointing away from each
  // other; C alone; the box away from all three.
  std::vector<synth::SceneObject> objects = {
      mug(kMugA, shape, {-r, 0.12, z}, std::numbers::pi),
      mug(kMugB, shape, {r, 0.12, z}, 0.0),
      mug(kMugC, shape, {0.25, -0.15, z}, std::numbers::pi / 2),
  };
  box.instance_id = kBox;
  box.position_W = {-0.25, -0.15, z};
  objects.push_back(box);
  scene.objects = objects;
  SEMMAP_CHECK(scene.validate().isOk()) << scene.validate().toString();

  MapOptions mo;
  mo.voxel_size_m = kVoxelM;
  if (full_ray_cast) {
    mo.free_space = true;
    mo.free_space_mode = FreeSpaceMode::kFullRayCast;
  }
  auto map = SemanticMap::create(mo, synth::classTable());
  SEMMAP_CHECK(map.isOk()) << map.status().toString();
  auto out = std::make_unique<FusedScene>(FusedScene{*std::move(seq), *std::move(map), {}});
  for (std::size_t i = 0; i < out->sequence.size(); ++i) {
    auto frame = out->sequence.render(i);
    SEMMAP_CHECK(frame.isOk()) << frame.status().toString();
    const Status s = out->map.integrate(*frame, softTruth(*frame, z));
    SEMMAP_CHECK(s.isOk()) << s.toString();
  }
  out->index.emplace(MapIndex::build(out->map));
  return out;
}

// The scene fused as the map does by default (no free space).
const FusedScene& fusedScene() {
  static const std::unique_ptr<FusedScene> fused = fuse(false);
  return *fused;
}

// For each mug object, the instance id of the mug whose box (grown by one
// voxel) holds its centroid, 0 for none; sorted.
std::vector<int> matchedMugs(const std::vector<MapObject>& objects) {
  std::vector<int> out;
  for (const MapObject& o : objects) {
    int hit = 0;
    for (const synth::GroundTruthObject& t : fusedScene().sequence.groundTruth()) {
      if (t.class_id != synth::kMugClass) continue;
      Eigen::AlignedBox3d grown = t.box_W;
      grown.min().array() -= kVoxelM;
      grown.max().array() += kVoxelM;
      if (grown.contains(o.centroid_W)) hit = t.instance_id;
    }
    out.push_back(hit);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Objects of at least this many voxels (a mug's observed shell is ~100).
std::vector<MapObject> mugObjects(const ObjectQueryOptions& options) {
  auto objects = findObjects(*fusedScene().index, synth::kMugClass, options);
  SEMMAP_CHECK(objects.isOk()) << objects.status().toString();
  return *objects;
}

ObjectQueryOptions withMinVoxels(int n) {
  ObjectQueryOptions o;
  o.min_voxels = n;
  return o;
}

// The mug object nearest (in the table plane) to mug `id`'s box centre.
const MapObject* nearestTo(int id, const std::vector<MapObject>& objects) {
  const synth::GroundTruthObject truth = fusedScene().sequence.groundTruth()[id - 1];
  const MapObject* best = nullptr;
  for (const MapObject& o : objects) {
    if (best == nullptr || (o.centroid_W - truth.centroid_W).head<2>().norm() <
                               (best->centroid_W - truth.centroid_W).head<2>().norm()) {
      best = &o;
    }
  }
  return best;
}

double planeOffset(int id, const MapObject& o) {
  return (o.centroid_W - fusedScene().sequence.groundTruth()[id - 1].centroid_W).head<2>().norm();
}

TEST(SyntheticInstances, ThePlainQueryMergesTheTouchingMugs) {
  const std::vector<MapObject> objects = mugObjects(withMinVoxels(10));
  // Mugs A and B are one blob as long as both, centred on their contact.
  for (const int id : {kMugA, kMugB}) {
    const MapObject* o = nearestTo(id, objects);
    ASSERT_NE(o, nullptr);
    EXPECT_GT(planeOffset(id, *o), 0.05) << "mug " << id;
    EXPECT_LT(std::abs(o->centroid_W.x()), kVoxelM);
    EXPECT_GT(o->principal_extents_m.x(), 1.5 * kSplitExtentM);
  }
  // Mug C's object takes in the smear beside it.
  const MapObject* c = nearestTo(kMugC, objects);
  ASSERT_NE(c, nullptr);
  EXPECT_GT(c->box_W.max().x(), kSmearX0 + 2 * kVoxelM);
}

TEST(SyntheticInstances, ValleyAndExtentSplitsReturnEachMugOnce) {
  ObjectQueryOptions o = withMinVoxels(10);
  o.split_valley = 1.5f;
  o.split_extent_m = kSplitExtentM;
  const std::vector<MapObject> objects = mugObjects(o);
  EXPECT_EQ(matchedMugs(objects), (std::vector<int>{kMugA, kMugB, kMugC}));
  // Each found mug is at its place: within 2 voxels of its box centre in
  // the table plane (the map sees the surfaces the camera saw, so the
  // centroid leans towards the orbit's side, but not by a mug radius).
  for (const MapObject& obj : objects) {
    for (const synth::GroundTruthObject& t : fusedScene().sequence.groundTruth()) {
      if (t.class_id != synth::kMugClass || !t.box_W.contains(obj.centroid_W)) continue;
      EXPECT_LT((obj.centroid_W - t.centroid_W).head<2>().norm(), 2 * kVoxelM)
          << "mug " << t.instance_id;
    }
  }
}

TEST(SyntheticInstances, EachSplitAloneHandlesItsOwnCase) {
  // Geometry alone separates the touching mugs of equal belief.
  ObjectQueryOptions extent = withMinVoxels(10);
  extent.split_extent_m = kSplitExtentM;
  const std::vector<int> by_extent = matchedMugs(mugObjects(extent));
  EXPECT_EQ(std::count(by_extent.begin(), by_extent.end(), kMugA), 1);
  EXPECT_EQ(std::count(by_extent.begin(), by_extent.end(), kMugB), 1);
  // The valley alone cuts mug C from its weak smear: the plain query's
  // object of mug C reaches into the smear, the valley's stops at the mug.
  ObjectQueryOptions valley = withMinVoxels(10);
  valley.split_valley = 1.5f;
  const std::vector<MapObject> by_valley = mugObjects(valley);
  const MapObject* c = nearestTo(kMugC, by_valley);
  ASSERT_NE(c, nullptr);
  EXPECT_LT(planeOffset(kMugC, *c), 2 * kVoxelM);
  EXPECT_LE(c->box_W.max().x(), kSmearX0 + kVoxelM);
  EXPECT_LT(c->principal_extents_m.x(), kSplitExtentM);
}

// Free space in front of an object (a calibration feature): only a
// full_ray_cast map knows free space; there the mugs' surfaces were seen
// through empty space, so most of their voxels border a free cell.
TEST(SyntheticInstances, FreeSpaceInFrontIsKnownOnlyToAFullRayCastMap) {
  for (const MapObject& o : mugObjects(withMinVoxels(10))) {
    EXPECT_EQ(o.free_front_fraction, 0.0f);
  }
  const std::unique_ptr<FusedScene> full = fuse(true);
  auto objects = findObjects(*full->index, synth::kMugClass, withMinVoxels(10));
  ASSERT_TRUE(objects.isOk()) << objects.status().toString();
  ASSERT_FALSE(objects->empty());
  for (const MapObject& o : *objects) {
    EXPECT_GT(o.free_front_fraction, 0.5f) << o.voxel_count << " voxels";
    EXPECT_LE(o.free_front_fraction, 1.0f);
  }
}

}  // namespace
}  // namespace semmap
