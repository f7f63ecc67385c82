#include "semmap/synth/trajectory.h"

#include <gtest/gtest.h>

#include "semmap/camera/pose.h"
#include "semmap/synth/render.h"
#include "testing/test_util.h"

namespace semmap::synth {
namespace {

class SynthTrajectoryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto scene = generateScene({}, 2);
    ASSERT_OK(scene.status());
    scene_ = *scene;
    target_ = Eigen::Vector3d(0.0, 0.0, scene_.table.top_z_m);
  }
  Scene scene_;
  Eigen::Vector3d target_;
};

TEST_F(SynthTrajectoryTest, DefaultOptionsAreValid) {
  EXPECT_OK(TrajectoryOptions{}.validate());
  TrajectoryOptions bad;
  bad.num_frames = 0;
  EXPECT_STATUS_CODE(bad.validate(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(parseTrajectoryKind("handheld").isOk());
  EXPECT_STATUS_CODE(parseTrajectoryKind("spiral").status(), StatusCode::kInvalidArgument);
}

TEST_F(SynthTrajectoryTest, LookAtUsesCameraConventions) {
  auto T = lookAt(Eigen::Vector3d(2, 0, 1), Eigen::Vector3d(0, 0, 1));
  ASSERT_OK(T.status());
  // Camera z forward towards the target, x right, y down (world z up).
  EXPECT_TRUE(T->linear().col(2).isApprox(Eigen::Vector3d(-1, 0, 0)));
  EXPECT_TRUE(T->linear().col(1).isApprox(Eigen::Vector3d(0, 0, -1)));
  EXPECT_TRUE(T->linear().col(0).isApprox(Eigen::Vector3d(0, 1, 0)));
  EXPECT_NEAR(T->linear().determinant(), 1.0, 1e-12);
  EXPECT_FALSE(lookAt(Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(0, 0, 1)).isOk());
  EXPECT_FALSE(lookAt(Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(1, 1, 1)).isOk());
}

TEST_F(SynthTrajectoryTest, OrbitCirclesTheTargetLookingAtIt) {
  TrajectoryOptions options;
  options.num_frames = 24;
  auto poses = makeTrajectory(scene_, options, 0);
  ASSERT_OK(poses.status());
  ASSERT_EQ(poses->size(), 24u);
  const PinholeCamera camera = *kinectCamera();
  for (const auto& T : *poses) {
    const Eigen::Vector3d eye = T.translation();
    EXPECT_NEAR((eye - target_).head<2>().norm(), options.radius_m, 1e-9);
    EXPECT_NEAR(eye.z() - target_.z(), options.height_above_target_m, 1e-9);
    const auto px = camera.project(T.inverse() * target_);
    ASSERT_TRUE(px.has_value());
    EXPECT_NEAR(px->x(), camera.cx(), 1e-6);
    EXPECT_NEAR(px->y(), camera.cy(), 1e-6);
  }
  // 360° in 24 frames: 15° apart, the last one short of the first.
  EXPECT_NEAR(rotationDistanceRad((*poses)[0], (*poses)[1]), 15.0 * M_PI / 180.0, 1e-9);
  EXPECT_GT(translationDistanceM((*poses)[0], (*poses)[23]), 0.3);
}

TEST_F(SynthTrajectoryTest, ApproachGetsCloser) {
  TrajectoryOptions options;
  options.kind = TrajectoryKind::kApproach;
  options.num_frames = 10;
  auto poses = makeTrajectory(scene_, options, 0);
  ASSERT_OK(poses.status());
  double last = 1e9;
  for (const auto& T : *poses) {
    const double d = (T.translation() - target_).norm();
    EXPECT_LT(d, last);
    last = d;
  }
  EXPECT_NEAR(((*poses)[0].translation() - target_).head<2>().norm(), options.start_radius_m, 1e-9);
  EXPECT_NEAR((poses->back().translation() - target_).head<2>().norm(), options.end_radius_m, 1e-9);
}

TEST_F(SynthTrajectoryTest, HandheldWobblesAroundTheOrbitWithinBounds) {
  TrajectoryOptions orbit;
  orbit.num_frames = 60;
  TrajectoryOptions hand = orbit;
  hand.kind = TrajectoryKind::kHandheld;
  auto a = makeTrajectory(scene_, orbit, 5);
  auto b = makeTrajectory(scene_, hand, 5);
  auto b2 = makeTrajectory(scene_, hand, 5);
  auto c = makeTrajectory(scene_, hand, 6);
  ASSERT_OK(a.status());
  ASSERT_OK(b.status());
  ASSERT_OK(c.status());
  double max_dev = 0.0, max_rot = 0.0, seed_diff = 0.0;
  for (std::size_t i = 0; i < a->size(); ++i) {
    EXPECT_TRUE((*b)[i].isApprox((*b2)[i]));
    max_dev = std::max(max_dev, translationDistanceM((*a)[i], (*b)[i]));
    max_rot = std::max(max_rot, rotationDistanceRad((*a)[i], (*b)[i]));
    seed_diff = std::max(seed_diff, translationDistanceM((*b)[i], (*c)[i]));
  }
  EXPECT_GT(max_dev, 0.2 * hand.jitter_position_m);
  EXPECT_LE(max_dev, std::sqrt(2.0) * hand.jitter_position_m + 1e-9);
  EXPECT_GT(max_rot, 0.0);
  EXPECT_LT(max_rot, 0.2);  // jitter plus the look-at wobble, well under 12°
  EXPECT_GT(seed_diff, 1e-3);
}

TEST_F(SynthTrajectoryTest, RejectsPosesOutsideTheRoom) {
  TrajectoryOptions options;
  options.radius_m = 10.0;
  EXPECT_STATUS_CODE(makeTrajectory(scene_, options, 0).status(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap::synth
