// renderView (issue 7): "what would I see from here" from a pose and
// intrinsics alone, checked against exact synthetic depth at 320×240.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/map/map_view.h"
#include "semmap/synth/trajectory.h"
#include "testing/test_util.h"
#include "views_fixture.h"

namespace semmap {
namespace {

using testing::fusedRenderScene;

/// Fractions of the true-depth pixels (finite depth in (0, 10] m).
struct RenderStats {
  std::size_t true_pixels = 0;
  double coverage = 0.0;         ///< rendered at all
  double within_voxel = 0.0;     ///< rendered with |depth error| ≤ one voxel
  double label_agreement = 0.0;  ///< of the rendered ones, label = truth
  /// The errors beyond one voxel, split by where they are: within a
  /// projected voxel of a true depth discontinuity (silhouettes) or not
  /// (smooth surfaces, grazing ones included).
  double silhouette_errors = 0.0;
  double surface_errors = 0.0;
};

/// `held`, when given: only the pixels where it is not kIgnoreLabel count
/// (a back-projection of the true depth: the pixels whose surface the map
/// holds at all).
RenderStats compareRender(const RenderedView& view, const RgbdFrame& truth, double voxel_m,
                          const cv::Mat& held = cv::Mat()) {
  const cv::Mat& depth = truth.depth_m;
  std::size_t true_pixels = 0, covered = 0, within = 0, agree = 0, silhouette = 0, surface = 0;
  for (int y = 0; y < depth.rows; ++y) {
    for (int x = 0; x < depth.cols; ++x) {
      const float d = depth.at<float>(y, x);
      if (!(d > 0.0f) || d > 10.0f) continue;
      if (!held.empty() && held.at<std::uint16_t>(y, x) == kIgnoreLabel) continue;
      ++true_pixels;
      const float r = view.depth_m.at<float>(y, x);
      if (!(r > 0.0f)) continue;
      ++covered;
      agree += view.labels.at<std::uint16_t>(y, x) == truth.labels.at<std::uint16_t>(y, x) ? 1 : 0;
      if (std::abs(static_cast<double>(r) - d) <= voxel_m) {
        ++within;
        continue;
      }
      const int k = std::max(1, static_cast<int>(std::ceil(truth.camera.fx() * voxel_m / d)));
      bool edge = false;
      for (int yy = std::max(0, y - k); yy <= std::min(depth.rows - 1, y + k) && !edge; ++yy) {
        for (int xx = std::max(0, x - k); xx <= std::min(depth.cols - 1, x + k) && !edge; ++xx) {
          const float q = depth.at<float>(yy, xx);
          edge = !(q > 0.0f) || std::abs(q - d) > 3.0 * voxel_m;
        }
      }
      ++(edge ? silhouette : surface);
    }
  }
  RenderStats s;
  s.true_pixels = true_pixels;
  if (true_pixels == 0) return s;
  const double n = static_cast<double>(true_pixels);
  s.coverage = static_cast<double>(covered) / n;
  s.within_voxel = static_cast<double>(within) / n;
  s.label_agreement =
      covered == 0 ? 0.0 : static_cast<double>(agree) / static_cast<double>(covered);
  s.silhouette_errors = static_cast<double>(silhouette) / n;
  s.surface_errors = static_cast<double>(surface) / n;
  return s;
}

void print(const char* what, const RenderStats& s) {
  std::printf(
      "%s: coverage %.4f, within one voxel %.4f, errors at silhouettes %.4f / on surfaces %.4f, "
      "labels %.4f\n",
      what, s.coverage, s.within_voxel, s.silhouette_errors, s.surface_errors, s.label_agreement);
}

// Measured (320×240, 2 cm voxels, every third of the 24 fused poses):
// coverage 99.9–100 %, 97–98 % within one voxel; the rest is mostly
// silhouettes (≈ 1.9 %: a rim voxel's surfel still reaches past the true
// edge, or stops short of it). Before mean points and exact footprints:
// 77 % within one voxel (8.5 % silhouettes, 14 % surfaces).
TEST(RenderTest, FusedViewsCoverTrueDepthWithinOneVoxel) {
  const auto& scene = fusedRenderScene();
  const double voxel = scene.map.voxelSizeM();
  for (std::size_t i = 0; i < scene.frames.size(); i += 3) {
    const RgbdFrame& frame = scene.frames[i];
    auto view = renderView(*scene.index, frame.camera, *frame.T_W_C);
    ASSERT_OK(view.status());
    const RenderStats s = compareRender(*view, frame, voxel);
    char what[32];
    std::snprintf(what, sizeof(what), "fused pose %zu", i);
    print(what, s);
    ASSERT_GT(s.true_pixels, 50000u);
    EXPECT_GE(s.coverage, 0.95) << what;
    EXPECT_GE(s.within_voxel, 0.95) << what;
    EXPECT_LT(s.surface_errors, 0.01) << what;
    EXPECT_GE(s.label_agreement, 0.95) << what;
    EXPECT_EQ(view->pixels_covered,
              static_cast<std::size_t>(cv::countNonZero(view->depth_m > 0.0f)));
  }
}

// Poses between two fused ones, lower, looking at the table. 5 cm lower
// sees almost only observed surfaces; 30 cm lower sees under the table
// top, which the orbit never observed (83 % of its true-depth pixels are in
// the map): there the figures are of the pixels whose surface the map holds.
TEST(RenderTest, NovelViewsCoverTrueDepthWithinOneVoxel) {
  const auto& scene = fusedRenderScene();
  const Eigen::Vector3d target(0, 0, scene.sequence.scene.table.top_z_m);
  for (const double drop_m : {0.05, 0.3}) {
    const Eigen::Vector3d eye =
        0.5 * (scene.frames[2].T_W_C->translation() + scene.frames[3].T_W_C->translation()) -
        Eigen::Vector3d(0, 0, drop_m);
    auto pose = synth::lookAt(eye, target);
    ASSERT_OK(pose.status());
    auto truth = synth::renderFrame(scene.sequence.scene, scene.frames[0].camera, *pose,
                                    synth::SensorNoise::exact(), 1);
    ASSERT_OK(truth.status());
    auto view = renderView(*scene.index, truth->camera, *pose);
    ASSERT_OK(view.status());
    const RenderStats all = compareRender(*view, *truth, scene.map.voxelSizeM());
    auto held = backProject(*scene.index, truth->camera, *pose, truth->depth_m);
    ASSERT_OK(held.status());
    const RenderStats s = compareRender(*view, *truth, scene.map.voxelSizeM(), held->labels);
    char what[64];
    std::snprintf(what, sizeof(what), "novel view %.2f m lower, all", drop_m);
    print(what, all);
    std::snprintf(what, sizeof(what), "novel view %.2f m lower, held", drop_m);
    print(what, s);
    if (drop_m < 0.1) {
      EXPECT_GE(all.coverage, 0.95) << what;
      EXPECT_GE(all.within_voxel, 0.95) << what;
    }
    EXPECT_GE(s.coverage, 0.95) << what;
    EXPECT_GE(s.within_voxel, 0.95) << what;
    EXPECT_GE(s.label_agreement, 0.95) << what;
  }
}

// The surfels the renderer draws: noise-free points on the floor (z = 0)
// average onto it, and the fitted normals are vertical.
TEST(RenderTest, FloorSurfelsLieOnTheFloor) {
  const auto& scene = fusedRenderScene();
  const MapIndex& index = *scene.index;
  const float voxel = static_cast<float>(index.voxelSizeM());
  std::size_t floor = 0, on_plane = 0, vertical = 0;
  for (std::size_t i = 0; i < index.size(); ++i) {
    const VoxelSurfel& surfel = index.surfels()[i];
    const Eigen::Vector3f& c = index.voxels()[i].center_W;
    // Floor voxels away from the table legs and walls (room centre).
    if (std::abs(c.z()) > voxel || c.head<2>().norm() > 1.5f || c.head<2>().norm() < 0.9f) continue;
    ++floor;
    on_plane += std::abs(surfel.point_W.z()) <= voxel / 32.0f ? 1 : 0;
    vertical += std::abs(surfel.normal_W.z()) >= 0.99f ? 1 : 0;
  }
  ASSERT_GT(floor, 500u);
  EXPECT_GE(static_cast<double>(on_plane) / static_cast<double>(floor), 0.98);
  EXPECT_GE(static_cast<double>(vertical) / static_cast<double>(floor), 0.95);
}

TEST(RenderTest, ThreadsDoNotChangeTheImageAndBadOptionsAreRejected) {
  const auto& scene = fusedRenderScene();
  const RgbdFrame& frame = scene.frames[7];
  ViewRenderOptions one, two;
  two.threads = 2;
  auto a = renderView(*scene.index, frame.camera, *frame.T_W_C, one);
  auto b = renderView(*scene.index, frame.camera, *frame.T_W_C, two);
  ASSERT_OK(a.status());
  ASSERT_OK(b.status());
  EXPECT_EQ(cv::countNonZero(a->labels != b->labels), 0);
  EXPECT_EQ(cv::countNonZero(a->depth_m != b->depth_m), 0);
  EXPECT_EQ(cv::countNonZero(a->confidence != b->confidence), 0);
  ViewRenderOptions bad;
  bad.cube_scale = 0.1f;
  EXPECT_STATUS_CODE(renderView(*scene.index, frame.camera, *frame.T_W_C, bad).status(),
                     StatusCode::kInvalidArgument);
  ViewRenderOptions bad_tolerance;
  bad_tolerance.surfel_tolerance = -0.5f;
  EXPECT_STATUS_CODE(renderView(*scene.index, frame.camera, *frame.T_W_C, bad_tolerance).status(),
                     StatusCode::kInvalidArgument);
  Eigen::Isometry3d nan_pose = *frame.T_W_C;
  nan_pose.translation().y() = std::nan("");
  EXPECT_STATUS_CODE(renderView(*scene.index, frame.camera, nan_pose).status(),
                     StatusCode::kInvalidArgument);
  // Everything lies beyond a 0.1 m far plane: nothing drawn.
  ViewRenderOptions near;
  near.max_depth_m = 0.1f;
  auto empty = renderView(*scene.index, frame.camera, *frame.T_W_C, near);
  ASSERT_OK(empty.status());
  EXPECT_EQ(empty->pixels_covered, 0u);
  EXPECT_EQ(cv::countNonZero(empty->labels != kIgnoreLabel), 0);
}

}  // namespace
}  // namespace semmap
