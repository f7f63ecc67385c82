#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <random>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "fixtures.h"
#include "semmap/camera/pose.h"
#include "semmap/datasets/camera_file.h"
#include "semmap/datasets/tum_reader.h"
#include "semmap/datasets/tum_writer.h"
#include "testing/test_util.h"

namespace semmap {
namespace {
namespace fs = std::filesystem;
using testing::makeClasses;
using testing::makeFrame;
using testing::TempDir;
using testing::writeText;

// Writes `n` labelled, posed frames 1/30 s apart and closes the writer.
void writeSequence(const std::string& dir, int n, std::vector<RgbdFrame>* written = nullptr) {
  auto writer = TumWriter::open(dir, makeClasses(3));
  ASSERT_OK(writer.status());
  for (int i = 0; i < n; ++i) {
    RgbdFrame f = makeFrame(i, 100.0 + i / 30.0);
    ASSERT_OK((*writer)->write(f));
    if (written) written->push_back(f);
  }
  ASSERT_OK((*writer)->close());
  EXPECT_EQ((*writer)->framesWritten(), static_cast<std::size_t>(n));
}

TEST(TumWriterTest, RoundTripIsExact) {
  TempDir tmp;
  std::vector<RgbdFrame> written;
  writeSequence(tmp.file("seq"), 4, &written);
  auto source = openTumDataset(tmp.file("seq"), {});
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 4u);
  EXPECT_EQ((*source)->format(), "tum");
  EXPECT_TRUE((*source)->hasPoses());
  EXPECT_EQ((*source)->droppedFrames(), 0u);
  ASSERT_TRUE((*source)->classTable().has_value());
  EXPECT_EQ(*(*source)->classTable(), makeClasses(3));
  for (std::size_t i = 0; i < written.size(); ++i) {
    const RgbdFrame& w = written[i];
    auto r = (*source)->read(i);
    ASSERT_OK(r.status());
    EXPECT_NEAR(r->timestamp_s, w.timestamp_s, 1e-6);
    EXPECT_TRUE(r->camera == w.camera);
    EXPECT_EQ(cv::norm(r->color, w.color, cv::NORM_INF), 0.0);
    EXPECT_LE(cv::norm(r->depth_m, w.depth_m, cv::NORM_INF), 0.5 / kTumDepthUnitsPerM);
    EXPECT_EQ(r->depth_m.at<float>(1, 2), kInvalidDepth);
    EXPECT_EQ(cv::norm(r->labels, w.labels, cv::NORM_INF), 0.0);
    EXPECT_EQ(r->labels.at<std::uint16_t>(0, 1), kIgnoreLabel);
    EXPECT_EQ(cv::norm(r->instances, w.instances, cv::NORM_INF), 0.0);
    ASSERT_TRUE(r->T_W_C.has_value());
    EXPECT_LT(translationDistanceM(*r->T_W_C, *w.T_W_C), 1e-6);
    EXPECT_LT(rotationDistanceRad(*r->T_W_C, *w.T_W_C), 1e-6);
    auto pose = (*source)->readPose(i);
    ASSERT_OK(pose.status());
    ASSERT_TRUE(pose->has_value());
    EXPECT_LT(translationDistanceM(**pose, *w.T_W_C), 1e-6);
  }
}

TEST(TumWriterTest, DistortedCameraRoundTrips) {
  TempDir tmp;
  RgbdFrame f = makeFrame(0, 1.0);
  PinholeCamera::Intrinsics k = f.camera.intrinsics();
  k.distortion = {0.1, -0.02, 0.001, -0.002, 0.003};
  f.camera = PinholeCamera::create(k).value();
  {
    auto writer = TumWriter::open(tmp.file("seq"), makeClasses(3));
    ASSERT_OK(writer.status());
    ASSERT_OK((*writer)->write(f));
  }  // the destructor closes
  auto source = openTumDataset(tmp.file("seq"), {});
  ASSERT_OK(source.status());
  auto r = (*source)->read(0);
  ASSERT_OK(r.status());
  EXPECT_TRUE(r->camera == f.camera);
}

TEST(TumWriterTest, FramesWithoutLabelsOrPosesWriteNoIndex) {
  TempDir tmp;
  auto writer = TumWriter::open(tmp.file("seq"), std::nullopt);
  ASSERT_OK(writer.status());
  RgbdFrame f = makeFrame(1, 5.0, 3, false);
  f.labels.release();
  f.instances.release();
  ASSERT_OK((*writer)->write(f));
  ASSERT_OK((*writer)->close());
  EXPECT_FALSE(fs::exists(tmp.path() / "seq" / "groundtruth.txt"));
  EXPECT_FALSE(fs::exists(tmp.path() / "seq" / "label.txt"));
  auto source = openTumDataset(tmp.file("seq"), {});
  ASSERT_OK(source.status());
  EXPECT_FALSE((*source)->hasPoses());
  EXPECT_FALSE((*source)->classTable().has_value());
  auto r = (*source)->read(0);
  ASSERT_OK(r.status());
  EXPECT_FALSE(r->hasLabels());
  EXPECT_TRUE(r->instances.empty());
  EXPECT_FALSE(r->T_W_C.has_value());
}

TEST(TumWriterTest, RejectsBadFrames) {
  TempDir tmp;
  auto writer = TumWriter::open(tmp.file("seq"), std::nullopt);
  ASSERT_OK(writer.status());
  // Labels without a class table.
  EXPECT_STATUS_CODE((*writer)->write(makeFrame(0, 1.0)), StatusCode::kFailedPrecondition);
  RgbdFrame f = makeFrame(0, 1.0);
  f.labels.release();
  ASSERT_OK((*writer)->write(f));
  // Same timestamp again, and one that prints the same.
  EXPECT_STATUS_CODE((*writer)->write(f), StatusCode::kInvalidArgument);
  f.timestamp_s = 1.0000001;
  EXPECT_STATUS_CODE((*writer)->write(f), StatusCode::kInvalidArgument);
  // Another camera.
  f.timestamp_s = 2.0;
  f.camera = PinholeCamera::create(testing::kFixtureWidth, testing::kFixtureHeight, 9, 9, 3.5, 2.5)
                 .value();
  EXPECT_STATUS_CODE((*writer)->write(f), StatusCode::kInvalidArgument);
  // No colour.
  RgbdFrame g = makeFrame(0, 3.0);
  g.labels.release();
  g.color.release();
  EXPECT_STATUS_CODE((*writer)->write(g), StatusCode::kInvalidArgument);
  ASSERT_OK((*writer)->close());
  EXPECT_STATUS_CODE((*writer)->write(f), StatusCode::kFailedPrecondition);
}

TEST(TumWriterTest, RefusesNonEmptyFolderUnlessOverwrite) {
  TempDir tmp;
  writeSequence(tmp.file("seq"), 2);
  writeText(tmp.path() / "seq" / "notes.md", "keep me");
  const Status refused = TumWriter::open(tmp.file("seq"), makeClasses(3)).status();
  EXPECT_STATUS_CODE(refused, StatusCode::kInvalidArgument);
  // The message names the flag a user passes (issue 21: it said "overwrite").
  EXPECT_NE(refused.message().find("--overwrite"), std::string::npos) << refused;
  auto writer = TumWriter::open(tmp.file("seq"), makeClasses(3), /*overwrite=*/true);
  ASSERT_OK(writer.status());
  ASSERT_OK((*writer)->write(makeFrame(7, 50.0)));
  ASSERT_OK((*writer)->close());
  auto source = openTumDataset(tmp.file("seq"), {});
  ASSERT_OK(source.status());
  EXPECT_EQ((*source)->size(), 1u);
  EXPECT_TRUE(fs::exists(tmp.path() / "seq" / "notes.md"));
}

TEST(TumAssociationTest, ToleranceIsInclusiveJustWithinAndBeyond) {
  const std::vector<double> depth{10.0, 11.0};
  EXPECT_EQ(associateTimestamps(depth, {10.019, 11.021}, 0.02, true),
            (std::vector<std::optional<std::size_t>>{0, std::nullopt}));
  EXPECT_EQ(associateTimestamps(depth, {9.981, 10.979}, 0.02, false),
            (std::vector<std::optional<std::size_t>>{0, std::nullopt}));
  // Exactly at the tolerance as printed with six decimals.
  EXPECT_EQ(associateTimestamps({1.000000}, {1.020000}, 0.02, true),
            (std::vector<std::optional<std::size_t>>{0}));
}

TEST(TumAssociationTest, NearestAndOneToOne) {
  // Both depth stamps prefer colour 1.005; associate.py gives it to the
  // closer one (1.0) and the other takes its next best.
  const std::vector<double> depth{1.0, 1.012};
  const std::vector<double> color{0.99, 1.005, 1.03};
  EXPECT_EQ(associateTimestamps(depth, color, 0.02, true),
            (std::vector<std::optional<std::size_t>>{1, 2}));
  // Nearest (poses): both get 1.005.
  EXPECT_EQ(associateTimestamps(depth, color, 0.02, false),
            (std::vector<std::optional<std::size_t>>{1, 1}));
  EXPECT_EQ(associateTimestamps({5.0}, {}, 0.02, false),
            (std::vector<std::optional<std::size_t>>{std::nullopt}));
}

namespace {
// associate.py's matching written out: every pair within the window, sorted
// by (|Δt|, reference, candidate), taken greedily.
std::vector<std::optional<std::size_t>> allPairsGreedy(const std::vector<double>& reference,
                                                       const std::vector<double>& candidates,
                                                       double max_difference_s) {
  std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    for (std::size_t j = 0; j < candidates.size(); ++j) {
      const double dt = std::abs(candidates[j] - reference[i]);
      if (dt <= max_difference_s + 1e-9) pairs.emplace_back(dt, i, j);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<std::optional<std::size_t>> match(reference.size());
  std::vector<bool> used(candidates.size(), false);
  for (const auto& [dt, i, j] : pairs) {
    if (match[i] || used[j]) continue;
    match[i] = j;
    used[j] = true;
  }
  return match;
}
}  // namespace

TEST(TumAssociationTest, OneToOneEqualsTheAllPairsGreedyMatching) {
  // Stamps on a 5 ms grid, so ties and shared candidates are common.
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> tick(0, 40);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> reference(1 + trial % 23), candidates(trial % 29);
    for (double& s : reference) s = 0.005 * tick(rng);
    for (double& s : candidates) s = 0.005 * tick(rng);
    std::sort(reference.begin(), reference.end());
    std::sort(candidates.begin(), candidates.end());
    ASSERT_EQ(associateTimestamps(reference, candidates, 0.02, true),
              allPairsGreedy(reference, candidates, 0.02))
        << "trial " << trial << [&] {
             std::string t;
             for (double x : reference) t += std::to_string(x) + " ";
             t += "| ";
             for (double x : candidates) t += std::to_string(x) + " ";
             return t;
           }();
  }
}

TEST(TumAssociationTest, RepeatedStampsAreMatchedWithoutListingEveryPair) {
  // 60000 copies of one stamp on both sides: 3.6e9 pairs within the window,
  // which the pair list of associate.py could not hold in memory.
  const std::vector<double> stamps(60000, 12.5);
  const auto match = associateTimestamps(stamps, stamps, 0.02, true);
  ASSERT_EQ(match.size(), stamps.size());
  for (std::size_t i = 0; i < match.size(); ++i) {
    ASSERT_TRUE(match[i].has_value()) << i;
    EXPECT_EQ(*match[i], i);  // ties go to the smaller index, in order
  }
}

// A hand-written TUM sequence: depth at 0.0, 1.0, 2.0; colour near each
// within or beyond the tolerance; poses for all.
class TumLayoutTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = tmp_.path() / "tum";
    for (const char* s : {"0.000000", "1.000000", "2.000000"}) {
      testing::writePng(root_ / "depth" / (std::string(s) + ".png"), testing::u16(8, 6, 5000));
    }
    for (const char* s : {"0.010000", "1.030000", "2.000000"}) {
      testing::writePng(root_ / "rgb" / (std::string(s) + ".png"),
                        cv::Mat(6, 8, CV_8UC3, cv::Scalar(1, 2, 3)));
    }
    writeText(root_ / "depth.txt",
              "# depth\n0.000000 depth/0.000000.png\n1.000000 depth/1.000000.png\n"
              "2.000000 depth/2.000000.png\n");
    writeText(root_ / "rgb.txt",
              "# rgb\n0.010000 rgb/0.010000.png\n1.030000 rgb/1.030000.png\n"
              "2.000000 rgb/2.000000.png\n");
    writeText(root_ / "groundtruth.txt",
              "# timestamp tx ty tz qx qy qz qw\n0.0 1 2 3 0 0 0 1\n1.0 1 2 3 0 0 0 1\n2.005 4 5 6 "
              "0 0 0.7071068 0.7071068\n");
  }
  Result<std::unique_ptr<FrameSource>> open(DatasetOptions options = {}) {
    return openTumDataset(root_.string(), options);
  }
  TempDir tmp_;
  fs::path root_;
};

