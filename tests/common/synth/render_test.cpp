#include "semmap/synth/render.h"

#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "semmap/synth/trajectory.h"
#include "synth_test_util.h"
#include "testing/test_util.h"

namespace semmap::synth {
namespace {

constexpr int kW = 160, kH = 120;

PinholeCamera smallCamera() {
  return *kinectCamera(kW, kH);
}

bool sameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.size == b.size && a.type() == b.type() &&
         std::equal(a.datastart, a.dataend, b.datastart);
}

// A bare room with uniform grey walls far from the table, for the sensor
// statistics: the camera faces the +x wall at a known distance.
Scene wallScene() {
  SceneOptions options;
  options.num_objects = 0;
  Scene scene = *generateScene(options, 1);
  scene.room.half_extent_m = {5.0, 5.0};
  scene.room.height_m = 3.0;
  Material grey;
  grey.albedo_a = grey.albedo_b = {0.5f, 0.5f, 0.5f};
  scene.room.walls = scene.room.floor = scene.room.ceiling = grey;
  return scene;
}

Eigen::Isometry3d facingWall(const Scene& scene, double distance_m, double yaw_deg = 0.0) {
  const Eigen::Vector3d eye(scene.room.half_extent_m.x() - distance_m, 0.0, 1.5);
  const double a = yaw_deg * M_PI / 180.0;
  return *lookAt(eye, eye + Eigen::Vector3d(std::cos(a), std::sin(a), 0.0));
}

// Central patch statistics of depth − expected.
struct PatchStats {
  int valid = 0, total = 0;
  double mean = 0.0, std = 0.0;
};
PatchStats patchStats(const cv::Mat& depth, double expected_m) {
  PatchStats s;
  double sum = 0.0, sum2 = 0.0;
  for (int v = 40; v <= 80; ++v)
    for (int u = 50; u <= 110; ++u) {
      ++s.total;
      const float d = depth.at<float>(v, u);
      if (!isValidDepth(d)) continue;
      ++s.valid;
      sum += d - expected_m;
      sum2 += (d - expected_m) * (d - expected_m);
    }
  if (s.valid > 1) {
    s.mean = sum / s.valid;
    s.std = std::sqrt(std::max(0.0, sum2 / s.valid - s.mean * s.mean));
  }
  return s;
}

SensorNoise noiseOnly() {
  SensorNoise n = SensorNoise::exact();
  n.depth_noise = true;
  n.sigma_const_m = SensorNoise::kDefaultSigmaConstM;
  n.sigma_quad_per_m = SensorNoise::kDefaultSigmaQuadPerM;
  return n;
}

TEST(SynthRenderTest, DefaultOptionsAreValid) {
  EXPECT_OK(SensorNoise{}.validate());
  EXPECT_OK(SensorNoise::exact().validate());
  EXPECT_OK(RenderOptions{}.validate());
  SensorNoise bad;
  bad.max_range_m = 0.1;
  EXPECT_STATUS_CODE(bad.validate(), StatusCode::kInvalidArgument);
  bad = {};
  bad.edge_dropout_prob = 1.5;
  EXPECT_STATUS_CODE(bad.validate(), StatusCode::kInvalidArgument);
}

TEST(SynthRenderTest, KinectCameraScales) {
  auto full = kinectCamera();
  ASSERT_OK(full.status());
  EXPECT_EQ(full->width(), 640);
  EXPECT_DOUBLE_EQ(full->fx(), 525.0);
  EXPECT_DOUBLE_EQ(full->cx(), 319.5);
  auto small = kinectCamera(160, 120);
  ASSERT_OK(small.status());
  EXPECT_DOUBLE_EQ(small->fx(), 131.25);
  EXPECT_DOUBLE_EQ(small->cx(), 79.5);
  EXPECT_FALSE(kinectCamera(0, 10).isOk());
}

TEST(SynthRenderTest, RejectsBadPose) {
  const Scene scene = wallScene();
  Eigen::Isometry3d T = facingWall(scene, 1.0);
  T.linear() *= 2.0;
  EXPECT_STATUS_CODE(renderFrame(scene, smallCamera(), T, SensorNoise::exact(), 0).status(),
                     StatusCode::kInvalidArgument);
  T = facingWall(scene, 1.0);
  T.translation().x() = 7.0;  // beyond the 5 m wall
  EXPECT_STATUS_CODE(renderFrame(scene, smallCamera(), T, SensorNoise::exact(), 0).status(),
                     StatusCode::kInvalidArgument);
  T.translation().x() = NAN;
  EXPECT_STATUS_CODE(renderFrame(scene, smallCamera(), T, SensorNoise::exact(), 0).status(),
                     StatusCode::kInvalidArgument);
}

class SynthSceneRenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto scene = generateScene({}, 21);
    ASSERT_OK(scene.status());
    scene_ = *scene;
    TrajectoryOptions t;
    t.num_frames = 12;
    auto poses = makeTrajectory(scene_, t, 21);
    ASSERT_OK(poses.status());
    poses_ = *poses;
  }
  Scene scene_;
  std::vector<Eigen::Isometry3d> poses_;
};

