#include <gtest/gtest.h>

#include "map_test_scene.h"
#include "map_test_util.h"
#include "semmap/map/semantic_map.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

constexpr ClassId kFloor = 1;
constexpr ClassId kBox = 2;

struct VoxelSet {
  std::vector<Eigen::Vector3d> centres;
};

// Occupied voxel centres with the given argmax class whose centre is at
// least `min_height_m` above the floor.
VoxelSet occupiedOfClass(const SemanticMap& map, int cls, double min_height_m) {
  VoxelSet set;
  for (const testing::MapLeaf& leaf : testing::mapLeaves(map)) {
    if (!map.isOccupied(*leaf.node) || map.argmax(*leaf.node) != cls) continue;
    const octomap::point3d c = leaf.center;
    if (c.z() >= min_height_m) set.centres.emplace_back(c.x(), c.y(), c.z());
  }
  return set;
}

std::size_t stillOccupied(const SemanticMap& map, const VoxelSet& set) {
  std::size_t n = 0;
  for (const auto& p : set.centres) {
    const SemanticOcTreeNode* node = map.findVoxel(p);
    if (node != nullptr && map.isOccupied(*node)) ++n;
  }
  return n;
}

/// Fuses `frames` views of `scene` from `poses` (cycled), each labelled
/// with its true classes at p = 0.8.
Status fuseViews(SemanticMap& map, const testing::MapScene& scene, const PinholeCamera& camera,
                 const std::vector<Eigen::Isometry3d>& poses, int frames) {
  for (int i = 0; i < frames; ++i) {
    const auto view =
        testing::renderScene(scene, camera, poses[static_cast<std::size_t>(i) % poses.size()]);
    SEMMAP_RETURN_IF_ERROR(
        map.integrate(view.frame, testing::softFromLabels(view.frame.labels, 3, 0.8f)));
  }
  return okStatus();
}

/// A room with a box on the floor, before and after the box moved 0.6 m
/// along x, seen by one small camera from an orbit of 8 poses.
struct MovedBoxScenes {
  testing::MapScene before;
  testing::MapScene after;
  PinholeCamera camera = testing::smallCamera(96, 72, 70.0);
  std::vector<Eigen::Isometry3d> poses =
      testing::orbitPoses({0.3, 0.0, 0.1}, 1.3, 0.9, 8, 0.2, M_PI);

  MovedBoxScenes() {
    before.floor_class = kFloor;
    before.boxes.push_back(
        {Eigen::Vector3d(-0.1, -0.1, 0.0), Eigen::Vector3d(0.1, 0.1, 0.3), kBox});
    after = before;
    after.boxes[0].min_W += Eigen::Vector3d(0.6, 0.0, 0.0);
    after.boxes[0].max_W += Eigen::Vector3d(0.6, 0.0, 0.0);
  }
};

/// An empty map of 5 cm voxels that clears free space by full ray casts.
Result<SemanticMap> fullRayCastMap() {
  MapOptions options;
  options.voxel_size_m = 0.05;
  options.free_space = true;
  options.free_space_mode = FreeSpaceMode::kFullRayCast;
  return SemanticMap::create(options, testing::mapTestClasses(3));
}

class MovedObject : public ::testing::TestWithParam<double> {};

