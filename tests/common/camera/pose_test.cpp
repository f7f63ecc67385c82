#include <cmath>

#include <gtest/gtest.h>

#include "semmap/camera/input_limits.h"
#include "semmap/camera/pose.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

TEST(PoseTest, QuaternionToMatrixAndBack) {
  const double s = std::sqrt(0.5);
  auto T = poseFromTranslationQuaternion({1, 2, 3}, 0, 0, s, s);  // 90° about z
  ASSERT_OK(T.status());
  EXPECT_TRUE(T->translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  // A point on x maps to y, then translates: T_W_C maps camera into world.
  EXPECT_TRUE((*T * Eigen::Vector3d(1, 0, 0)).isApprox(Eigen::Vector3d(1, 3, 3), 1e-12));
  const Eigen::Vector4d q = quaternionXyzw(*T);
  EXPECT_NEAR(q[2], s, 1e-12);
  EXPECT_NEAR(q[3], s, 1e-12);
  auto M = poseFromMatrix(T->matrix());
  ASSERT_OK(M.status());
  EXPECT_LT(rotationDistanceRad(*M, *T), 1e-12);
  EXPECT_LT(translationDistanceM(*M, *T), 1e-12);
}

TEST(PoseTest, QuaternionSignIsCanonical) {
  auto T = poseFromTranslationQuaternion({0, 0, 0}, 0.1, 0.2, 0.3, -std::sqrt(1 - 0.14));
  ASSERT_OK(T.status());
  const Eigen::Vector4d q = quaternionXyzw(*T);
  EXPECT_GE(q[3], 0.0);
  EXPECT_NEAR(q[0], -0.1, 1e-12);
}

TEST(PoseTest, SlightlyNonUnitQuaternionIsNormalised) {
  auto T = poseFromTranslationQuaternion({0, 0, 0}, 0, 0, 0, 1.0 + 0.5 * kQuaternionNormTolerance);
  ASSERT_OK(T.status());
  EXPECT_TRUE(T->linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12));
}

TEST(PoseTest, RejectsNonUnitAndNonFiniteQuaternions) {
  EXPECT_STATUS_CODE(
      poseFromTranslationQuaternion({0, 0, 0}, 0, 0, 0, 1.0 + 2 * kQuaternionNormTolerance)
          .status(),
      StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(poseFromTranslationQuaternion({0, 0, 0}, 0, 0, 0, 0).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(poseFromTranslationQuaternion({0, 0, 0}, NAN, 0, 0, 1).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(poseFromTranslationQuaternion({INFINITY, 0, 0}, 0, 0, 0, 1).status(),
                     StatusCode::kInvalidArgument);
  auto s = poseFromTranslationQuaternion({0, 0, 0}, 0, 0, 0, 2);
  EXPECT_NE(s.status().message().find("not unit"), std::string::npos);
}

TEST(PoseTest, RejectsBadMatrices) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(3, 0) = 0.5;
  EXPECT_STATUS_CODE(poseFromMatrix(m).status(), StatusCode::kInvalidArgument);
  m = Eigen::Matrix4d::Identity();
  m(0, 0) = 2.0;  // scaled
  EXPECT_STATUS_CODE(poseFromMatrix(m).status(), StatusCode::kInvalidArgument);
  m = Eigen::Matrix4d::Identity();
  m(2, 2) = -1.0;  // reflection: orthogonal but det -1
  EXPECT_STATUS_CODE(poseFromMatrix(m).status(), StatusCode::kInvalidArgument);
  m = Eigen::Matrix4d::Identity();
  m(1, 3) = NAN;
  EXPECT_STATUS_CODE(poseFromMatrix(m).status(), StatusCode::kInvalidArgument);
}

TEST(PoseTest, NearlyOrthonormalMatrixIsCleanedUp) {
  // Rotation printed with few digits, as in 7-Scenes pose files.
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  m.topLeftCorner<3, 3>() = (m.topLeftCorner<3, 3>() * 1e4).array().round() / 1e4;
  auto T = poseFromMatrix(m);
  ASSERT_OK(T.status());
  const Eigen::Matrix3d R = T->linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(PoseTest, Distances) {
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d b = Eigen::Isometry3d::Identity();
  b.linear() = Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitX()).toRotationMatrix();
  b.translation() = Eigen::Vector3d(3, 4, 0);
  EXPECT_NEAR(rotationDistanceRad(a, b), 0.25, 1e-12);
  EXPECT_NEAR(translationDistanceM(a, b), 5.0, 1e-12);
}

TEST(PoseTest, AbsurdFiniteTranslationsAreRefused) {
  const Eigen::Vector3d far(0.0, 2.0 * kMaxTranslationM, 0.0);
  EXPECT_STATUS_CODE(poseFromTranslationQuaternion(far, 0, 0, 0, 1).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_OK(
      poseFromTranslationQuaternion(Eigen::Vector3d(0, kMaxTranslationM, 0), 0, 0, 0, 1).status());
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 3) = -1e300;
  EXPECT_STATUS_CODE(poseFromMatrix(m).status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(checkTranslation(Eigen::Vector3d(1e6, 0, 0)), StatusCode::kInvalidArgument);
  EXPECT_OK(checkTranslation(Eigen::Vector3d(-3.5, 2.0, 1e4)));
}

}  // namespace
}  // namespace semmap