TEST_F(SynthSceneRenderTest, DeterministicBySeedAndThreadCount) {
  RenderOptions one, two;
  one.num_threads = 1;
  two.num_threads = 2;
  auto a = renderFrame(scene_, smallCamera(), poses_[3], SensorNoise{}, 5, one);
  auto b = renderFrame(scene_, smallCamera(), poses_[3], SensorNoise{}, 5, two);
  auto c = renderFrame(scene_, smallCamera(), poses_[3], SensorNoise{}, 6, two);
  ASSERT_OK(a.status());
  ASSERT_OK(b.status());
  ASSERT_OK(c.status());
  EXPECT_OK(a->validate());
  EXPECT_TRUE(sameImage(a->color, b->color));
  EXPECT_TRUE(sameImage(a->depth_m, b->depth_m));
  EXPECT_TRUE(sameImage(a->labels, b->labels));
  EXPECT_TRUE(sameImage(a->instances, b->instances));
  EXPECT_FALSE(sameImage(a->depth_m, c->depth_m));  // other noise seed
  EXPECT_FALSE(sameImage(a->color, c->color));
  EXPECT_TRUE(a->T_W_C->isApprox(poses_[3]));
}

TEST_F(SynthSceneRenderTest, LabelsAgreeWithGeometry) {
  // Every back-projected pixel of a noise-free render lies on the surface of
  // the object its instance label names (or on the room/table for
  // background), by the independent signed distance functions.
  constexpr double kTolM = 1e-4;
  const PinholeCamera camera = smallCamera();
  int object_pixels = 0;
  std::map<int, int> per_instance;
  for (const auto& T_W_C : poses_) {
    auto frame = renderFrame(scene_, camera, T_W_C, SensorNoise::exact(), 0);
    ASSERT_OK(frame.status());
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) {
        const float d = frame->depth_m.at<float>(v, u);
        const ClassId label = frame->labels.at<std::uint16_t>(v, u);
        const int instance = frame->instances.at<std::uint16_t>(v, u);
        ASSERT_TRUE(isValidDepth(d)) << "every ray hits the closed room";
        const Eigen::Vector3d p_W = T_W_C * camera.backProject(u, v, d);
        if (instance == 0) {
          ASSERT_EQ(label, kBackgroundClass);
          ASSERT_LT(testing::backgroundDistance(scene_, p_W), kTolM) << u << "," << v;
          continue;
        }
        const SceneObject* object = scene_.findObject(instance);
        ASSERT_NE(object, nullptr);
        ASSERT_EQ(label, object->class_id);
        const Eigen::Vector3d p_O = object->T_W_O().inverse() * p_W;
        ASSERT_LT(std::abs(testing::sdfShape(object->shape, p_O)), kTolM)
            << shapeName(object->shape.kind) << " pixel " << u << "," << v;
        ++object_pixels;
        ++per_instance[instance];
      }
  }
  EXPECT_GT(object_pixels, 2000);
  EXPECT_EQ(per_instance.size(), scene_.objects.size());
}

