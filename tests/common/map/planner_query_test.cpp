#include "semmap/map/planner_query.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "map_test_scene.h"
#include "map_test_util.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

constexpr ClassId kFloor = 1;
constexpr ClassId kBox = 2;
const Eigen::Vector3d kCamera(0.0, 0.0, 1.0);
const Eigen::Vector3d kTarget(0.3, 0.0, 0.0);

// A floor and a box seen from one place, 12 times, at 5 cm.
SemanticMap sceneMap(bool free_space, FreeSpaceMode mode = FreeSpaceMode::kFullRayCast) {
  testing::MapScene scene;
  scene.floor_class = kFloor;
  scene.boxes.push_back({Eigen::Vector3d(0.35, -0.1, 0.0), Eigen::Vector3d(0.55, 0.1, 0.2), kBox});
  MapOptions options;
  options.voxel_size_m = 0.05;
  options.free_space = free_space;
  options.free_space_mode = mode;
  auto map = SemanticMap::create(options, testing::mapTestClasses(3));
  SEMMAP_CHECK(map.isOk());
  for (int i = 0; i < 12; ++i) {
    const auto view =
        testing::renderScene(scene, testing::smallCamera(), testing::lookAt(kCamera, kTarget));
    SEMMAP_CHECK(
        map->integrate(view.frame, testing::softFromLabels(view.frame.labels, 3, 0.8f)).isOk());
  }
  return std::move(map).value();
}

