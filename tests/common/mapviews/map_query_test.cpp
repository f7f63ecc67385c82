// The object query's product features (ObjectQueryOptions: margin,
// core/halo grouping, size prior) on a hand-made scene whose voxel beliefs
// are known: a table top seen from above by one camera, with four real
// mugs, a weak mug-labelled strip touching one of them, a weak bridge
// joining two others, and a long confident false "mug" slab — the failure
// modes of a noisy per-pixel classifier fused into a map.
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/check.h"
#include "semmap/map/map_index.h"
#include "semmap/map/map_query.h"
#include "semmap/map/semantic_map.h"
#include "table_top_scene.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

constexpr ClassId kTable = testing::kTableTopTable;
constexpr ClassId kMug = testing::kTableTopMug;
constexpr int kClasses = testing::kTableTopClasses;
constexpr double kVoxelM = testing::kTableTopVoxelM;
constexpr double kPlaneZ = testing::kTableTopPlaneZ;
using Region = testing::TableTopRegion;

constexpr std::array<float, kClasses> kStrongMug{0.05f, 0.05f, 0.90f};
constexpr std::array<float, kClasses> kWeakMug{0.05f, 0.40f, 0.55f};  // margin 0.15 over table

// First match wins, so the weak strips come after the mugs they touch.
const std::vector<Region>& regions() {
  static const std::vector<Region> r = {
      {"mug A", -0.30, -0.20, -0.04, 0.06, kStrongMug, true},
      {"weak strip touching A", -0.20, 0.00, -0.04, 0.06, kWeakMug, false},
      {"mug B", 0.20, 0.30, 0.10, 0.20, kStrongMug, true},
      {"mug C", 0.20, 0.30, -0.26, -0.16, kStrongMug, true},
      {"weak bridge C-D", 0.30, 0.36, -0.26, -0.16, kWeakMug, false},
      {"mug D", 0.36, 0.46, -0.26, -0.16, kStrongMug, true},
      // 0.8 m × 0.06 m, more confident than any mug.
      {"false slab", -0.40, 0.40, -0.42, -0.36, {0.02f, 0.03f, 0.95f}, false},
  };
  return r;
}

using Scene = testing::TableTopScene;

const Scene& scene() {
  static const std::unique_ptr<Scene> s = testing::buildTableTopScene(regions(), 200);
  return *s;
}

double extentOf(const MapObject& o) {
  return o.box_W.sizes().maxCoeff();
}

/// The real mug whose centre is nearest to the object's centroid, and the
/// per-axis distance.
const Region* nearestMug(const MapObject& o, double* distance) {
  const Region* best = nullptr;
  double best_d = 1e9;
  for (const Region& r : regions()) {
    if (!r.real_mug) continue;
    const double d = (o.centroid_W - r.centre()).cwiseAbs().maxCoeff();
    if (d < best_d) {
      best_d = d;
      best = &r;
    }
  }
  *distance = best_d;
  return best;
}

/// Every real mug found exactly once, within one voxel of its true centre
/// on every axis, and no other object.
void expectExactlyTheRealMugs(const std::vector<MapObject>& objects) {
  std::vector<std::string> found;
  for (const MapObject& o : objects) {
    double d = 0.0;
    const Region* r = nearestMug(o, &d);
    ASSERT_NE(r, nullptr);
    EXPECT_LE(d, kVoxelM) << "object at " << o.centroid_W.transpose() << " (extent " << extentOf(o)
                          << " m) is not a real mug; nearest " << r->name;
    found.push_back(r->name);
  }
  std::sort(found.begin(), found.end());
  EXPECT_EQ(found, (std::vector<std::string>{"mug A", "mug B", "mug C", "mug D"}));
}

TEST(ObjectQueryFeaturesTest, SceneHasTheIntendedBeliefs) {
  const MapIndex& index = *scene().index;
  ASSERT_GT(index.size(), 1000u);
  auto at = [&](double x, double y) {
    auto d = classDistributionAt(index, Eigen::Vector3d(x, y, kPlaneZ));
    EXPECT_OK(d.status());
    return d.isOk() ? *d : std::vector<float>(kClasses, 0.0f);
  };
  const auto mug = at(-0.25, 0.01);
  EXPECT_GT(mug[kMug], 0.85f);
  const auto weak = at(-0.10, 0.01);
  EXPECT_GT(weak[kMug], weak[kTable]);
  EXPECT_LT(weak[kMug] - weak[kTable], 0.2f);
  const auto slab = at(0.0, -0.39);
  EXPECT_GT(slab[kMug], mug[kMug]);
  const auto table = at(0.0, 0.20);
  EXPECT_GT(table[kTable], 0.85f);
}

