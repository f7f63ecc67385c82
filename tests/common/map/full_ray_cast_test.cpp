// FreeSpaceMode::kFullRayCast against OctoMap's own insertPointCloud with
// discretize = true on real kitchen frames (7-Scenes redkitchen in
// ../shared/data): the same points, the same sensor origins, the same
// occupancy parameters, from an empty map; every leaf-size cell that either
// map knows is compared as free / occupied / unknown.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "map_test_util.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/map/semantic_map.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

enum class Cell : std::uint8_t { kFree, kOccupied };

std::uint64_t packed(unsigned x, unsigned y, unsigned z) {
  return static_cast<std::uint64_t>(x) | (static_cast<std::uint64_t>(y) << 16) |
         (static_cast<std::uint64_t>(z) << 32);
}

// Every leaf-size cell a tree knows, with its state, sorted by key; pruned
// leaves stand for all the cells they cover.
void addCells(std::vector<std::pair<std::uint64_t, Cell>>& cells, const octomap::OcTreeKey& k,
              unsigned depth, Cell state) {
  const unsigned half = 1u << (16 - depth) >> 1;
  if (depth == 16) {
    cells.push_back({packed(k[0], k[1], k[2]), state});
    return;
  }
  for (unsigned x = k[0] - half; x < k[0] + half; ++x)
    for (unsigned y = k[1] - half; y < k[1] + half; ++y)
      for (unsigned z = k[2] - half; z < k[2] + half; ++z)
        cells.push_back({packed(x, y, z), state});
}

std::vector<std::pair<std::uint64_t, Cell>> knownCells(const octomap::OcTree& tree) {
  std::vector<std::pair<std::uint64_t, Cell>> cells;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
    addCells(cells, it.getKey(), it.getDepth(),
             tree.isNodeOccupied(*it) ? Cell::kOccupied : Cell::kFree);
  std::sort(cells.begin(), cells.end());
  return cells;
}

std::vector<std::pair<std::uint64_t, Cell>> knownCells(const SemanticMap& map) {
  std::vector<std::pair<std::uint64_t, Cell>> cells;
  map.forEachLeaf([&](const octomap::OcTreeKey& key, unsigned depth, const SemanticOcTreeNode& n) {
    addCells(cells, key, depth, map.isOccupied(n) ? Cell::kOccupied : Cell::kFree);
  });
  std::sort(cells.begin(), cells.end());
  return cells;
}

struct Agreement {
  std::size_t known_either = 0;
  std::size_t agree = 0;
  std::size_t ours_free = 0, ours_occupied = 0, theirs_free = 0, theirs_occupied = 0;
  double fraction() const {
    return known_either == 0 ? 0.0 : static_cast<double>(agree) / static_cast<double>(known_either);
  }
};

Agreement compare(const std::vector<std::pair<std::uint64_t, Cell>>& ours,
                  const std::vector<std::pair<std::uint64_t, Cell>>& theirs) {
  Agreement a;
  std::size_t i = 0, j = 0;
  for (const auto& [k, s] : ours) (s == Cell::kFree ? a.ours_free : a.ours_occupied)++;
  for (const auto& [k, s] : theirs) (s == Cell::kFree ? a.theirs_free : a.theirs_occupied)++;
  while (i < ours.size() || j < theirs.size()) {
    ++a.known_either;
    if (j == theirs.size() || (i < ours.size() && ours[i].first < theirs[j].first)) {
      ++i;  // known to us only: disagreement (theirs unknown)
    } else if (i == ours.size() || theirs[j].first < ours[i].first) {
      ++j;
    } else {
      if (ours[i].second == theirs[j].second) ++a.agree;
      ++i;
      ++j;
    }
  }
  return a;
}

struct Case {
  double voxel_size_m;
  const char* frames;  // FrameSelection
};

class FullRayCast : public ::testing::TestWithParam<Case> {};

