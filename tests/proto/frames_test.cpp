#include "convert/frames.h"
#include "convert/status.h"

#include <cmath>
#include <cstring>

#include <opencv2/imgcodecs.hpp>

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap::convert {
namespace {

RgbdFrame smallFrame() {
  RgbdFrame f;
  f.name.assign(1, 'f');  // not = "f": GCC 12 -O3 reports a false -Wrestrict there
  auto camera = PinholeCamera::create(8, 6, 10, 10, 3.5, 2.5);
  EXPECT_OK(camera.status());
  f.camera = *camera;
  f.color = cv::Mat(6, 8, CV_8UC3);
  f.depth_m = cv::Mat(6, 8, CV_32FC1);
  for (int y = 0; y < 6; ++y) {
    for (int x = 0; x < 8; ++x) {
      f.color.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uchar>(10 * x), static_cast<uchar>(20 * y), 7);
      f.depth_m.at<float>(y, x) = (x == 0 && y == 0) ? 0.0f : 1.0f + 0.125f * x;
    }
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d(1, 2, 3));
  T.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  f.T_W_C = T;
  return f;
}

/// smallFrame() on the wire, uncompressed (RGB8, u16 depth at 1000/m).
Result<v1::Frame> rawWireFrame() {
  v1::Frame out;
  SEMMAP_RETURN_IF_ERROR(
      frameToProto(smallFrame(), v1::ColorImage::RAW_RGB8, v1::DepthImage::RAW_U16, 1000.0, &out));
  return out;
}

/// What frameFromProto says of `frame` after `mutate(frame)`.
template <typename Mutate>
Status decodeMutated(v1::Frame frame, Mutate mutate) {
  mutate(frame);
  return frameFromProto(frame, {}).status();
}

TEST(ConvertFrames, FrameRoundTripsInEveryEncoding) {
  const RgbdFrame f = smallFrame();
  for (auto color : {v1::ColorImage::RAW_RGB8, v1::ColorImage::PNG}) {
    for (auto depth : {v1::DepthImage::RAW_U16, v1::DepthImage::RAW_F32, v1::DepthImage::PNG_U16}) {
      v1::Frame wire;
      ASSERT_OK(frameToProto(f, color, depth, 1000.0, &wire));
      auto back = frameFromProto(wire, {});
      ASSERT_OK(back.status());
      EXPECT_EQ(cv::norm(back->color, f.color, cv::NORM_INF), 0.0);
      EXPECT_LE(cv::norm(back->depth_m, f.depth_m, cv::NORM_INF), 0.0005);
      EXPECT_EQ(back->depth_m.at<float>(0, 0), 0.0f) << "invalid depth stays invalid";
      EXPECT_TRUE(back->T_W_C->isApprox(*f.T_W_C, 1e-12));
      EXPECT_EQ(back->camera, f.camera);
    }
  }
  v1::Frame jpeg;
  ASSERT_OK(frameToProto(f, v1::ColorImage::JPEG, v1::DepthImage::RAW_F32, 0, &jpeg));
  EXPECT_OK(frameFromProto(jpeg, {}).status());
}

TEST(ConvertFrames, RejectsMalformedFramesNamingTheField) {
  const Result<v1::Frame> good = rawWireFrame();
  ASSERT_OK(good.status());
  auto bad = [&](auto mutate) { return decodeMutated(*good, mutate); };
  const Status s = bad([](v1::Frame& w) { w.mutable_color()->mutable_data()->resize(5); });
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("frame.color"), std::string::npos) << s;
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_depth()->set_width(4000000000u); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_intrinsics()->set_height(7); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_intrinsics()->set_fx(-1); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_intrinsics()->add_distortion(0.1); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_t_w_c()->mutable_rotation()->set_x(0.5); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(
      bad([](v1::Frame& w) { w.mutable_t_w_c()->mutable_translation()->set_z(INFINITY); }),
      StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_t_w_c()->clear_rotation(); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.clear_depth(); }), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) {
                       w.mutable_depth()->set_encoding(v1::DepthImage::PNG_U16);
                       w.mutable_depth()->set_data(std::string(300, '\x42'));
                     }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) {
                       // An 8-bit PNG where 16-bit depth is declared.
                       std::vector<uchar> png;
                       cv::imencode(".png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(3)), png);
                       w.mutable_depth()->set_encoding(v1::DepthImage::PNG_U16);
                       w.mutable_depth()->set_data(std::string(png.begin(), png.end()));
                     }),
                     StatusCode::kInvalidArgument);
  // Without a pose: fine for labelling, not for fusion.
  v1::Frame unposed = *good;
  unposed.clear_t_w_c();
  EXPECT_STATUS_CODE(frameFromProto(unposed, {}).status(), StatusCode::kInvalidArgument);
  EXPECT_OK(frameFromProto(unposed, {.depth_range = {}, .require_pose = false}).status());
}

