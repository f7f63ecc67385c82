#include <cmath>

#include <gtest/gtest.h>

#include "semmap/camera/input_limits.h"
#include "semmap/camera/pinhole_camera.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

PinholeCamera kinect() {
  return PinholeCamera::create(640, 480, 525.0, 525.0, 319.5, 239.5).value();
}

PinholeCamera distorted() {
  PinholeCamera::Intrinsics k;
  k.fx = 520.9;
  k.fy = 521.0;
  k.cx = 325.1;
  k.cy = 249.7;
  k.distortion = {0.2312, -0.7849, -0.0033, -0.0001, 0.9172};  // TUM fr2 colour camera
  return PinholeCamera::create(k).value();
}

TEST(PinholeCameraTest, BackProjectFollowsSpec) {
  const PinholeCamera cam = kinect();
  const Eigen::Vector3d p = cam.backProject(100.0, 50.0, 2.0);
  EXPECT_DOUBLE_EQ(p.x(), 2.0 * (100.0 - 319.5) / 525.0);
  EXPECT_DOUBLE_EQ(p.y(), 2.0 * (50.0 - 239.5) / 525.0);
  EXPECT_DOUBLE_EQ(p.z(), 2.0);
  EXPECT_FALSE(cam.hasDistortion());
}

TEST(PinholeCameraTest, RoundTripWithoutDistortion) {
  const PinholeCamera cam = kinect();
  for (double u : {0.0, 13.25, 319.5, 639.0}) {
    for (double v : {0.0, 100.75, 479.0}) {
      for (double d : {0.3, 1.7, 8.0}) {
        const auto uv = cam.project(cam.backProject(u, v, d));
        ASSERT_TRUE(uv.has_value());
        EXPECT_NEAR(uv->x(), u, 1e-9);
        EXPECT_NEAR(uv->y(), v, 1e-9);
      }
    }
  }
}

TEST(PinholeCameraTest, RoundTripWithDistortion) {
  const PinholeCamera cam = distorted();
  ASSERT_TRUE(cam.hasDistortion());
  for (double u : {20.0, 200.5, 325.1, 600.0}) {
    for (double v : {20.0, 249.7, 460.0}) {
      const Eigen::Vector3d p = cam.backProject(u, v, 1.5);
      EXPECT_DOUBLE_EQ(p.z(), 1.5);
      const auto uv = cam.project(p);
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR(uv->x(), u, 1e-6);
      EXPECT_NEAR(uv->y(), v, 1e-6);
    }
  }
  // Distortion moves off-centre points: the undistorted ray differs from
  // the plain pinhole ray.
  const Eigen::Vector3d ray = cam.rayAtUnitDepth(20.0, 20.0);
  EXPECT_GT(std::abs(ray.x() - (20.0 - 325.1) / 520.9), 1e-3);
}

TEST(PinholeCameraTest, ProjectBehindCameraAndOutside) {
  const PinholeCamera cam = kinect();
  EXPECT_FALSE(cam.project({0, 0, 0}).has_value());
  EXPECT_FALSE(cam.project({0, 0, -1}).has_value());
  EXPECT_FALSE(cam.projectToPixel({10, 0, 1}).has_value());
  const auto px = cam.projectToPixel(cam.backProject(12.4, 7.6, 1.0));
  ASSERT_TRUE(px.has_value());
  EXPECT_EQ(*px, Eigen::Vector2i(12, 8));
  EXPECT_TRUE(cam.inImage(-0.49, 479.49));
  EXPECT_FALSE(cam.inImage(-0.5, 0));
  EXPECT_FALSE(cam.inImage(0, 479.5));
}

TEST(PinholeCameraTest, ScaledKeepsRays) {
  const PinholeCamera cam = kinect();
  auto half = cam.scaled(320, 240);
  ASSERT_OK(half.status());
  EXPECT_EQ(half->width(), 320);
  EXPECT_DOUBLE_EQ(half->fx(), 262.5);
  EXPECT_DOUBLE_EQ(half->cx(), 159.5);
  EXPECT_DOUBLE_EQ(half->cy(), 119.5);
  // The image edge maps to the image edge; a point projects to the same
  // relative position.
  const Eigen::Vector3d p(0.3, -0.2, 2.0);
  const auto full_uv = cam.project(p);
  const auto half_uv = half->project(p);
  ASSERT_TRUE(full_uv && half_uv);
  EXPECT_NEAR((half_uv->x() + 0.5) * 2.0, full_uv->x() + 0.5, 1e-9);
  EXPECT_NEAR((half_uv->y() + 0.5) * 2.0, full_uv->y() + 0.5, 1e-9);
  auto back = half->scaled(640, 480);
  ASSERT_OK(back.status());
  EXPECT_NEAR(back->cx(), cam.cx(), 1e-12);
  EXPECT_NEAR(back->fx(), cam.fx(), 1e-12);
  EXPECT_FALSE(cam.scaled(0, 10).isOk());
  // Distortion coefficients carry over unchanged.
  auto d = distorted().scaled(320, 240);
  ASSERT_OK(d.status());
  EXPECT_EQ(d->intrinsics().distortion, distorted().intrinsics().distortion);
}

TEST(PinholeCameraTest, CreateRejectsBadIntrinsics) {
  EXPECT_STATUS_CODE(PinholeCamera::create(0, 480, 525, 525, 319.5, 239.5).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(PinholeCamera::create(640, 480, -1, 525, 319.5, 239.5).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(PinholeCamera::create(640, 480, NAN, 525, 319.5, 239.5).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(PinholeCamera::create(640, 480, 525, 525, 5000, 239.5).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(PinholeCamera::create(100000, 480, 525, 525, 319.5, 239.5).status(),
                     StatusCode::kInvalidArgument);
  PinholeCamera::Intrinsics k;
  k.distortion[0] = INFINITY;
  EXPECT_STATUS_CODE(PinholeCamera::create(k).status(), StatusCode::kInvalidArgument);
}

TEST(PinholeCameraTest, AbsurdFiniteFocalsAreRefused) {
  for (double f : {1e-300, 0.5, 2e5, 1e300}) {
    EXPECT_STATUS_CODE(PinholeCamera::create(640, 480, f, 525.0, 319.5, 239.5).status(),
                       StatusCode::kInvalidArgument);
    EXPECT_STATUS_CODE(PinholeCamera::create(640, 480, 525.0, f, 319.5, 239.5).status(),
                       StatusCode::kInvalidArgument);
  }
  EXPECT_OK(PinholeCamera::create(640, 480, kMinFocalPx, kMaxFocalPx, 319.5, 239.5).status());
}

}  // namespace
}  // namespace semmap