TEST_F(SynthSceneRenderTest, ObjectListMatchesRenderedLabels) {
  const PinholeCamera camera = smallCamera();
  std::map<int, std::pair<Eigen::Vector3d, int>> sums;
  for (const auto& T_W_C : poses_) {
    auto frame = renderFrame(scene_, camera, T_W_C, SensorNoise::exact(), 0);
    ASSERT_OK(frame.status());
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) {
        const int instance = frame->instances.at<std::uint16_t>(v, u);
        if (instance == 0) continue;
        const Eigen::Vector3d p_W =
            T_W_C * camera.backProject(u, v, frame->depth_m.at<float>(v, u));
        auto [it, inserted] = sums.try_emplace(instance, Eigen::Vector3d::Zero(), 0);
        auto& s = it->second;
        s.first += p_W;
        ++s.second;
      }
  }
  const auto truth = groundTruthObjects(scene_);
  ASSERT_EQ(truth.size(), scene_.objects.size());
  for (const auto& g : truth) {
    ASSERT_TRUE(sums.count(g.instance_id)) << "object " << g.instance_id << " never visible";
    const auto& [sum, n] = sums[g.instance_id];
    EXPECT_GT(n, 20);
    const Eigen::Vector3d centroid = sum / n;
    Eigen::AlignedBox3d grown = g.box_W;
    grown.min().array() -= 1e-3;
    grown.max().array() += 1e-3;
    EXPECT_TRUE(grown.contains(centroid)) << g.class_name;
    const double extent = g.box_W.sizes().maxCoeff();
    EXPECT_LT((centroid - g.centroid_W).norm(), 0.5 * extent) << g.class_name;
    EXPECT_LT((centroid - g.centroid_W).head<2>().norm(), 0.25 * extent) << g.class_name;
  }
}

TEST_F(SynthSceneRenderTest, InvalidDepthGetsIgnoreLabelUnlessKept) {
  auto exact = renderFrame(scene_, smallCamera(), poses_[0], SensorNoise::exact(), 0);
  auto noisy = renderFrame(scene_, smallCamera(), poses_[0], SensorNoise{}, 3);
  SensorNoise keep;
  keep.invalid_labels = InvalidDepthLabels::kKeep;
  auto kept = renderFrame(scene_, smallCamera(), poses_[0], keep, 3);
  ASSERT_OK(exact.status());
  ASSERT_OK(noisy.status());
  ASSERT_OK(kept.status());
  int invalid = 0;
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const bool valid = isValidDepth(noisy->depth_m.at<float>(v, u));
      const auto truth = exact->labels.at<std::uint16_t>(v, u);
      EXPECT_EQ(kept->labels.at<std::uint16_t>(v, u), truth);
      EXPECT_EQ(kept->depth_m.at<float>(v, u), noisy->depth_m.at<float>(v, u));
      if (valid) {
        EXPECT_EQ(noisy->labels.at<std::uint16_t>(v, u), truth);
        EXPECT_EQ(noisy->instances.at<std::uint16_t>(v, u),
                  exact->instances.at<std::uint16_t>(v, u));
      } else {
        ++invalid;
        EXPECT_EQ(noisy->labels.at<std::uint16_t>(v, u), kIgnoreLabel);
        EXPECT_EQ(noisy->instances.at<std::uint16_t>(v, u), 0);
      }
    }
  EXPECT_GT(invalid, 0);
}

