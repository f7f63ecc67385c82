#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/datasets/tum_writer.h"
#include "testing/test_util.h"

// In semmap::testing, beside the fixtures (fixtures.h) and TempDir.
namespace semmap::testing {
namespace {
namespace fs = std::filesystem;

TEST(OpenDatasetTest, DetectsEachLayout) {
  TempDir tmp;
  {
    auto writer = TumWriter::open(tmp.file("tum"), testing::makeClasses(3));
    ASSERT_OK(writer.status());
    ASSERT_OK((*writer)->write(testing::makeFrame(0, 1.0)));
  }
  writeText(tmp.path() / "frames" / "camera-intrinsics.txt", "7 0 3.5\n0 7 2.5\n0 0 1\n");
  writePng(tmp.path() / "frames" / "frame-000000.depth.png", u16(8, 6, 1000));
  writePng(tmp.path() / "frames" / "frame-000000.color.png", cv::Mat(6, 8, CV_8UC3, cv::Scalar(0)));
  // frame-NNNNNN without camera-intrinsics.txt still detects as "frames",
  // and then names the missing file.
  writePng(tmp.path() / "frames2" / "frame-000000.depth.png", u16(8, 6, 1000));
  writePng(tmp.path() / "osd" / "a-depth.png", u16(8, 6, 1000));
  writePng(tmp.path() / "osd" / "a-color.png", cv::Mat(6, 8, CV_8UC3, cv::Scalar(0)));

  auto tum = openDataset(tmp.file("tum"));
  ASSERT_OK(tum.status());
  EXPECT_EQ((*tum)->format(), "tum");
  auto frames = openDataset(tmp.file("frames"));
  ASSERT_OK(frames.status());
  EXPECT_EQ((*frames)->format(), "frames");
  EXPECT_FALSE((*frames)->hasPoses());
  auto f = (*frames)->read(0);
  ASSERT_OK(f.status());
  EXPECT_FALSE(f->T_W_C.has_value());
  auto frames2 = openDataset(tmp.file("frames2"));
  EXPECT_EQ(frames2.status().code(), StatusCode::kNotFound);
  EXPECT_NE(frames2.status().message().find("camera-intrinsics.txt"), std::string::npos);
  auto osd = openDataset(tmp.file("osd"));
  ASSERT_OK(osd.status());
  EXPECT_EQ((*osd)->format(), "osd");
  EXPECT_FALSE((*osd)->classTable().has_value());  // no instance images: unlabelled single frames
  auto a = (*osd)->read(0);
  ASSERT_OK(a.status());
  EXPECT_FALSE(a->hasLabels());
}

TEST(OpenDatasetTest, ErrorsForMissingAndUnknown) {
  TempDir tmp;
  auto missing = openDataset(tmp.file("nothing"));
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("nothing"), std::string::npos);
  writeText(tmp.path() / "file.txt", "x");
  EXPECT_STATUS_CODE(openDataset(tmp.file("file.txt")).status(), StatusCode::kInvalidArgument);
  fs::create_directories(tmp.path() / "empty");
  auto empty = openDataset(tmp.file("empty"));
  EXPECT_EQ(empty.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(empty.status().message().find("no known layout"), std::string::npos);
  DatasetOptions bad;
  bad.scheme = "colour";
  EXPECT_STATUS_CODE(openDataset(tmp.file("empty"), bad).status(), StatusCode::kInvalidArgument);
}

TEST(DatasetOptionsTest, Validate) {
  DatasetOptions options;
  EXPECT_OK(options.validate());
  options.depth_units_per_m = -1.0;
  EXPECT_STATUS_CODE(options.validate(), StatusCode::kInvalidArgument);
  options = {};
  options.max_time_difference_s = 0.0;
  EXPECT_STATUS_CODE(options.validate(), StatusCode::kInvalidArgument);
  options = {};
  options.depth_range.min_depth_m = 3.0f;
  options.depth_range.max_depth_m = 2.0f;
  EXPECT_STATUS_CODE(options.validate(), StatusCode::kInvalidArgument);
  options = {};
  options.scheme = "object";
  EXPECT_OK(options.validate());
}

TEST(OpenDatasetTest, FramesLayoutDepthScaleOverride) {
  TempDir tmp;
  writeText(tmp.path() / "f" / "camera-intrinsics.txt", "7 0 3.5\n0 7 2.5\n0 0 1\n");
  writePng(tmp.path() / "f" / "frame-000003.depth.png", u16(8, 6, 2500));
  writePng(tmp.path() / "f" / "frame-000003.color.png", cv::Mat(6, 8, CV_8UC3, cv::Scalar(0)));
  auto mm = openDataset(tmp.file("f"));
  ASSERT_OK(mm.status());
  EXPECT_EQ((*mm)->frameName(0), "frame-000003");
  auto a = (*mm)->read(0);
  ASSERT_OK(a.status());
  EXPECT_FLOAT_EQ(a->depth_m.at<float>(0, 0), 2.5f);
  DatasetOptions options;
  options.depth_units_per_m = 5000.0;
  options.frames = FrameSelection::parse("3").value();  // the frame number, not the position
  auto tum_units = openDataset(tmp.file("f"), options);
  ASSERT_OK(tum_units.status());
  auto b = (*tum_units)->read(0);
  ASSERT_OK(b.status());
  EXPECT_FLOAT_EQ(b->depth_m.at<float>(0, 0), 0.5f);
  options.frames = FrameSelection::parse("0").value();
  EXPECT_STATUS_CODE(openDataset(tmp.file("f"), options).status(), StatusCode::kInvalidArgument);
}

TEST(OpenDatasetTest, ReadIsThreadSafe) {
  TempDir tmp;
  std::vector<RgbdFrame> written;
  {
    auto writer = TumWriter::open(tmp.file("tum"), testing::makeClasses(3));
    ASSERT_OK(writer.status());
    for (int i = 0; i < 8; ++i) {
      written.push_back(testing::makeFrame(i, 1.0 + i));
      ASSERT_OK((*writer)->write(written.back()));
    }
  }
  auto source = openDataset(tmp.file("tum"));
  ASSERT_OK(source.status());
  std::vector<double> diff(32, -1.0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int k = t; k < 32; k += 4) {
        auto f = (*source)->read(static_cast<std::size_t>(k % 8));
        diff[k] = f.isOk() ? cv::norm(f->labels, written[k % 8].labels, cv::NORM_INF) : 1e9;
      }
    });
  }
  for (auto& t : threads) t.join();
  for (double d : diff) EXPECT_EQ(d, 0.0);
}

}  // namespace
}  // namespace semmap::testing