TEST_F(TumLayoutTest, DropsUnassociatedAndUsesDefaultIntrinsics) {
  auto source = open();
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 2u);
  EXPECT_EQ((*source)->frameName(0), "0.000000");
  EXPECT_EQ((*source)->frameName(1), "2.000000");
  EXPECT_EQ((*source)->droppedFrames(), 1u);
  EXPECT_NE((*source)->droppedReason().find("without a colour"), std::string::npos);
  auto f = (*source)->read(1);
  ASSERT_OK(f.status());
  // TUM defaults scaled from 640x480 to 8x6.
  EXPECT_DOUBLE_EQ(f->camera.fx(), 525.0 * 8 / 640);
  EXPECT_DOUBLE_EQ(f->camera.cx(), (319.5 + 0.5) * 8 / 640 - 0.5);
  EXPECT_FLOAT_EQ(f->depth_m.at<float>(0, 0), 1.0f);
  EXPECT_EQ(f->color.at<cv::Vec3b>(0, 0), cv::Vec3b(3, 2, 1));  // file BGR (1,2,3) -> RGB
  ASSERT_TRUE(f->T_W_C.has_value());
  EXPECT_NEAR(f->T_W_C->translation().x(), 4.0, 1e-12);
}

TEST_F(TumLayoutTest, WiderToleranceKeepsAll) {
  DatasetOptions options;
  options.max_time_difference_s = 0.05;
  auto source = open(options);
  ASSERT_OK(source.status());
  EXPECT_EQ((*source)->size(), 3u);
}