TEST_F(SynthSceneRenderTest, EdgeDropoutHitsTheFarSideOfDiscontinuities) {
  SensorNoise edges = SensorNoise::exact();
  edges.edge_dropout = true;
  int candidates = 0, dropped_candidates = 0, dropped_others = 0;
  for (std::size_t f = 0; f < poses_.size(); f += 3) {
    auto exact = renderFrame(scene_, smallCamera(), poses_[f], SensorNoise::exact(), 0);
    auto noisy = renderFrame(scene_, smallCamera(), poses_[f], edges, 17 + f);
    ASSERT_OK(exact.status());
    ASSERT_OK(noisy.status());
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) {
        const float z = exact->depth_m.at<float>(v, u);
        bool behind = false;
        for (auto [du, dv] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= kW || vv >= kH) continue;
          behind |= exact->depth_m.at<float>(vv, uu) < z - edges.edge_jump_fraction * z;
        }
        const bool dropped = !isValidDepth(noisy->depth_m.at<float>(v, u));
        if (behind) {
          ++candidates;
          dropped_candidates += dropped;
        } else {
          dropped_others += dropped;
        }
      }
  }
  ASSERT_GT(candidates, 200);
  EXPECT_EQ(dropped_others, 0);
  EXPECT_NEAR(static_cast<double>(dropped_candidates) / candidates, edges.edge_dropout_prob, 0.08);
}

TEST(SynthNoiseTest, DepthNoiseStdFollowsTheQuadraticModel) {
  const Scene scene = wallScene();
  const SensorNoise noise = noiseOnly();
  for (double z : {0.8, 1.5, 2.5, 3.5}) {
    auto frame = renderFrame(scene, smallCamera(), facingWall(scene, z), noise, 99);
    ASSERT_OK(frame.status());
    const PatchStats s = patchStats(frame->depth_m, z);
    ASSERT_EQ(s.valid, s.total) << "no dropout configured";
    const double sigma = noise.depthSigmaM(z);
    EXPECT_NEAR(s.std / sigma, 1.0, 0.08) << "z = " << z << " std " << s.std << " sigma " << sigma;
    EXPECT_LT(std::abs(s.mean), 4.0 * sigma / std::sqrt(s.valid)) << "z = " << z;
  }
}

TEST(SynthNoiseTest, NoiseFreeDepthIsExact) {
  const Scene scene = wallScene();
  auto frame = renderFrame(scene, smallCamera(), facingWall(scene, 2.0), SensorNoise::exact(), 1);
  ASSERT_OK(frame.status());
  const PatchStats s = patchStats(frame->depth_m, 2.0);
  EXPECT_EQ(s.valid, s.total);
  EXPECT_LT(std::abs(s.mean), 1e-6);
  EXPECT_LT(s.std, 1e-6);
}

TEST(SynthNoiseTest, DisparityQuantisationSnapsToTheGrid) {
  const Scene scene = wallScene();
  SensorNoise noise = noiseOnly();
  noise.quantisation = DepthQuantisation::kDisparity;
  const double fb = noise.focal_baseline_px_m * noise.disparity_subpixel;
  for (double z : {1.0, 2.7}) {
    auto frame = renderFrame(scene, smallCamera(), facingWall(scene, z), noise, 4);
    ASSERT_OK(frame.status());
    std::map<float, int> distinct;
    for (int v = 40; v <= 80; ++v)
      for (int u = 50; u <= 110; ++u) {
        const float d = frame->depth_m.at<float>(v, u);
        const double k = fb / d;
        EXPECT_NEAR(k, std::round(k), 1e-3);
        ++distinct[d];
      }
    // Noise spans a few steps, quantisation keeps only a handful of values.
    EXPECT_GT(distinct.size(), 1u);
    EXPECT_LT(distinct.size(), 20u);
  }
  noise.depth_noise = false;
  noise.quantisation = DepthQuantisation::kMillimetre;
  auto frame = renderFrame(scene, smallCamera(), facingWall(scene, 1.2346), noise, 4);
  ASSERT_OK(frame.status());
  EXPECT_NEAR(frame->depth_m.at<float>(60, 80), 1.235f, 1e-6);
}