TEST_P(FullRayCast, AgreesWithOctomapDiscretisedInsertPointCloudOnKitchenFrames) {
  SEMMAP_SKIP_WITHOUT_SHARED_DATA(data);
  const Case c = GetParam();
  DatasetOptions dataset_options;
  dataset_options.frames = *FrameSelection::parse(c.frames);
  auto dataset = openDataset((data / "7scenes-redkitchen").string(), dataset_options);
  ASSERT_TRUE(dataset.isOk()) << dataset.status();

  MapOptions options;
  options.voxel_size_m = c.voxel_size_m;
  options.free_space = true;
  options.free_space_mode = FreeSpaceMode::kFullRayCast;
  auto map = SemanticMap::create(options, testing::mapTestClasses(2));
  ASSERT_TRUE(map.isOk());
  octomap::OcTree octree(c.voxel_size_m);
  octree.setProbHit(options.prob_hit);
  octree.setProbMiss(options.prob_miss);
  octree.setClampingThresMin(options.clamp_min);
  octree.setClampingThresMax(options.clamp_max);
  octree.setOccupancyThres(options.occupancy_threshold);

  std::size_t frames = 0;
  for (std::size_t f = 0; f < (*dataset)->size(); ++f) {
    auto frame = (*dataset)->read(f);
    ASSERT_TRUE(frame.isOk()) << frame.status();
    ASSERT_TRUE(frame->T_W_C.has_value());
    const int w = frame->width();
    const int h = frame->height();
    // Every pixel with depth in range carries a distribution, so the map's
    // endpoints are exactly the points OctoMap gets.
    ClassProbabilityImage probs = ClassProbabilityImage::create(w, h, 2);
    octomap::Pointcloud points;
    const Eigen::Matrix3f R = frame->T_W_C->linear().cast<float>();
    const Eigen::Vector3f t = frame->T_W_C->translation().cast<float>();
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        probs.pixel(u, v)[0] = 0.5f;
        probs.pixel(u, v)[1] = 0.5f;
        probs.setPrediction(u, v);
        const float d = frame->depth_m.at<float>(v, u);
        if (!(d >= options.min_range_m && d <= options.max_range_m)) continue;
        // The point as the map computes it (map_keys.h), so both key the
        // same endpoints.
        const Eigen::Vector3d ray = frame->camera.rayAtUnitDepth(u, v);
        const float q[3] = {d * static_cast<float>(ray.x() / ray.z()),
                            d * static_cast<float>(ray.y() / ray.z()), d};
        float p[3];
        for (int r = 0; r < 3; ++r)
          p[r] = (R(r, 0) * q[0] + (R(r, 1) * q[1] + R(r, 2) * q[2])) + t(r);
        points.push_back(p[0], p[1], p[2]);
      }
    }
    IntegrationStats stats;
    ASSERT_OK(map->integrate(*frame, probs, &stats));
    EXPECT_EQ(stats.points_integrated, points.size());
    EXPECT_EQ(stats.free_space_rays, stats.voxels_updated) << "one ray per endpoint voxel";
    octree.insertPointCloud(points, octomap::point3d(t.x(), t.y(), t.z()), /*maxrange=*/-1.0,
                            /*lazy_eval=*/false, /*discretize=*/true);
    ++frames;
  }
  ASSERT_GE(frames, 2u);
  const Agreement a = compare(knownCells(*map), knownCells(octree));
  ::testing::Test::RecordProperty("cells_known_to_either", std::to_string(a.known_either));
  ::testing::Test::RecordProperty("agreement", std::to_string(a.fraction()));
  std::printf(
      "%.0f cm, %zu frames: %zu cells known to either, agree %zu, agreement %.6f; ours %zu free "
      "%zu "
      "occupied, OctoMap %zu free %zu occupied\n",
      c.voxel_size_m * 100, frames, a.known_either, a.agree, a.fraction(), a.ours_free,
      a.ours_occupied, a.theirs_free, a.theirs_occupied);
  // A real room: several times more free than occupied cells, thousands
  // of each, so the comparison is not a toy.
  EXPECT_GT(a.theirs_occupied, 5000u);
  EXPECT_GT(a.theirs_free, 3 * a.theirs_occupied);
  EXPECT_GE(a.fraction(), 0.99);
  // And the map answers free and unknown: cells OctoMap never saw are not
  // in our tree either (checked by the agreement), the counts match.
  EXPECT_NEAR(static_cast<double>(a.ours_free), static_cast<double>(a.theirs_free),
              0.01 * static_cast<double>(a.theirs_free));
}

INSTANTIATE_TEST_SUITE_P(
    Kitchen, FullRayCast,
    ::testing::Values(Case{0.05, "0,20,40,60,80,100,120,140"}, Case{0.02, "0,30,60"}),
    [](const ::testing::TestParamInfo<Case>& info) {
      return std::to_string(static_cast<int>(info.param.voxel_size_m * 100 + 0.5)) + "cm";
    });

}  // namespace
}  // namespace semmap