TEST(ObjectQueryFeaturesTest, PlainQueryMergesWeakNeighboursAndRanksTheSlabFirst) {
  auto objects = findObjects(*scene().index, kMug);
  ASSERT_OK(objects.status());
  // A + strip, B, C + bridge + D, the slab.
  ASSERT_EQ(objects->size(), 4u);
  EXPECT_NEAR(extentOf(objects->front()), 0.80, 1e-6);  // the slab wins on evidence mass
  std::vector<double> extents;
  for (const MapObject& o : *objects) extents.push_back(extentOf(o));
  std::sort(extents.begin(), extents.end());
  EXPECT_NEAR(extents[0], 0.10, 1e-6);  // B alone
  EXPECT_NEAR(extents[1], 0.26, 1e-6);  // C + bridge + D
  EXPECT_NEAR(extents[2], 0.30, 1e-6);  // A + strip
}

TEST(ObjectQueryFeaturesTest, ExtentPriorDropsTheSlab) {
  ObjectQueryOptions o;
  o.max_extent_m = 0.20;
  auto objects = findObjects(*scene().index, kMug, o);
  ASSERT_OK(objects.status());
  for (const MapObject& m : *objects) EXPECT_LE(extentOf(m), 0.20 + 1e-9);
  // Alone it also drops the real mugs merged with weak voxels: only B is left.
  ASSERT_EQ(objects->size(), 1u);
  double d = 0.0;
  EXPECT_STREQ(nearestMug(objects->front(), &d)->name, "mug B");
  EXPECT_LE(d, kVoxelM);
  // A lower bound drops everything smaller than it.
  o.min_extent_m = 0.15;
  auto none = findObjects(*scene().index, kMug, o);
  ASSERT_OK(none.status());
  EXPECT_TRUE(none->empty());
}

TEST(ObjectQueryFeaturesTest, MarginSplitsRealMugsFromWeakNeighbours) {
  ObjectQueryOptions o;
  o.min_margin = 0.3f;
  o.max_extent_m = 0.20;
  auto objects = findObjects(*scene().index, kMug, o);
  ASSERT_OK(objects.status());
  expectExactlyTheRealMugs(*objects);
  for (const MapObject& m : *objects) {
    EXPECT_NEAR(extentOf(m), 0.10, 1e-6);
    EXPECT_GE(m.mean_margin, 0.3f);
  }
  // Without the size prior the slab is back, and ranked first.
  o.max_extent_m = 0.0;
  auto with_slab = findObjects(*scene().index, kMug, o);
  ASSERT_OK(with_slab.status());
  ASSERT_EQ(with_slab->size(), 5u);
  EXPECT_NEAR(extentOf(with_slab->front()), 0.80, 1e-6);
}

TEST(ObjectQueryFeaturesTest, CoreHaloKeepsARimButNotTheWeakStripOrBridge) {
  ObjectQueryOptions o;
  o.core_belief = 0.8f;
  o.halo_voxels = 1;
  o.max_extent_m = 0.20;
  std::vector<std::vector<std::uint32_t>> voxels;
  auto objects = findObjects(*scene().index, kMug, o, &voxels);
  ASSERT_OK(objects.status());
  expectExactlyTheRealMugs(*objects);
  ASSERT_EQ(voxels.size(), objects->size());
  const MapIndex& index = *scene().index;
  for (std::size_t k = 0; k < objects->size(); ++k) {
    const MapObject& m = (*objects)[k];
    // The 5 × 5 core plus at most one column of weak voxels.
    EXPECT_GE(m.voxel_count, 25u);
    EXPECT_LE(m.voxel_count, 30u);
    EXPECT_EQ(voxels[k].size(), m.voxel_count);
    EXPECT_LE(extentOf(m), 0.12 + 1e-6);
    std::size_t weak = 0;
    for (const std::uint32_t v : voxels[k]) {
      EXPECT_EQ(index.voxels()[v].label, kMug);
      if (index.voxels()[v].confidence < 0.8f) ++weak;
    }
    EXPECT_LE(weak, 5u);
  }
  // Cores joined only by weak voxels stay two objects even without a size
  // prior; the strip beyond one step of mug A is not part of it.
  o.max_extent_m = 0.0;
  auto unbounded = findObjects(*scene().index, kMug, o);
  ASSERT_OK(unbounded.status());
  ASSERT_EQ(unbounded->size(), 5u);  // four mugs and the slab
  // halo 0: only the cores.
  o.halo_voxels = 0;
  o.max_extent_m = 0.20;
  auto cores = findObjects(*scene().index, kMug, o);
  ASSERT_OK(cores.status());
  expectExactlyTheRealMugs(*cores);
  for (const MapObject& m : *cores) EXPECT_EQ(m.voxel_count, 25u);
}

