#include <gtest/gtest.h>

#include "fixtures.h"
#include "semmap/datasets/camera_file.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

TEST(CameraFileTest, WriteReadRoundTripIsExact) {
  testing::TempDir tmp;
  PinholeCamera::Intrinsics k;
  k.width_px = 320;
  k.height_px = 240;
  k.fx = 262.123456789012;
  k.fy = 263.5;
  k.cx = 159.75;
  k.cy = 119.1 / 3.0;
  k.distortion = {0.1, -0.2, 1e-4, -2e-4, 0.05};
  const PinholeCamera cam = PinholeCamera::create(k).value();
  ASSERT_OK(writeCameraFile(tmp.file("camera.txt"), cam));
  auto back = readCameraFile(tmp.file("camera.txt"));
  ASSERT_OK(back.status());
  EXPECT_TRUE(*back == cam);
}

TEST(CameraFileTest, ParsesSixOrElevenValues) {
  auto plain = parseCameraText("# comment\n640 480 525 525 319.5 239.5\n");
  ASSERT_OK(plain.status());
  EXPECT_FALSE(plain->hasDistortion());
  EXPECT_EQ(plain->height(), 480);
  auto distorted = parseCameraText("640 480 525 525 319.5 239.5 0.1 0 0 0 0");
  ASSERT_OK(distorted.status());
  EXPECT_TRUE(distorted->hasDistortion());
}

TEST(CameraFileTest, Errors) {
  EXPECT_STATUS_CODE(parseCameraText("").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseCameraText("640 480 525 525 319.5").status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseCameraText("640 480 525 525 319.5 239.5 0.1").status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseCameraText("640.5 480 525 525 319.5 239.5").status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseCameraText("640 480 -525 525 319.5 239.5").status(),
                     StatusCode::kInvalidArgument);
  auto two =
      parseCameraText("640 480 525 525 319.5 239.5\n640 480 525 525 319.5 239.5\n", "cam.txt");
  ASSERT_FALSE(two.isOk());
  EXPECT_NE(two.status().message().find("cam.txt:2"), std::string::npos);
  EXPECT_STATUS_CODE(readCameraFile("/nonexistent/camera.txt").status(), StatusCode::kNotFound);
}

TEST(CameraFileTest, IntrinsicsMatrixFile) {
  testing::TempDir tmp;
  testing::writeText(tmp.path() / "k.txt", "5.85e+02 0 3.2e+02\n0 5.85e+02 2.4e+02\n0 0 1\n");
  auto cam = readIntrinsicsMatrixFile(tmp.file("k.txt"), 640, 480);
  ASSERT_OK(cam.status());
  EXPECT_DOUBLE_EQ(cam->fx(), 585.0);
  EXPECT_DOUBLE_EQ(cam->cy(), 240.0);
  testing::writeText(tmp.path() / "k.txt", "585 0 320\n0 585 240\n0 0 2\n");
  EXPECT_STATUS_CODE(readIntrinsicsMatrixFile(tmp.file("k.txt"), 640, 480).status(),
                     StatusCode::kInvalidArgument);
  testing::writeText(tmp.path() / "k.txt", "585 0 320\n0 585 x\n0 0 1\n");
  EXPECT_STATUS_CODE(readIntrinsicsMatrixFile(tmp.file("k.txt"), 640, 480).status(),
                     StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap
