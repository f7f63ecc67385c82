#include <gtest/gtest.h>

#include "fixtures.h"
#include "semmap/datasets/dataset_summary.h"
#include "semmap/datasets/tum_writer.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

class SummaryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto writer = TumWriter::open(tmp_.file("tum"), testing::makeClasses(3));
    ASSERT_OK(writer.status());
    for (int i = 0; i < 5; ++i) {
      frames_.push_back(testing::makeFrame(i, 10.0 + i));
      ASSERT_OK((*writer)->write(frames_.back()));
    }
    ASSERT_OK((*writer)->close());
  }
  testing::TempDir tmp_;
  std::vector<RgbdFrame> frames_;
};

TEST_F(SummaryTest, CountsEverything) {
  auto source = openDataset(tmp_.file("tum"));
  ASSERT_OK(source.status());
  SummaryOptions options;
  options.max_sampled_frames = 0;
  auto s = summarizeDataset(**source, options);
  ASSERT_OK(s.status());
  EXPECT_EQ(s->format, "tum");
  EXPECT_EQ(s->frames, 5u);
  EXPECT_FALSE(s->sampled());
  EXPECT_EQ(s->pixels, 5u * 48u);
  EXPECT_EQ(s->valid_depth, 5u * 47u);
  EXPECT_NEAR(s->valid_fraction(), 47.0 / 48.0, 1e-12);
  EXPECT_TRUE(s->has_color);
  EXPECT_FALSE(s->camera_varies);
  EXPECT_EQ(s->camera.width(), 8);

  // Expected histogram and depth stats from the written frames.
  std::vector<std::uint64_t> hist(3, 0);
  std::uint64_t ignore = 0;
  double dmin = 1e9, dmax = 0, dsum = 0;
  for (const auto& f : frames_) {
    for (int r = 0; r < 6; ++r) {
      for (int c = 0; c < 8; ++c) {
        const auto l = f.labels.at<std::uint16_t>(r, c);
        if (l == kIgnoreLabel)
          ++ignore;
        else
          ++hist[l];
        const float d = f.depth_m.at<float>(r, c);
        if (d > 0) {
          dmin = std::min<double>(dmin, d);
          dmax = std::max<double>(dmax, d);
          dsum += d;
        }
      }
    }
  }
  EXPECT_EQ(s->class_pixels, hist);
  EXPECT_EQ(s->ignore_pixels, ignore);
  EXPECT_EQ(s->labelled_frames, 5u);
  EXPECT_NEAR(s->depth_min_m, dmin, 1e-6);
  EXPECT_NEAR(s->depth_max_m, dmax, 1e-6);
  EXPECT_NEAR(s->depth_mean_m, dsum / (5 * 47), 1e-5);
  EXPECT_EQ(s->instance_frames, 5u);
  EXPECT_EQ(s->max_instances_per_frame, 3u);  // ids 1..3 present, 0 = none

  EXPECT_TRUE(s->has_poses);
  EXPECT_EQ(s->posed_frames, 5u);
  double length = 0;
  for (int i = 1; i < 5; ++i)
    length += (frames_[i].T_W_C->translation() - frames_[i - 1].T_W_C->translation()).norm();
  EXPECT_NEAR(s->trajectory_length_m, length, 1e-5);
  EXPECT_NEAR(s->trajectory_rotation_rad, 0.4, 1e-5);  // 0.1 rad a step about one axis
}

TEST_F(SummaryTest, SamplesEvenlyAndIsThreadCountInvariant) {
  auto source = openDataset(tmp_.file("tum"));
  ASSERT_OK(source.status());
  SummaryOptions options;
  options.max_sampled_frames = 3;
  options.num_threads = 1;
  auto one = summarizeDataset(**source, options);
  ASSERT_OK(one.status());
  EXPECT_TRUE(one->sampled());
  EXPECT_EQ(one->sampled_indices, (std::vector<std::size_t>{0, 2, 4}));
  EXPECT_EQ(one->pixels, 3u * 48u);
  EXPECT_EQ(one->posed_frames, 5u);  // poses always over all frames
  options.num_threads = 2;
  auto two = summarizeDataset(**source, options);
  ASSERT_OK(two.status());
  EXPECT_EQ(one->class_pixels, two->class_pixels);
  EXPECT_EQ(one->depth_mean_m, two->depth_mean_m);
}

TEST_F(SummaryTest, ReadErrorsPropagate) {
  auto source = openDataset(tmp_.file("tum"));
  ASSERT_OK(source.status());
  testing::writeText(tmp_.path() / "tum" / "depth" / "12.000000.png", "broken");
  auto s = summarizeDataset(**source, {});
  ASSERT_FALSE(s.isOk());
  EXPECT_NE(s.status().message().find("12.000000.png"), std::string::npos) << s.status();
}

}  // namespace
}  // namespace semmap