// Sequence A sees a box at one place, sequence B the same room with the box
// moved 0.6 m away. With free space the old box's voxels stop being
// reported occupied within kMaxFrames of sequence B; without, they stay.
// With the default hit/miss model a voxel saturated at clamp_max (0.97,
// 3.48 log-odds) needs ⌈3.48 / 0.405⌉ = 9 misses: one per frame, so 9
// frames is the floor; we allow one more for ray coverage.
TEST_P(MovedObject, FreeSpaceClearsTheOldPosition) {
  constexpr int kMaxFrames = 10;
  const double res = GetParam();
  const MovedBoxScenes scenes;
  const auto& [before, after, camera, poses] = scenes;
  for (const bool free_space : {true, false}) {
    MapOptions options;
    options.voxel_size_m = res;
    options.free_space = free_space;
    options.free_space_pixel_stride = 1;
    options.free_space_margin_m = 0.03f;
    auto map = SemanticMap::create(options, testing::mapTestClasses(3));
    ASSERT_TRUE(map.isOk());
    ASSERT_OK(fuseViews(*map, before, camera, poses, 16));
    // Box voxels clear of the floor by more than the margin (voxels closer
    // to the new surface behind them than the margin are, by design, kept).
    const VoxelSet old_box = occupiedOfClass(*map, kBox, 0.12);
    ASSERT_GT(old_box.centres.size(), 20u);
    const std::size_t floor_before = occupiedOfClass(*map, kFloor, -1.0).centres.size();

    int cleared_after = -1;
    for (int i = 0; i < 2 * kMaxFrames; ++i) {
      const auto view =
          testing::renderScene(after, camera, poses[static_cast<std::size_t>(i) % poses.size()]);
      IntegrationStats stats;
      ASSERT_OK(
          map->integrate(view.frame, testing::softFromLabels(view.frame.labels, 3, 0.8f), &stats));
      if (free_space) {
        EXPECT_GT(stats.free_space_rays, 0u);
      }
      if (cleared_after < 0 && stillOccupied(*map, old_box) == 0) cleared_after = i + 1;
    }
    if (free_space) {
      EXPECT_GE(cleared_after, 1);
      EXPECT_LE(cleared_after, kMaxFrames) << "old box voxels still occupied";
      // The new box is there and the floor was not eroded.
      EXPECT_GT(occupiedOfClass(*map, kBox, 0.12).centres.size(), old_box.centres.size() / 2);
      const std::size_t floor_after = stillOccupied(*map, occupiedOfClass(*map, kFloor, -1.0));
      EXPECT_GE(static_cast<double>(floor_after), 0.95 * static_cast<double>(floor_before));
      // Free space changes occupancy only: the old voxels keep their class.
      const SemanticOcTreeNode* node = map->findVoxel(old_box.centres.front());
      ASSERT_NE(node, nullptr);
      EXPECT_EQ(map->argmax(*node), kBox);
    } else {
      EXPECT_EQ(cleared_after, -1);
      EXPECT_EQ(stillOccupied(*map, old_box), old_box.centres.size());
    }
    const MapCounts incremental = map->counts();
    map->recomputeCounts();
    EXPECT_EQ(incremental.occupied_voxels, map->counts().occupied_voxels);
    EXPECT_EQ(incremental.leaf_voxels, map->counts().leaf_voxels);
  }
}

INSTANTIATE_TEST_SUITE_P(VoxelSizes, MovedObject, ::testing::Values(0.02, 0.05));

TEST(FreeSpace, NeverCreatesVoxelsInUnknownSpace) {
  testing::MapScene scene;
  MapOptions options;
  options.free_space = true;
  auto map = SemanticMap::create(options, testing::mapTestClasses(3));
  ASSERT_TRUE(map.isOk());
  const auto view = testing::renderScene(scene, testing::smallCamera(),
                                         testing::lookAt({0, 0, 1.0}, {0.3, 0, 0}));
  IntegrationStats stats;
  ASSERT_OK(
      map->integrate(view.frame, testing::softFromLabels(view.frame.labels, 3, 0.8f), &stats));
  EXPECT_GT(stats.free_space_cells, 0u);
  EXPECT_EQ(stats.voxels_freed, 0u);  // nothing existed in front of the floor
  EXPECT_EQ(map->counts().leaf_voxels, stats.voxels_created);
}