CellState bruteState(const SemanticMap& map, const Eigen::Vector3d& p) {
  const octomap::OcTreeKey key = testing::keyProbe(map).coordToKey(octomap::point3d(
      static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  const SemanticOcTreeNode* node = map.findNode(key);
  if (node == nullptr) return CellState::kUnknown;
  return map.isOccupied(*node) ? CellState::kOccupied : CellState::kFree;
}

TEST(PlannerQuery, PointStatesInEveryMode) {
  const SemanticMap full = sceneMap(true);
  const Eigen::Vector3d midway = 0.5 * (kCamera + kTarget);
  auto free_point = queryPoint(full, midway);
  ASSERT_TRUE(free_point.isOk()) << free_point.status();
  EXPECT_EQ(free_point->state, CellState::kFree);
  EXPECT_EQ(free_point->free_space_mode, FreeSpaceMode::kFullRayCast);
  EXPECT_LT(free_point->occupancy_probability, 0.5f);
  EXPECT_FALSE(free_point->has_observations);
  EXPECT_EQ(free_point->label, -1);
  EXPECT_GE(free_point->size_m, 0.05);
  EXPECT_LE((free_point->center_W - midway).cwiseAbs().maxCoeff(), 0.5 * free_point->size_m);

  // The box's top face, seen from above.
  auto box = queryPoint(full, Eigen::Vector3d(0.42, 0.0, 0.19));
  ASSERT_TRUE(box.isOk());
  EXPECT_EQ(box->state, CellState::kOccupied);
  EXPECT_GT(box->occupancy_probability, 0.5f);
  EXPECT_TRUE(box->has_observations);
  EXPECT_EQ(box->label, kBox);
  EXPECT_GT(box->label_probability, 0.5f);
  EXPECT_DOUBLE_EQ(box->size_m, 0.05);

  auto below = queryPoint(full, Eigen::Vector3d(0.3, 0.0, -0.4));
  ASSERT_TRUE(below.isOk());
  EXPECT_EQ(below->state, CellState::kUnknown);
  EXPECT_FLOAT_EQ(below->occupancy_probability, 0.5f);

  // The same views without full ray casting: the space the rays crossed is
  // unknown, and the answer says which mode it comes from.
  const SemanticMap clear = sceneMap(true, FreeSpaceMode::kClearSeenSurface);
  auto unknown = queryPoint(clear, midway);
  ASSERT_TRUE(unknown.isOk());
  EXPECT_EQ(unknown->state, CellState::kUnknown);
  EXPECT_EQ(unknown->free_space_mode, FreeSpaceMode::kClearSeenSurface);
  const SemanticMap off = sceneMap(false);
  auto off_answer = queryPoint(off, Eigen::Vector3d(0.42, 0.0, 0.19));
  ASSERT_TRUE(off_answer.isOk());
  EXPECT_EQ(off_answer->state, CellState::kOccupied);
  EXPECT_EQ(off_answer->free_space_mode, FreeSpaceMode::kOff);

  EXPECT_STATUS_CODE(
      queryPoint(full, Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0, 0)).status(),
      StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(queryPoint(full, Eigen::Vector3d(5000.0, 0, 0)).status(),
                     StatusCode::kInvalidArgument);
}

// Every cell of a box, looked up one by one, against the counts.
TEST(PlannerQuery, BoxCountsMatchCellByCellLookups) {
  const SemanticMap map = sceneMap(true);
  const double res = map.voxelSizeM();
  for (const Eigen::AlignedBox3d& box :
       {Eigen::AlignedBox3d(Eigen::Vector3d(-0.2, -0.3, -0.12), Eigen::Vector3d(0.61, 0.33, 0.97)),
        Eigen::AlignedBox3d(Eigen::Vector3d(0.4, 0.0, 0.1), Eigen::Vector3d(0.4, 0.0, 0.1)),
        Eigen::AlignedBox3d(Eigen::Vector3d(-1.0, -1.0, -1.0), Eigen::Vector3d(1.0, 1.0, 1.5))}) {
    auto counts = countCellsInBox(map, box);
    ASSERT_TRUE(counts.isOk()) << counts.status();
    EXPECT_EQ(counts->free_space_mode, FreeSpaceMode::kFullRayCast);
    BoxCellCounts want;
    const Eigen::Vector3d first = ((box.min() / res).array() - 0.5).ceil();
    const Eigen::Vector3d last = ((box.max() / res).array() - 0.5).floor();
    for (double x = first.x(); x <= last.x(); ++x) {
      for (double y = first.y(); y <= last.y(); ++y) {
        for (double z = first.z(); z <= last.z(); ++z) {
          const Eigen::Vector3d centre = (Eigen::Vector3d(x, y, z).array() + 0.5) * res;
          ++want.total;
          switch (bruteState(map, centre)) {
            case CellState::kOccupied:
              ++want.occupied;
              break;
            case CellState::kFree:
              ++want.free;
              break;
            case CellState::kUnknown:
              ++want.unknown;
              break;
          }
        }
      }
    }
    EXPECT_EQ(counts->total, want.total);
    EXPECT_EQ(counts->occupied, want.occupied);
    EXPECT_EQ(counts->free, want.free);
    EXPECT_EQ(counts->unknown, want.unknown);
    EXPECT_DOUBLE_EQ(counts->cell_volume_m3, res * res * res);
  }
  auto big = countCellsInBox(
      map, Eigen::AlignedBox3d(Eigen::Vector3d(-1.0, -1.0, -1.0), Eigen::Vector3d(1.0, 1.0, 1.5)));
  ASSERT_TRUE(big.isOk());
  EXPECT_GT(big->occupied, 100u);
  EXPECT_GT(big->free, 1000u);
  EXPECT_GT(big->unknown, 1000u);

  EXPECT_STATUS_CODE(
      countCellsInBox(map, Eigen::AlignedBox3d(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 1)))
          .status(),
      StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(
      countCellsInBox(
          map, Eigen::AlignedBox3d(Eigen::Vector3d(0, 0, 0),
                                   Eigen::Vector3d(std::numeric_limits<double>::infinity(), 1, 1)))
          .status(),
      StatusCode::kInvalidArgument);
}

TEST(PlannerQuery, RayStopsAtTheSurfaceItLooksAt) {
  const SemanticMap map = sceneMap(true);
  auto hit = castRay(map, kCamera, kTarget - kCamera);
  ASSERT_TRUE(hit.isOk()) << hit.status();
  EXPECT_EQ(hit->outcome, RayOutcome::kOccupied);
  EXPECT_EQ(hit->free_space_mode, FreeSpaceMode::kFullRayCast);
  // The floor under the target, entered within one voxel of it.
  EXPECT_NEAR(hit->distance_m, (kTarget - kCamera).norm(), 0.05 * std::sqrt(3.0));
  EXPECT_NEAR(hit->cell_center_W.z(), 0.0, 0.05);
  EXPECT_GT(hit->occupancy_probability, 0.5f);
  EXPECT_GT(hit->cells_traversed, 10u);

  // Upwards from the camera: unknown right behind it; ignoring unknown
  // cells the ray runs to its range.
  auto up = castRay(map, kCamera, Eigen::Vector3d(0.0, 0.0, 1.0));
  ASSERT_TRUE(up.isOk());
  EXPECT_EQ(up->outcome, RayOutcome::kUnknown);
  EXPECT_LT(up->distance_m, 0.1);
  RayCastOptions ignore;
  ignore.unknown_stops = false;
  ignore.max_range_m = 2.0;
  auto far = castRay(map, kCamera, Eigen::Vector3d(0.0, 0.0, 1.0), ignore);
  ASSERT_TRUE(far.isOk());
  EXPECT_EQ(far->outcome, RayOutcome::kMaxRange);
  EXPECT_DOUBLE_EQ(far->distance_m, 2.0);
  EXPECT_NEAR(far->end_W.z(), 3.0, 1e-12);

  // In a map without full ray casting the same ray stops at once on
  // unknown, unless told to look through it to the first surface.
  const SemanticMap clear = sceneMap(true, FreeSpaceMode::kClearSeenSurface);
  auto stopped = castRay(clear, kCamera, kTarget - kCamera);
  ASSERT_TRUE(stopped.isOk());
  EXPECT_EQ(stopped->outcome, RayOutcome::kUnknown);
  EXPECT_EQ(stopped->distance_m, 0.0);
  auto surface = castRay(clear, kCamera, kTarget - kCamera, ignore);
  ASSERT_TRUE(surface.isOk());
  EXPECT_EQ(surface->outcome, RayOutcome::kOccupied);
  EXPECT_NEAR(surface->distance_m, hit->distance_m, 1e-9);

  RayCastOptions bad;
  bad.max_range_m = 0.0;
  EXPECT_STATUS_CODE(castRay(map, kCamera, Eigen::Vector3d(1, 0, 0), bad).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(castRay(map, kCamera, Eigen::Vector3d::Zero()).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(castRay(map, Eigen::Vector3d(1e6, 0, 0), Eigen::Vector3d(1, 0, 0)).status(),
                     StatusCode::kInvalidArgument);
}

// Random rays against a fine march along the same line: the cell that
// stopped the ray has the state it claims, the ray enters it at the
// reported distance, and no sample of the line before that point lies in a
// cell that should have stopped it.
TEST(PlannerQuery, RayCastsMatchAFineMarch) {
  const SemanticMap map = sceneMap(true);
  const double res = map.voxelSizeM();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(-1.0, 1.0);
  int occupied_hits = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d dir =
        (kTarget - kCamera) + Eigen::Vector3d(angle(rng) * 0.6, angle(rng) * 0.6, angle(rng) * 0.2);
    const Eigen::Vector3d unit = dir.normalized();
    for (const bool unknown_stops : {true, false}) {
      SCOPED_TRACE(::testing::Message() << "ray " << i << " unknown_stops " << unknown_stops);
      RayCastOptions options;
      options.unknown_stops = unknown_stops;
      options.max_range_m = 3.0;
      auto ray = castRay(map, kCamera, dir, options);
      ASSERT_TRUE(ray.isOk());
      const double d = ray->distance_m;
      EXPECT_LT((ray->end_W - (kCamera + d * unit)).norm(), 1e-9);
      if (ray->outcome == RayOutcome::kOccupied || ray->outcome == RayOutcome::kUnknown) {
        const CellState claimed =
            ray->outcome == RayOutcome::kOccupied ? CellState::kOccupied : CellState::kUnknown;
        EXPECT_EQ(bruteState(map, ray->cell_center_W), claimed);
        // The entry point lies on the stopping cell's surface.
        const Eigen::Vector3d offset = (ray->end_W - ray->cell_center_W).cwiseAbs();
        EXPECT_LE(offset.maxCoeff(), 0.5 * res + 1e-9);
        if (d > 0.0) {
          EXPECT_NEAR(offset.maxCoeff(), 0.5 * res, 1e-9);
        }
        occupied_hits += claimed == CellState::kOccupied ? 1 : 0;
      } else {
        EXPECT_EQ(ray->outcome, RayOutcome::kMaxRange);
        EXPECT_DOUBLE_EQ(d, options.max_range_m);
      }
      for (double t = 0.0; t < d - 1e-5; t += 2e-4) {
        const CellState s = bruteState(map, kCamera + t * unit);
        ASSERT_NE(s, CellState::kOccupied) << "passed an occupied cell at " << t;
        if (unknown_stops) {
          ASSERT_NE(s, CellState::kUnknown) << "passed an unknown cell at " << t;
        }
      }
    }
  }
  EXPECT_GT(occupied_hits, 100);
}

}  // namespace
}  // namespace semmap