TEST(ConvertFrames, CompressedImagesAreCheckedFromTheirHeaderBeforeDecoding) {
  const RgbdFrame f = smallFrame();
  v1::Frame good;
  ASSERT_OK(frameToProto(f, v1::ColorImage::JPEG, v1::DepthImage::PNG_U16, 1000.0, &good));
  ASSERT_OK(frameFromProto(good, {}).status());
  auto status = [](const v1::Frame& w) { return frameFromProto(w, {}).status(); };
  // The SOF0 header claims 30000x30000 (the decode bomb).
  v1::Frame bomb = good;
  std::string& jpeg = *bomb.mutable_color()->mutable_data();
  const std::size_t sof = jpeg.find("\xFF\xC0");
  ASSERT_NE(sof, std::string::npos);
  for (std::size_t i : {sof + 5, sof + 7}) {
    jpeg[i] = static_cast<char>(30000 >> 8);
    jpeg[i + 1] = static_cast<char>(30000 & 0xFF);
  }
  Status s = status(bomb);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("header says 30000x30000"), std::string::npos) << s;
  bomb.mutable_color()->set_width(30000);
  bomb.mutable_color()->set_height(30000);
  EXPECT_STATUS_CODE(status(bomb), StatusCode::kInvalidArgument);
  // A truncated JPEG is an error, not grey rows.
  v1::Frame cut = good;
  cut.mutable_color()->mutable_data()->resize(good.color().data().size() - 2);
  s = status(cut);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("truncated"), std::string::npos) << s;
}

TEST(ConvertFrames, AbsurdFiniteValuesAreRefused) {
  const Result<v1::Frame> good = rawWireFrame();
  ASSERT_OK(good.status());
  auto bad = [&](auto mutate) { return decodeMutated(*good, mutate); };
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_intrinsics()->set_fx(1e-200); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_intrinsics()->set_fy(1e200); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_depth()->set_units_per_m(1e-200); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](v1::Frame& w) { w.mutable_depth()->set_units_per_m(1e200); }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(
      bad([](v1::Frame& w) { w.mutable_t_w_c()->mutable_translation()->set_x(1e300); }),
      StatusCode::kInvalidArgument);
}

TEST(ConvertFrames, SlightlyOffUnitQuaternionsAreNormalised) {
  v1::Pose p;
  p.mutable_rotation()->set_w(1.0005);
  auto T = poseFromProto(p, "pose");
  ASSERT_OK(T.status());
  EXPECT_NEAR((T->linear().transpose() * T->linear() - Eigen::Matrix3d::Identity()).norm(), 0.0,
              1e-12);
}

TEST(ConvertFrames, ErrorRepliesCarryCodeAndMessage) {
  const v1::FrameAck ack = frameErrorAck(7, resourceExhaustedError("queue is full"));
  EXPECT_EQ(ack.sequence(), 7u);
  EXPECT_EQ(ack.code(), codeToProto(StatusCode::kResourceExhausted));
  EXPECT_EQ(ack.message(), "queue is full");
  EXPECT_FALSE(ack.fused());
  const v1::LabelResult r = labelErrorResult(3, invalidArgumentError("frames[3]: bad"));
  EXPECT_EQ(r.index(), 3u);
  EXPECT_EQ(r.code(), codeToProto(StatusCode::kInvalidArgument));
  EXPECT_EQ(r.message(), "frames[3]: bad");
  EXPECT_FALSE(r.has_labelling());
}

}  // namespace
}  // namespace semmap::convert
