#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "semmap/camera/input_limits.h"
#include "semmap/camera/rgbd_frame.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

TEST(DepthTest, FromU16WithScales) {
  cv::Mat raw = (cv::Mat_<std::uint16_t>(1, 4) << 0, 1000, 5000, 65535);
  auto mm = depthFromU16(raw, 1000.0, {0.1f, 100.0f});
  ASSERT_OK(mm.status());
  EXPECT_EQ(mm->at<float>(0, 0), kInvalidDepth);
  EXPECT_FLOAT_EQ(mm->at<float>(0, 1), 1.0f);
  EXPECT_FLOAT_EQ(mm->at<float>(0, 2), 5.0f);
  EXPECT_FLOAT_EQ(mm->at<float>(0, 3), 65.535f);
  auto tum = depthFromU16(raw, 5000.0);
  ASSERT_OK(tum.status());
  EXPECT_FLOAT_EQ(tum->at<float>(0, 1), 0.2f);
  EXPECT_FLOAT_EQ(tum->at<float>(0, 2), 1.0f);
  EXPECT_EQ(tum->at<float>(0, 3), kInvalidDepth);  // 13.1 m is beyond the default 10 m
}

TEST(DepthTest, FromU16RangeAndErrors) {
  cv::Mat raw = (cv::Mat_<std::uint16_t>(1, 3) << 99, 100, 3000);
  auto d = depthFromU16(raw, 1000.0, {0.1f, 2.0f});
  ASSERT_OK(d.status());
  EXPECT_EQ(d->at<float>(0, 0), kInvalidDepth);
  EXPECT_FLOAT_EQ(d->at<float>(0, 1), 0.1f);
  EXPECT_EQ(d->at<float>(0, 2), kInvalidDepth);
  EXPECT_STATUS_CODE(depthFromU16(raw, 0.0).status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(depthFromU16(raw, NAN).status(), StatusCode::kInvalidArgument);
  // Finite but absurd scales.
  EXPECT_STATUS_CODE(depthFromU16(raw, 1e-300).status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(depthFromU16(raw, 1e300).status(), StatusCode::kInvalidArgument);
  EXPECT_OK(depthFromU16(raw, kMinDepthUnitsPerM).status());
  EXPECT_OK(depthFromU16(raw, kMaxDepthUnitsPerM).status());
  EXPECT_STATUS_CODE(depthFromU16(cv::Mat(1, 1, CV_8UC1), 1000.0).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(depthFromU16(raw, 1000.0, {2.0f, 1.0f}).status(),
                     StatusCode::kInvalidArgument);
}

TEST(DepthTest, FromFloatRejectsNonFiniteAndOutOfRange) {
  const float inf = std::numeric_limits<float>::infinity();
  cv::Mat raw = (cv::Mat_<float>(1, 7) << NAN, inf, -inf, -1.0f, 0.05f, 1.25f, 11.0f);
  auto d = depthFromFloat(raw);
  ASSERT_OK(d.status());
  for (int c : {0, 1, 2, 3, 4, 6}) EXPECT_EQ(d->at<float>(0, c), kInvalidDepth) << c;
  EXPECT_FLOAT_EQ(d->at<float>(0, 5), 1.25f);
  EXPECT_STATUS_CODE(depthFromFloat(cv::Mat(1, 1, CV_64FC1)).status(),
                     StatusCode::kInvalidArgument);
}

TEST(DepthTest, ToU16RoundTripAndUnrepresentable) {
  cv::Mat m = (cv::Mat_<float>(1, 5) << 1.0002f, kInvalidDepth, 20.0f, NAN, 0.00005f);
  cv::Mat u = depthToU16(m, 5000.0);
  EXPECT_EQ(u.at<std::uint16_t>(0, 0), 5001);
  EXPECT_EQ(u.at<std::uint16_t>(0, 1), 0);
  EXPECT_EQ(u.at<std::uint16_t>(0, 2), 0);  // 100000 units does not fit
  EXPECT_EQ(u.at<std::uint16_t>(0, 3), 0);
  EXPECT_EQ(u.at<std::uint16_t>(0, 4), 0);  // rounds to 0 units
  auto back = depthFromU16(u, 5000.0);
  ASSERT_OK(back.status());
  EXPECT_NEAR(back->at<float>(0, 0), 1.0002f, 0.5 / 5000.0);
}

ClassTable threeClasses() {
  return ClassTable::create(
             {{0, "background", {0, 0, 0}}, {1, "table", {1, 1, 1}}, {2, "mug", {2, 2, 2}}})
      .value();
}

TEST(LabelTest, FromFileMapsIgnoreAndRejectsUnknown) {
  const ClassTable table = threeClasses();
  cv::Mat raw = (cv::Mat_<std::uint8_t>(1, 4) << 0, 2, 255, 1);
  auto labels = labelsFromFile(raw, table, "x.png");
  ASSERT_OK(labels.status());
  EXPECT_EQ(labels->type(), CV_16UC1);
  EXPECT_EQ(labels->at<std::uint16_t>(0, 1), 2);
  EXPECT_EQ(labels->at<std::uint16_t>(0, 2), kIgnoreLabel);
  raw.at<std::uint8_t>(0, 3) = 9;
  auto bad = labelsFromFile(raw, table, "x.png");
  ASSERT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("x.png"), std::string::npos);
  EXPECT_NE(bad.status().message().find("value 9"), std::string::npos);
  cv::Mat wide = (cv::Mat_<std::uint16_t>(1, 2) << 65535, 1);
  auto w = labelsFromFile(wide, table, "w.png");
  EXPECT_FALSE(w.isOk());  // the table's ignore value is 255, not 65535
  EXPECT_STATUS_CODE(labelsFromFile(cv::Mat(1, 1, CV_32FC1), table, "f.png").status(),
                     StatusCode::kInvalidArgument);
}

TEST(LabelTest, ToFileRoundTrip) {
  const ClassTable table = threeClasses();
  cv::Mat labels = (cv::Mat_<std::uint16_t>(1, 3) << 2, kIgnoreLabel, 0);
  cv::Mat file = labelsToFile(labels, table);
  EXPECT_EQ(file.type(), CV_8UC1);
  EXPECT_EQ(file.at<std::uint8_t>(0, 1), 255);
  auto back = labelsFromFile(file, table, "rt");
  ASSERT_OK(back.status());
  EXPECT_EQ(cv::norm(*back, labels, cv::NORM_INF), 0.0);
}

TEST(RgbdFrameTest, ValidateChecksTypesSizesAndPose) {
  RgbdFrame f;
  f.name = "t";
  f.camera = PinholeCamera::create(4, 3, 5, 5, 1.5, 1).value();
  EXPECT_STATUS_CODE(f.validate(), StatusCode::kInvalidArgument);  // no depth
  f.depth_m = cv::Mat(3, 4, CV_32FC1, cv::Scalar(1.0));
  EXPECT_OK(f.validate());
  f.color = cv::Mat(3, 5, CV_8UC3);
  EXPECT_STATUS_CODE(f.validate(), StatusCode::kInvalidArgument);
  f.color = cv::Mat(3, 4, CV_8UC3);
  EXPECT_OK(f.validate());
  f.labels = cv::Mat(3, 4, CV_8UC1);
  EXPECT_STATUS_CODE(f.validate(), StatusCode::kInvalidArgument);
  f.labels = cv::Mat(3, 4, CV_16UC1, cv::Scalar(0));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear()(0, 0) = 3.0;
  f.T_W_C = T;
  EXPECT_STATUS_CODE(f.validate(), StatusCode::kInvalidArgument);
  f.T_W_C = Eigen::Isometry3d::Identity();
  EXPECT_OK(f.validate());
  RgbdFrame copy = f.clone();
  copy.depth_m.at<float>(0, 0) = 7.0f;
  EXPECT_FLOAT_EQ(f.depth_m.at<float>(0, 0), 1.0f);
}

TEST(RgbdFrameTest, AllocateGivesEveryImageInItsTypeAndTheCameraSize) {
  const RgbdFrame f = RgbdFrame::allocate(PinholeCamera::create(4, 3, 5, 5, 1.5, 1).value());
  EXPECT_EQ(f.camera.width(), 4);
  EXPECT_EQ(f.color.type(), CV_8UC3);
  EXPECT_EQ(f.depth_m.type(), CV_32FC1);
  EXPECT_EQ(f.labels.type(), CV_16UC1);
  EXPECT_EQ(f.instances.type(), CV_16UC1);
  for (const cv::Mat* image : {&f.color, &f.depth_m, &f.labels, &f.instances})
    EXPECT_EQ(image->size(), cv::Size(4, 3));
  EXPECT_FALSE(f.T_W_C.has_value());
  EXPECT_OK(f.validate());
}

TEST(ImageIoTest, MissingAndCorruptFilesAreErrors) {
  testing::TempDir tmp;
  auto missing = readImage(tmp.file("none.png"), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(missing.isOk());
  EXPECT_NE(missing.status().message().find("none.png"), std::string::npos);
  {
    FILE* f = std::fopen(tmp.file("bad.png").c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fputs("\x89PNG\r\n\x1a\ngarbage", f);
    std::fclose(f);
  }
  EXPECT_FALSE(readImage(tmp.file("bad.png"), cv::IMREAD_UNCHANGED).isOk());
  cv::Mat img(2, 3, CV_16UC1, cv::Scalar(1234));
  ASSERT_OK(writeImage(tmp.file("ok.png"), img));
  auto back = readImage(tmp.file("ok.png"), cv::IMREAD_UNCHANGED);
  ASSERT_OK(back.status());
  EXPECT_EQ(back->at<std::uint16_t>(1, 2), 1234);
  EXPECT_FALSE(writeImage(tmp.file("no/such/dir/x.png"), img).isOk());
}

}  // namespace
}  // namespace semmap
