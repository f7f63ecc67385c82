// Instances, not blobs (issue 22): a table top seen from above whose voxel
// beliefs are known, with two mugs that touch (equal belief, no valley), a
// mug whose label is smeared weakly onto the table it stands on, and two
// mugs joined by a doubtful bridge. The plain query returns blobs; the
// belief-valley split and the geometric split return each mug, within one
// voxel of its true centre.
#include <algorithm>
#include <array>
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

namespace semmap {
namespace {

constexpr int kClasses = testing::kTableTopClasses;
constexpr ClassId kMug = testing::kTableTopMug;
constexpr double kVoxelM = testing::kTableTopVoxelM;

using Region = testing::TableTopRegion;

constexpr std::array<float, kClasses> kStrong{0.02f, 0.03f, 0.95f};
constexpr std::array<float, kClasses> kWeak{0.05f, 0.40f, 0.55f};

const std::vector<Region>& regions() {
  static const std::vector<Region> r = {
      // Two touching mugs of equal belief: one 0.2 m blob.
      {"mug E", -0.30, -0.20, 0.10, 0.20, kStrong, true},
      {"mug F", -0.20, -0.10, 0.10, 0.20, kStrong, true},
      // A mug with its label smeared weakly onto the table beside it.
      {"mug G", 0.10, 0.20, 0.10, 0.20, kStrong, true},
      {"smear beside G", 0.20, 0.36, 0.06, 0.24, kWeak, false},
      // Two mugs joined by a doubtful bridge.
      {"mug H", -0.30, -0.20, -0.20, -0.10, kStrong, true},
      {"bridge H-I", -0.20, -0.14, -0.20, -0.10, kWeak, false},
      {"mug I", -0.14, -0.04, -0.20, -0.10, kStrong, true},
  };
  return r;
}

using Scene = testing::TableTopScene;

const Scene& scene() {
  static const std::unique_ptr<Scene> s = testing::buildTableTopScene(regions(), 240);
  return *s;
}

/// Names of the real mugs each object lies within one voxel of (on every
/// axis), "-" for an object near none.
std::vector<std::string> matched(const std::vector<MapObject>& objects) {
  std::vector<std::string> out;
  for (const MapObject& o : objects) {
    std::string name = "-";
    for (const Region& r : regions()) {
      if (r.real_mug && (o.centroid_W - r.centre()).cwiseAbs().maxCoeff() <= kVoxelM) name = r.name;
    }
    out.push_back(name);
  }
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<std::string> kAllMugs = {"mug E", "mug F", "mug G", "mug H", "mug I"};

TEST(ObjectInstances, ThePlainQueryReturnsBlobs) {
  auto objects = findObjects(*scene().index, kMug);
  ASSERT_TRUE(objects.isOk()) << objects.status();
  EXPECT_EQ(objects->size(), 3u) << "E+F, G with its smear, H+bridge+I";
  EXPECT_EQ(matched(*objects), (std::vector<std::string>{"-", "-", "-"}));
}

TEST(ObjectInstances, ValleyAndExtentSplitsFindEachMug) {
  ObjectQueryOptions o;
  o.split_valley = 1.5f;    // strong ≈ logit 3+, weak ≈ logit 0.2-1
  o.split_extent_m = 0.15;  // a mug is 0.10-0.12 m; two are 0.2 m
  auto objects = findObjects(*scene().index, kMug, o);
  ASSERT_TRUE(objects.isOk()) << objects.status();
  EXPECT_EQ(matched(*objects), kAllMugs);

  // Each split alone handles its own case.
  ObjectQueryOptions valley_only;
  valley_only.split_valley = 1.5f;
  objects = findObjects(*scene().index, kMug, valley_only);
  ASSERT_TRUE(objects.isOk());
  const std::vector<std::string> v = matched(*objects);
  EXPECT_EQ(std::count(v.begin(), v.end(), "mug G"), 1) << "G without its smear";
  EXPECT_EQ(std::count(v.begin(), v.end(), "mug H"), 1);
  EXPECT_EQ(std::count(v.begin(), v.end(), "mug I"), 1);
  EXPECT_EQ(std::count(v.begin(), v.end(), "mug E"), 0) << "touching mugs of equal belief";

  ObjectQueryOptions extent_only;
  extent_only.split_extent_m = 0.15;
  objects = findObjects(*scene().index, kMug, extent_only);
  ASSERT_TRUE(objects.isOk());
  const std::vector<std::string> e = matched(*objects);
  EXPECT_EQ(std::count(e.begin(), e.end(), "mug E"), 1);
  EXPECT_EQ(std::count(e.begin(), e.end(), "mug F"), 1);
}

TEST(ObjectInstances, OptionsAreValidated) {
  ObjectQueryOptions o;
  o.split_valley = -1.0f;
  EXPECT_FALSE(o.validate().isOk());
  o.split_valley = 0.0f;
  o.split_extent_m = -0.1;
  EXPECT_FALSE(o.validate().isOk());
}

}  // namespace
}  // namespace semmap
