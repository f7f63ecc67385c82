#pragma once

// A table top seen straight down the world z axis by one camera, whose
// voxel beliefs are known: every pixel gets the distribution of the first
// region of the plane it falls in, else a confident "table". The object
// query tests (map_query_test, object_instances_test) build their scenes of
// mugs, strips and bridges on it.

#include <algorithm>
#include <array>
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/check.h"
#include "semmap/map/map_index.h"
#include "semmap/map/semantic_map.h"

namespace semmap::testing {

inline constexpr int kTableTopClasses = 3;  // background, table, mug
inline constexpr ClassId kTableTopTable = 1;
inline constexpr ClassId kTableTopMug = 2;
inline constexpr double kTableTopVoxelM = 0.02;
// Mid-voxel in z, so every point lands in one voxel layer.
inline constexpr double kTableTopPlaneZ = 1.01;

/// An axis-aligned region of the plane (world x, y, metres; voxel-aligned)
/// and the distribution the "classifier" gives its pixels.
struct TableTopRegion {
  const char* name;
  double x0, x1, y0, y1;
  std::array<float, kTableTopClasses> p;
  bool real_mug;
  Eigen::Vector3d centre() const { return {0.5 * (x0 + x1), 0.5 * (y0 + y1), kTableTopPlaneZ}; }
};

struct TableTopScene {
  SemanticMap map;
  std::optional<MapIndex> index;
};

/// One size_px × size_px frame (focal length size_px, so it sees a 1 m
/// square of the plane) fused into a map of kTableTopVoxelM voxels.
/// Regions are tested in order; the first that contains a pixel's point wins.
inline std::unique_ptr<TableTopScene> buildTableTopScene(const std::vector<TableTopRegion>& regions,
                                                         int size_px) {
  const int w = size_px, h = size_px;
  auto camera = PinholeCamera::create(w, h, size_px, size_px, 0.5 * size_px, 0.5 * size_px);
  SEMMAP_CHECK(camera.isOk()) << camera.status().toString();
  RgbdFrame frame;
  frame.name = "top";
  frame.camera = *camera;
  frame.depth_m = cv::Mat(h, w, CV_32F, cv::Scalar(static_cast<float>(kTableTopPlaneZ)));
  frame.color = cv::Mat(h, w, CV_8UC3, cv::Scalar(0, 0, 0));
  frame.T_W_C = Eigen::Isometry3d::Identity();
  ClassProbabilityImage p = ClassProbabilityImage::create(w, h, kTableTopClasses);
  p.prior.assign(kTableTopClasses, 1.0f / kTableTopClasses);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector3d x = frame.camera.backProject(u, v, kTableTopPlaneZ);
      std::array<float, kTableTopClasses> dist{0.05f, 0.90f, 0.05f};  // table
      for (const TableTopRegion& r : regions) {
        if (x.x() >= r.x0 && x.x() < r.x1 && x.y() >= r.y0 && x.y() < r.y1) {
          dist = r.p;
          break;
        }
      }
      std::copy(dist.begin(), dist.end(), p.pixel(u, v));
      p.setPrediction(u, v);
    }
  }
  auto classes = ClassTable::create({{0, "background", {0, 0, 0}},
                                     {kTableTopTable, "table", {200, 120, 50}},
                                     {kTableTopMug, "mug", {250, 50, 50}}});
  SEMMAP_CHECK(classes.isOk()) << classes.status().toString();
  MapOptions options;
  options.voxel_size_m = kTableTopVoxelM;
  auto map = SemanticMap::create(options, *classes);
  SEMMAP_CHECK(map.isOk()) << map.status().toString();
  auto scene = std::make_unique<TableTopScene>(TableTopScene{std::move(*map), std::nullopt});
  const Status s = scene->map.integrate(frame, p);
  SEMMAP_CHECK(s.isOk()) << s.toString();
  scene->index.emplace(MapIndex::build(scene->map));
  return scene;
}

}  // namespace semmap::testing