TEST(SynthNoiseTest, RangeDarkAndGrazingDropouts) {
  Scene scene = wallScene();
  SensorNoise noise = SensorNoise::exact();
  noise.max_range_m = 4.5;
  auto far = renderFrame(scene, smallCamera(), facingWall(scene, 4.8), noise, 1);
  ASSERT_OK(far.status());
  EXPECT_EQ(patchStats(far->depth_m, 4.8).valid, 0);
  EXPECT_EQ(far->labels.at<std::uint16_t>(60, 80), kIgnoreLabel);

  noise = SensorNoise::exact();
  noise.dark_dropout = true;
  scene.room.walls.albedo_a = scene.room.walls.albedo_b = {0.02f, 0.02f, 0.02f};
  auto dark = renderFrame(scene, smallCamera(), facingWall(scene, 1.5), noise, 2);
  ASSERT_OK(dark.status());
  const PatchStats ds = patchStats(dark->depth_m, 1.5);
  EXPECT_NEAR(1.0 - static_cast<double>(ds.valid) / ds.total, noise.dark_dropout_prob, 0.03);

  scene = wallScene();
  noise = SensorNoise::exact();
  noise.grazing_dropout = true;
  // Central pixels see the wall at ≈ yaw from its normal.
  auto steep = renderFrame(scene, smallCamera(), facingWall(scene, 0.3, 84.0), noise, 3);
  auto oblique = renderFrame(scene, smallCamera(), facingWall(scene, 0.3, 60.0), noise, 3);
  ASSERT_OK(steep.status());
  ASSERT_OK(oblique.status());
  for (int v = 55; v <= 65; ++v)
    for (int u = 75; u <= 85; ++u) {
      EXPECT_FALSE(isValidDepth(steep->depth_m.at<float>(v, u))) << u << "," << v;
      EXPECT_TRUE(isValidDepth(oblique->depth_m.at<float>(v, u))) << u << "," << v;
    }
}

TEST(SynthMoveTest, MovedObjectReallyMoved) {
  auto generated = generateScene({}, 13);
  ASSERT_OK(generated.status());
  Scene scene = *generated;
  const int id = scene.objects[0].instance_id;
  while (scene.objects.size() > 1)
    scene = *withObjectRemoved(scene, scene.objects.back().instance_id);
  // At the table centre, so the move stays in view.
  scene = *withObjectMoved(scene, id, Eigen::Vector3d(0.0, 0.0, scene.table.top_z_m));
  const Eigen::Vector3d delta(0.12, -0.08, 0.0);
  auto moved = withObjectMoved(scene, id, scene.objects[0].position_W + delta);
  ASSERT_OK(moved.status());
  // Looking down at the table from above, slightly off vertical.
  const Eigen::Vector3d target(0.0, 0.0, scene.table.top_z_m);
  const Eigen::Isometry3d T_W_C = *lookAt(target + Eigen::Vector3d(0.05, 0.0, 1.0), target);
  const PinholeCamera camera = smallCamera();
  auto centroidOf = [&](const Scene& s, Eigen::Vector3d& c, int& n) {
    auto frame = renderFrame(s, camera, T_W_C, SensorNoise::exact(), 0);
    ASSERT_OK(frame.status());
    c.setZero();
    n = 0;
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) {
        if (frame->instances.at<std::uint16_t>(v, u) != id) continue;
        c += T_W_C * camera.backProject(u, v, frame->depth_m.at<float>(v, u));
        ++n;
      }
    if (n) c /= n;
  };
  Eigen::Vector3d before, after;
  int n_before = 0, n_after = 0;
  centroidOf(scene, before, n_before);
  centroidOf(*moved, after, n_after);
  ASSERT_GT(n_before, 30);
  ASSERT_GT(n_after, 30);
  EXPECT_LT((after - before - delta).norm(), 0.015)
      << "before " << before.transpose() << " after " << after.transpose();
}

}  // namespace
}  // namespace semmap::synth