// kFullRayCast: the space between the camera and the floor becomes free
// voxels, the space below the floor stays unknown, free leaves carry no
// class observations, and the incremental counts survive the pruning.
TEST(FullRayCast, CreatesFreeSpaceAndLeavesTheUnseenUnknown) {
  testing::MapScene scene;
  auto map = fullRayCastMap();
  ASSERT_TRUE(map.isOk());
  const Eigen::Vector3d camera_W(0, 0, 1.0);
  const Eigen::Vector3d target_W(0.3, 0, 0);
  for (int frame = 0; frame < 12; ++frame) {
    const auto view =
        testing::renderScene(scene, testing::smallCamera(), testing::lookAt(camera_W, target_W));
    IntegrationStats stats;
    ASSERT_OK(
        map->integrate(view.frame, testing::softFromLabels(view.frame.labels, 3, 0.8f), &stats));
    EXPECT_EQ(stats.free_space_rays, stats.voxels_updated);
    if (frame == 0) {
      EXPECT_GT(stats.free_voxels_created, 100u);
    } else {
      EXPECT_EQ(stats.free_voxels_created, 0u) << "the same view sees no new space";
    }
  }
  const Eigen::Vector3d midway = 0.5 * (camera_W + target_W);
  const SemanticOcTreeNode* free_node = map->findVoxel(midway);
  ASSERT_NE(free_node, nullptr);
  EXPECT_FALSE(map->isOccupied(*free_node));
  EXPECT_FALSE(free_node->hasObservations());
  // At the lower clamp after 12 misses, and merged with its equal siblings.
  EXPECT_NEAR(free_node->getOccupancy(), MapOptions{}.clamp_min, 1e-4);
  // The floor z = 0 lies on a voxel border: its points key into one of the
  // two voxels beside it.
  const SemanticOcTreeNode* below = map->findVoxel(target_W + Eigen::Vector3d(0, 0, -0.01));
  const SemanticOcTreeNode* above = map->findVoxel(target_W + Eigen::Vector3d(0, 0, 0.01));
  EXPECT_TRUE((below != nullptr && map->isOccupied(*below)) ||
              (above != nullptr && map->isOccupied(*above)));
  EXPECT_EQ(map->findVoxel(target_W + Eigen::Vector3d(0, 0, -0.3)), nullptr) << "below the floor";
  EXPECT_EQ(map->findVoxel(camera_W + Eigen::Vector3d(0, 0, 0.5)), nullptr) << "behind the camera";
  std::size_t pruned = 0;
  for (const testing::MapLeaf& leaf : testing::mapLeaves(*map)) pruned += leaf.depth < 16 ? 1 : 0;
  EXPECT_GT(pruned, 0u) << "equal free siblings are merged";
  const MapCounts incremental = map->counts();
  map->recomputeCounts();
  EXPECT_EQ(incremental.occupied_voxels, map->counts().occupied_voxels);
  EXPECT_EQ(incremental.leaf_voxels, map->counts().leaf_voxels);
  EXPECT_EQ(incremental.inner_nodes, map->counts().inner_nodes);
}

// A moved object fades out under kFullRayCast too, and the space it left
// becomes free (not unknown).
TEST(FullRayCast, MovedObjectBecomesFreeSpace) {
  const MovedBoxScenes scenes;
  const auto& [before, after, camera, poses] = scenes;
  auto map = fullRayCastMap();
  ASSERT_TRUE(map.isOk());
  ASSERT_OK(fuseViews(*map, before, camera, poses, 16));
  const VoxelSet old_box = occupiedOfClass(*map, kBox, 0.12);
  ASSERT_GT(old_box.centres.size(), 10u);
  ASSERT_OK(fuseViews(*map, after, camera, poses, 16));
  EXPECT_EQ(stillOccupied(*map, old_box), 0u);
  for (const auto& p : old_box.centres) {
    const SemanticOcTreeNode* node = map->findVoxel(p);
    ASSERT_NE(node, nullptr) << "known free, not unknown";
    EXPECT_FALSE(map->isOccupied(*node));
  }
  const MapCounts incremental = map->counts();
  map->recomputeCounts();
  EXPECT_EQ(incremental.occupied_voxels, map->counts().occupied_voxels);
  EXPECT_EQ(incremental.leaf_voxels, map->counts().leaf_voxels);
  EXPECT_EQ(incremental.inner_nodes, map->counts().inner_nodes);
}

}  // namespace
}  // namespace semmap
