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

namespace semmap {
namespace {

constexpr int kClasses = 3;
constexpr ClassId kMug = 2;
constexpr double kVoxelM = 0.02;
constexpr double kPlaneZ = 1.01;

struct Region {
  const char* name;
  double x0, x1, y0, y1;
  std::array<float, kClasses> p;
  bool real_mug;
  Eigen::Vector3d centre() const { return {0.5 * (x0 + x1), 0.5 * (y0 + y1), kPlaneZ}; }
};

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

struct Scene {
  SemanticMap map;
  std::optional<MapIndex> index;
};

std::unique_ptr<Scene> buildScene() {
  const int w = 240, h = 240;
  auto camera = PinholeCamera::create(w, h, 240.0, 240.0, 120.0, 120.0);
  SEMMAP_CHECK(camera.isOk()) << camera.status().toString();
  RgbdFrame frame;
  frame.name = "top";
  frame.camera = *camera;
  frame.depth_m = cv::Mat(h, w, CV_32F, cv::Scalar(static_cast<float>(kPlaneZ)));
  frame.color = cv::Mat(h, w, CV_8UC3, cv::Scalar(0, 0, 0));
  frame.T_W_C = Eigen::Isometry3d::Identity();
  ClassProbabilityImage p = ClassProbabilityImage::create(w, h, kClasses);
  p.prior.assign(kClasses, 1.0f / kClasses);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector3d x = frame.camera.backProject(u, v, kPlaneZ);
      std::array<float, kClasses> dist{0.05f, 0.90f, 0.05f};  // table
      for (const Region& r : regions()) {
        if (x.x() >= r.x0 && x.x() < r.x1 && x.y() >= r.y0 && x.y() < r.y1) {
          dist = r.p;
          break;
        }
      }
      std::copy(dist.begin(), dist.end(), p.pixel(u, v));
      p.setPrediction(u, v);
    }
  }
  auto classes = ClassTable::create(
      {{0, "background", {0, 0, 0}}, {1, "table", {200, 120, 50}}, {kMug, "mug", {250, 50, 50}}});
  SEMMAP_CHECK(classes.isOk()) << classes.status().toString();
  MapOptions options;
  options.voxel_size_m = kVoxelM;
  auto map = SemanticMap::create(options, *classes);
  SEMMAP_CHECK(map.isOk()) << map.status().toString();
  auto scene = std::make_unique<Scene>(Scene{std::move(*map), std::nullopt});
  const Status s = scene->map.integrate(frame, p);
  SEMMAP_CHECK(s.isOk()) << s.toString();
  scene->index.emplace(MapIndex::build(scene->map));
  return scene;
}

const Scene& scene() {
  static const std::unique_ptr<Scene> s = buildScene();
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