TEST(ObjectQueryFeaturesTest, PrincipalExtentsAndThicknessPrior) {
  auto objects = findObjects(*scene().index, kMug);
  ASSERT_OK(objects.status());
  for (const MapObject& m : *objects) {
    const Eigen::Vector3d& e = m.principal_extents_m;
    EXPECT_GE(e.x(), e.y());
    EXPECT_GE(e.y(), e.z());
    // Everything lies in one voxel layer of the plane.
    EXPECT_NEAR(e.z(), kVoxelM, 1e-6);
    // Along the principal axes a shape is never longer than its box diagonal
    // in the plane, nor shorter than its longest box side.
    const Eigen::Vector3d box = m.box_W.sizes();
    EXPECT_LE(e.x(), std::hypot(box.x(), box.y()) + 1e-6);
    EXPECT_GE(e.x(), box.maxCoeff() - 1e-6);
  }
  // The slab's distinct sides fix its axes: 0.80 × 0.06 × 0.02 m.
  EXPECT_NEAR(objects->front().principal_extents_m.x(), 0.80, 1e-6);
  EXPECT_NEAR(objects->front().principal_extents_m.y(), 0.06, 1e-6);
  // A thickness prior above one voxel drops every flat object, at or below
  // it keeps them all.
  ObjectQueryOptions o;
  o.min_thickness_m = kVoxelM;
  auto flat = findObjects(*scene().index, kMug, o);
  ASSERT_OK(flat.status());
  EXPECT_EQ(flat->size(), objects->size());
  o.min_thickness_m = 1.5 * kVoxelM;
  auto none = findObjects(*scene().index, kMug, o);
  ASSERT_OK(none.status());
  EXPECT_TRUE(none->empty());
}

TEST(ObjectQueryFeaturesTest, NearestObjectUsesTheSameOptions) {
  ObjectQueryOptions o;
  o.min_margin = 0.3f;
  o.max_extent_m = 0.20;
  // From a point on the weak strip the plain query finds the strip (part of
  // A's component) at once; with the options the nearest mug is A, whose
  // edge voxel centre is 0.16 m away (B is 0.28 m away).
  double plain_distance = 0.0, distance = 0.0;
  const Eigen::Vector3d p(-0.05, 0.01, kPlaneZ);
  auto plain = nearestObject(*scene().index, kMug, p, {}, &plain_distance);
  ASSERT_OK(plain.status());
  EXPECT_LT(plain_distance, 0.011);
  auto real = nearestObject(*scene().index, kMug, p, o, &distance);
  ASSERT_OK(real.status());
  double d = 0.0;
  EXPECT_STREQ(nearestMug(*real, &d)->name, "mug A");
  EXPECT_LE(d, kVoxelM);
  EXPECT_NEAR(distance, 0.16, 0.011);
}

TEST(ObjectQueryFeaturesTest, RejectsBadOptions) {
  const MapIndex& index = *scene().index;
  auto bad = [&](auto mutate) {
    ObjectQueryOptions o;
    mutate(o);
    EXPECT_STATUS_CODE(findObjects(index, kMug, o).status(), StatusCode::kInvalidArgument);
  };
  bad([](ObjectQueryOptions& o) { o.min_margin = -0.1f; });
  bad([](ObjectQueryOptions& o) { o.min_margin = 1.5f; });
  bad([](ObjectQueryOptions& o) { o.core_belief = 2.0f; });
  bad([](ObjectQueryOptions& o) { o.halo_voxels = -1; });
  bad([](ObjectQueryOptions& o) { o.min_extent_m = -0.1; });
  bad([](ObjectQueryOptions& o) { o.max_extent_m = std::nan(""); });
  bad([](ObjectQueryOptions& o) { o.min_thickness_m = -0.01; });
  bad([](ObjectQueryOptions& o) {
    o.min_extent_m = 0.3;
    o.max_extent_m = 0.2;
  });
}

}  // namespace
}  // namespace semmap
