// Map variants and pose noise of the 3D evaluation (semmap eval3d
// --variants, --noise-seed).
#include "semmap/eval/fusion_variant.h"

#include <cmath>

#include <gtest/gtest.h>

#include "semmap/eval/pose_noise.h"

namespace semmap {
namespace {

TEST(FusionVariant, RuleAndModelTakeTheMapDefaultsForTheRest) {
  auto v = parseFusionVariant("thesis:independent");
  ASSERT_TRUE(v.isOk()) << v.status().toString();
  EXPECT_EQ(v->name, "thesis:independent");
  EXPECT_EQ(v->rule, UpdateRule::kThesis);
  EXPECT_EQ(v->model, ObservationMode::kIndependent);
  EXPECT_EQ(v->evidence_cap, MapOptions::kDefaultEvidenceCap);
  EXPECT_EQ(v->voxel_prior, MapOptions{}.voxel_prior);
  EXPECT_TRUE(v->pose_noise.none());
}

TEST(FusionVariant, PoseNoiseIsMillimetresAndDegrees) {
  auto v = parseFusionVariant("proper:average:5:1.5");
  ASSERT_TRUE(v.isOk()) << v.status().toString();
  EXPECT_DOUBLE_EQ(v->pose_noise.sigma_m, 0.005);
  EXPECT_DOUBLE_EQ(v->pose_noise.sigma_deg, 1.5);
  EXPECT_TRUE(v->pose_noise.validate().isOk());
}

TEST(FusionVariant, CapAndPriorStandAnywhere) {
  auto v = parseFusionVariant("cap=0:proper:prior=uniform:average");
  ASSERT_TRUE(v.isOk()) << v.status().toString();
  EXPECT_EQ(v->evidence_cap, 0);
  EXPECT_EQ(v->voxel_prior, VoxelPrior::kUniform);
  EXPECT_EQ(v->model, ObservationMode::kPerFrameAverage);
}

TEST(FusionVariant, BadTextIsAnInvalidArgumentNamingTheOption) {
  for (const char* text : {"proper", "proper:average:5", "nope:average", "proper:nope",
                           "proper:average:x:1", "proper:average:-1:0", "proper:average:0:91",
                           "proper:average:prior=bayes", "proper:average:cap=lots"}) {
    auto v = parseFusionVariant(text);
    ASSERT_FALSE(v.isOk()) << text;
    EXPECT_EQ(v.status().code(), StatusCode::kInvalidArgument) << text;
    EXPECT_NE(v.status().message().find("--variants"), std::string::npos)
        << text << ": " << v.status().message();
  }
}

TEST(FusionVariant, ListIsTrimmedAndKeepsItsOrder) {
  auto list = parseFusionVariants(" proper:average , thesis:independent:2:0.5");
  ASSERT_TRUE(list.isOk()) << list.status().toString();
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].name, "proper:average");
  EXPECT_EQ((*list)[1].rule, UpdateRule::kThesis);
  EXPECT_DOUBLE_EQ((*list)[1].pose_noise.sigma_m, 0.002);
  EXPECT_FALSE(parseFusionVariants("proper:average,").isOk());
}

TEST(FusionVariant, AppliesOnlyItsFusionSettings) {
  MapOptions base;
  base.voxel_size_m = 0.07;
  base.max_range_m = 2.5f;
  base.free_space = true;
  auto v = parseFusionVariant("thesis:independent:cap=3:prior=uniform");
  ASSERT_TRUE(v.isOk());
  const MapOptions mo = v->applyTo(base);
  EXPECT_EQ(mo.update_rule, UpdateRule::kThesis);
  EXPECT_EQ(mo.observation_mode, ObservationMode::kIndependent);
  EXPECT_EQ(mo.evidence_cap, 3);
  EXPECT_EQ(mo.voxel_prior, VoxelPrior::kUniform);
  EXPECT_DOUBLE_EQ(mo.voxel_size_m, 0.07);
  EXPECT_FLOAT_EQ(mo.max_range_m, 2.5f);
  EXPECT_TRUE(mo.free_space);
}

Eigen::Isometry3d somePose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.5, -1.0, 1.2);
  return T;
}

TEST(PoseNoise, NoneLeavesThePoseAlone) {
  const Eigen::Isometry3d T = somePose();
  EXPECT_TRUE(perturbPose(T, PoseNoise{}, 4, 7).isApprox(T, 0.0));
}

TEST(PoseNoise, DeterministicPerSeedAndFrame) {
  const Eigen::Isometry3d T = somePose();
  const PoseNoise noise{0.01, 1.0};
  const Eigen::Isometry3d a = perturbPose(T, noise, 3, 7);
  EXPECT_TRUE(a.isApprox(perturbPose(T, noise, 3, 7), 0.0));
  EXPECT_FALSE(a.isApprox(perturbPose(T, noise, 4, 7), 1e-12));
  EXPECT_FALSE(a.isApprox(perturbPose(T, noise, 3, 8), 1e-12));
  EXPECT_FALSE(a.isApprox(T, 1e-12));
}

TEST(PoseNoise, SpreadMatchesSigma) {
  // Over many frames the per-axis translation error has σ ≈ sigma_m and the
  // rotation angle's RMS ≈ sigma_deg; the result stays a rigid motion.
  const Eigen::Isometry3d T = somePose();
  const PoseNoise noise{0.02, 2.0};
  constexpr int kFrames = 4000;
  double sum_sq_t = 0.0, sum_sq_deg = 0.0;
  for (int i = 0; i < kFrames; ++i) {
    const Eigen::Isometry3d n = perturbPose(T, noise, static_cast<std::size_t>(i), 11);
    const Eigen::Matrix3d R = n.linear();
    ASSERT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-9);
    ASSERT_NEAR(R.determinant(), 1.0, 1e-9);
    sum_sq_t += (n.translation() - T.translation()).squaredNorm();
    const double deg = Eigen::AngleAxisd(R * T.linear().transpose()).angle() * 180.0 / M_PI;
    sum_sq_deg += deg * deg;
  }
  EXPECT_NEAR(std::sqrt(sum_sq_t / (3.0 * kFrames)), noise.sigma_m, 0.1 * noise.sigma_m);
  EXPECT_NEAR(std::sqrt(sum_sq_deg / kFrames), noise.sigma_deg, 0.1 * noise.sigma_deg);
}

TEST(PoseNoise, ValidateBoundsBothSigmas) {
  EXPECT_TRUE(PoseNoise{}.validate().isOk());
  EXPECT_FALSE((PoseNoise{-0.001, 0.0}).validate().isOk());
  EXPECT_FALSE((PoseNoise{0.0, 91.0}).validate().isOk());
  EXPECT_FALSE((PoseNoise{2.0, 0.0}).validate().isOk());
}

}  // namespace
}  // namespace semmap
