#include "semmap/synth/sequence.h"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

#include <gtest/gtest.h>

#include "semmap/camera/pose.h"
#include "testing/test_util.h"

namespace semmap::synth {
namespace {

namespace fs = std::filesystem;

SequenceOptions smallOptions(int frames = 4) {
  SequenceOptions o;
  o.width_px = 160;
  o.height_px = 120;
  o.trajectory.num_frames = frames;
  o.trajectory.kind = TrajectoryKind::kHandheld;
  return o;
}

std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Relative path → contents of every file under root.
std::map<std::string, std::string> tree(const fs::path& root) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) out[fs::relative(e.path(), root).string()] = readAll(e.path());
  }
  return out;
}

TEST(SynthSequenceTest, DefaultOptionsAreValid) {
  EXPECT_OK(SequenceOptions{}.validate());
  SequenceOptions bad;
  bad.width_px = 2;
  EXPECT_STATUS_CODE(bad.validate(), StatusCode::kInvalidArgument);
}

TEST(SynthSequenceTest, ParseObjectMove) {
  auto m = parseObjectMove("3:0.1,-0.2,0");
  ASSERT_OK(m.status());
  EXPECT_EQ(m->instance_id, 3);
  EXPECT_EQ(m->delta_W, Eigen::Vector3d(0.1, -0.2, 0.0));
  for (const char* bad : {"3", "x:1,2,3", "3:1,2", "3:1,2,z", "0:1,2,3", "3:nan,0,0"}) {
    SCOPED_TRACE(bad);
    EXPECT_STATUS_CODE(parseObjectMove(bad).status(), StatusCode::kInvalidArgument);
  }
}

TEST(SynthSequenceTest, FramesHaveNamesStampsAndPoses) {
  auto seq = makeSequence(smallOptions(3), 4);
  ASSERT_OK(seq.status());
  ASSERT_EQ(seq->size(), 3u);
  auto frame = seq->render(2);
  ASSERT_OK(frame.status());
  EXPECT_EQ(frame->name, "synth-000002");
  EXPECT_DOUBLE_EQ(frame->timestamp_s, SequenceOptions::kDefaultStartTimeS + 2.0 / 30.0);
  ASSERT_TRUE(frame->T_W_C.has_value());
  EXPECT_TRUE(frame->T_W_C->isApprox(seq->T_W_C[2]));
  EXPECT_EQ(frame->width(), 160);
  EXPECT_OK(frame->validate());
  EXPECT_STATUS_CODE(seq->render(3).status(), StatusCode::kOutOfRange);

  auto source = makeFrameSource(*seq);
  EXPECT_EQ(source->size(), 3u);
  EXPECT_TRUE(source->hasPoses());
  ASSERT_TRUE(source->classTable().has_value());
  EXPECT_EQ(*source->classTable(), classTable());
  auto again = source->read(2);
  ASSERT_OK(again.status());
  EXPECT_EQ(cv::norm(again->depth_m, frame->depth_m, cv::NORM_INF), 0.0);
}

TEST(SynthSequenceTest, MovesApplyToTheScene) {
  SequenceOptions options = smallOptions(2);
  auto plain = makeSequence(options, 8);
  options.moves.push_back({2, Eigen::Vector3d(0.05, 0.0, 0.0)});
  auto moved = makeSequence(options, 8);
  ASSERT_OK(plain.status());
  ASSERT_OK(moved.status());
  EXPECT_TRUE(moved->scene.findObject(2)->position_W.isApprox(
      plain->scene.findObject(2)->position_W + Eigen::Vector3d(0.05, 0, 0)));
  EXPECT_EQ(moved->scene.findObject(1)->position_W, plain->scene.findObject(1)->position_W);
  const auto gt_plain = plain->groundTruth(), gt_moved = moved->groundTruth();
  EXPECT_TRUE(
      (gt_moved[1].centroid_W - gt_plain[1].centroid_W).isApprox(Eigen::Vector3d(0.05, 0, 0)));
  options.moves = {{42, Eigen::Vector3d::Zero()}};
  EXPECT_STATUS_CODE(makeSequence(options, 8).status(), StatusCode::kNotFound);
}

TEST(SynthSequenceTest, WritesTheTumLayoutByteIdenticallyPerSeed) {
  semmap::testing::TempDir dir;
  const fs::path a = dir.path() / "a", b = dir.path() / "b", c = dir.path() / "c";
  auto seq = makeSequence(smallOptions(), 31);
  auto other = makeSequence(smallOptions(), 32);
  ASSERT_OK(seq.status());
  ASSERT_OK(other.status());
  auto summary = writeSequence(*seq, a.string());
  ASSERT_OK(summary.status());
  EXPECT_EQ(summary->frames, 4u);
  EXPECT_GT(summary->valid_depth_fraction, 0.5);
  EXPECT_LT(summary->valid_depth_fraction, 1.0);
  ASSERT_OK(writeSequence(*seq, b.string()).status());
  ASSERT_OK(writeSequence(*other, c.string()).status());
  for (const char* f : {"rgb.txt", "depth.txt", "groundtruth.txt", "label.txt", "instance.txt",
                        "classes.txt", "objects.json", "objects.csv"}) {
    EXPECT_TRUE(fs::exists(a / f)) << f;
  }
  const auto ta = tree(a), tb = tree(b), tc = tree(c);
  EXPECT_GE(ta.size(), 4u * 4u + 8u);
  EXPECT_EQ(ta, tb);
  EXPECT_NE(ta.at("objects.json"), tc.at("objects.json"));
  EXPECT_NE(ta.at("groundtruth.txt"), tc.at("groundtruth.txt"));
  // Writing into a non-empty directory needs overwrite.
  EXPECT_FALSE(writeSequence(*seq, a.string()).isOk());
  EXPECT_OK(writeSequence(*seq, a.string(), true).status());
}

TEST(SynthSequenceTest, WrittenSequenceReadsBackThroughOpenDataset) {
  semmap::testing::TempDir dir;
  auto seq = makeSequence(smallOptions(3), 12);
  ASSERT_OK(seq.status());
  ASSERT_OK(writeSequence(*seq, dir.path().string(), true).status());
  auto source = openDataset(dir.path().string(), DatasetOptions{});
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 3u);
  ASSERT_TRUE((*source)->classTable().has_value());
  EXPECT_EQ(*(*source)->classTable(), classTable());
  for (std::size_t i = 0; i < 3; ++i) {
    auto read = (*source)->read(i);
    auto truth = seq->render(i);
    ASSERT_OK(read.status());
    ASSERT_OK(truth.status());
    EXPECT_EQ(cv::norm(read->color, truth->color, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(read->labels, truth->labels, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(read->instances, truth->instances, cv::NORM_INF), 0.0);
    cv::Mat valid_read = read->depth_m > 0, valid_truth = truth->depth_m > 0;
    EXPECT_EQ(cv::countNonZero(valid_read != valid_truth), 0);
    EXPECT_LE(cv::norm(read->depth_m, truth->depth_m, cv::NORM_INF), 0.5 / 5000.0 + 1e-6);
    ASSERT_TRUE(read->T_W_C.has_value());
    EXPECT_LT(translationDistanceM(*read->T_W_C, seq->T_W_C[i]), 1e-5);
  }
  auto objects = readObjectsCsv((dir.path() / "objects.csv").string());
  ASSERT_OK(objects.status());
  EXPECT_EQ(objects->size(), seq->scene.objects.size());
}

}  // namespace
}  // namespace semmap::synth