TEST_F(TumLayoutTest, DepthScaleAndRangeOverride) {
  DatasetOptions options;
  options.depth_units_per_m = 1000.0;  // 5000 raw -> 5 m
  auto source = open(options);
  ASSERT_OK(source.status());
  auto f = (*source)->read(0);
  ASSERT_OK(f.status());
  EXPECT_FLOAT_EQ(f->depth_m.at<float>(0, 0), 5.0f);
  options.depth_range.max_depth_m = 4.0f;
  source = open(options);
  ASSERT_OK(source.status());
  f = (*source)->read(0);
  ASSERT_OK(f.status());
  EXPECT_EQ(cv::countNonZero(f->depth_m), 0);
}

TEST_F(TumLayoutTest, FrameSelection) {
  DatasetOptions options;
  options.frames = FrameSelection::parse("1").value();
  auto source = open(options);
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 1u);
  EXPECT_EQ((*source)->frameName(0), "2.000000");
  options.frames = FrameSelection::parse("0.*").value();
  source = open(options);
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 1u);
  EXPECT_EQ((*source)->frameName(0), "0.000000");
  options.frames = FrameSelection::parse("7:9").value();
  EXPECT_STATUS_CODE(open(options).status(), StatusCode::kInvalidArgument);
}

TEST_F(TumLayoutTest, NothingAssociatesIsAnErrorNamingTheFiles) {
  writeText(root_ / "rgb.txt", "50.0 rgb/0.010000.png\n");
  auto source = open();
  ASSERT_EQ(source.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(source.status().message().find("depth.txt"), std::string::npos);
  EXPECT_NE(source.status().message().find("rgb.txt"), std::string::npos);
}

TEST_F(TumLayoutTest, MalformedPoseLineNamesFileAndLine) {
  writeText(root_ / "groundtruth.txt", "0.0 1 2 3 0 0 0 1\n1.0 1 2 x 0 0 0 1\n");
  auto source = open();
  ASSERT_EQ(source.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(source.status().message().find("groundtruth.txt:2"), std::string::npos)
      << source.status();
  writeText(root_ / "groundtruth.txt", "0.0 1 2 3 0 0 0\n");
  EXPECT_NE(open().status().message().find("groundtruth.txt:1"), std::string::npos);
}

TEST_F(TumLayoutTest, NonUnitQuaternionIsRejected) {
  writeText(root_ / "groundtruth.txt", "0.0 1 2 3 0 0 0.5 1\n");
  auto source = open();
  ASSERT_EQ(source.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(source.status().message().find("not unit"), std::string::npos) << source.status();
}

TEST_F(TumLayoutTest, MissingListFile) {
  fs::remove(root_ / "rgb.txt");
  auto source = open();
  EXPECT_EQ(source.status().code(), StatusCode::kNotFound);
  EXPECT_NE(source.status().message().find("rgb.txt"), std::string::npos);
}

TEST_F(TumLayoutTest, MalformedListLine) {
  writeText(root_ / "depth.txt", "0.000000 depth/0.000000.png extra\n");
  auto source = open();
  ASSERT_EQ(source.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(source.status().message().find("depth.txt:1"), std::string::npos);
}

TEST_F(TumLayoutTest, MismatchedSizesAndCorruptPng) {
  testing::writePng(root_ / "rgb" / "2.000000.png", cv::Mat(5, 8, CV_8UC3, cv::Scalar(0)));
  writeText(root_ / "depth" / "0.000000.png", "\x89PNG\r\n\x1a\nthis is not a png");
  auto source = open(DatasetOptions{});
  // The first depth image fixes the size, and it is corrupt.
  ASSERT_EQ(source.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(source.status().message().find("0.000000.png"), std::string::npos) << source.status();
  writeText(root_ / "camera.txt", "8 6 7 7 3.5 2.5\n");
  source = open();
  ASSERT_OK(source.status());
  auto corrupt = (*source)->read(0);
  EXPECT_EQ(corrupt.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(corrupt.status().message().find("depth/0.000000.png"), std::string::npos)
      << corrupt.status();
  auto mismatched = (*source)->read(1);
  EXPECT_EQ(mismatched.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(mismatched.status().message().find("rgb/2.000000.png"), std::string::npos)
      << mismatched.status();
  EXPECT_NE(mismatched.status().message().find("8x5"), std::string::npos) << mismatched.status();
  EXPECT_EQ((*source)->read(5).status().code(), StatusCode::kOutOfRange);
}

TEST_F(TumLayoutTest, CameraFileSizeMustMatchImages) {
  writeText(root_ / "camera.txt", "640 480 525 525 319.5 239.5\n");
  auto source = open();
  ASSERT_OK(source.status());
  auto f = (*source)->read(0);
  EXPECT_EQ(f.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(f.status().message().find("camera.txt"), std::string::npos) << f.status();
}

TEST_F(TumLayoutTest, LabelsNeedClassTableAndKnownValues) {
  testing::writePng(root_ / "label" / "0.000000.png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(1)));
  writeText(root_ / "label.txt", "0.000000 label/0.000000.png\n");
  auto source = open();
  EXPECT_EQ(source.status().code(), StatusCode::kNotFound);
  EXPECT_NE(source.status().message().find("classes.txt"), std::string::npos);
  writeText(root_ / "classes.txt", "0 background 0 0 0\n1 thing 1 1 1\n");
  source = open();
  ASSERT_OK(source.status());
  auto f = (*source)->read(0);
  ASSERT_OK(f.status());
  EXPECT_EQ(f->labels.at<std::uint16_t>(3, 3), 1);
  auto unlabelled = (*source)->read(1);
  ASSERT_OK(unlabelled.status());
  EXPECT_FALSE(unlabelled->hasLabels());
  testing::writePng(root_ / "label" / "0.000000.png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(7)));
  auto bad = (*source)->read(0);
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("label value 7"), std::string::npos) << bad.status();
}

}  // namespace
}  // namespace semmap
