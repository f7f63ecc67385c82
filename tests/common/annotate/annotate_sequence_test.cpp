// The annotation tool on a synthetic posed sequence with exact ground
// truth: a short script re-applied on every frame, both propagations, the
// batch writer's output read back by the dataset reader, and bad input.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "semmap/annotate/annotator.h"
#include "semmap/annotate/batch.h"
#include "semmap/annotate/operation_script.h"
#include "semmap/synth/sequence.h"
#include "testing/test_util.h"

namespace semmap::annotate {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 24;
const std::vector<std::size_t> kScriptImages{0, 8, 16};

synth::SyntheticSequence makeSynth() {
  synth::SequenceOptions o;
  o.width_px = 320;
  o.height_px = 240;
  o.scene.num_objects = 3;
  o.trajectory.kind = synth::TrajectoryKind::kHandheld;
  o.trajectory.num_frames = kFrames;
  o.trajectory.arc_deg = 120.0;
  auto seq = synth::makeSequence(o, 7);
  EXPECT_TRUE(seq.isOk()) << seq.status().toString();
  return std::move(*seq);
}

/// The pixel deepest inside `mask` (largest distance to its border), as a
/// user would click the middle of an object; nullopt for an empty mask.
std::optional<Eigen::Vector2i> interior(const cv::Mat& mask) {
  if (cv::countNonZero(mask) == 0) return std::nullopt;
  cv::Mat dist;
  cv::distanceTransform(mask, dist, cv::DIST_L2, 3);
  cv::Point best;
  cv::minMaxLoc(dist, nullptr, nullptr, nullptr, &best);
  return Eigen::Vector2i(best.x, best.y);
}

/// The script a user would make from what they see on three images: one
/// plane extraction on the table top, then per object a depth grow on the
/// image where it shows best and its class (7 operations). Seeds come from
/// the ground truth only the way a user's eye would pick them.
std::vector<Operation> userScript(const synth::SyntheticSequence& seq,
                                  const std::vector<RgbdFrame>& frames) {
  std::vector<Operation> ops;
  const RgbdFrame& f0 = frames[kScriptImages[0]];
  const double top_z = seq.scene.table.top_z_m;
  cv::Mat table(f0.depth_m.size(), CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < f0.height(); ++v)
    for (int u = 0; u < f0.width(); ++u) {
      const float d = f0.depth_m.at<float>(v, u);
      if (!(d > 0.0f) || f0.labels.at<std::uint16_t>(v, u) != 0) continue;
      const Eigen::Vector3d p = *f0.T_W_C * f0.camera.backProject(u, v, d);
      if (std::abs(p.z() - top_z) < 0.005) table.at<std::uint8_t>(v, u) = 255;
    }
  Operation plane;
  plane.image = kScriptImages[0];
  plane.tool = Tool::kExtractPlane;
  plane.target = Target::kBackground;
  plane.seed_px = *interior(table);
  plane.plane_distance_m = 0.025f;
  plane.plane_angle_deg = 30.0f;
  plane.normal_block_px = 9;  // the thesis's 25 at 640x480 spans whole objects at 320x240
  ops.push_back(plane);
  for (const synth::SceneObject& obj : seq.scene.objects) {
    std::size_t best_image = kScriptImages[0];
    int best_pixels = -1;
    for (std::size_t i : kScriptImages) {
      const int n = cv::countNonZero(frames[i].instances == obj.instance_id);
      if (n > best_pixels) best_pixels = n, best_image = i;
    }
    cv::Mat mask =
        (frames[best_image].instances == obj.instance_id) & (frames[best_image].depth_m > 0);
    const auto seed = interior(mask);
    if (!seed) continue;
    Operation grow;
    grow.image = best_image;
    grow.tool = Tool::kDepthGrow;
    grow.target = Target::kForeground;
    grow.seed_px = *seed;
    grow.depth_low_m = 0.15f;
    grow.depth_high_m = 0.15f;
    grow.depth_step_m = 0.015f;
    ops.push_back(grow);
    Operation assign;
    assign.image = best_image;
    assign.tool = Tool::kAssignClass;
    assign.class_id = obj.class_id;
    ops.push_back(assign);
  }
  return ops;
}

struct Figures {
  SegmentationReport report;
  std::vector<OutcomeCounts> outcomes;
};

Figures evaluate(const Annotator& a, const std::vector<RgbdFrame>& frames) {
  ConfusionMatrix m(a.classes().size());
  Figures f;
  f.outcomes.assign(a.operations().size(), OutcomeCounts{});
  for (std::size_t i = 0; i < frames.size(); ++i) {
    auto r = a.annotate(frames[i], i);
    EXPECT_TRUE(r.isOk()) << r.status().toString();
    if (!r.isOk()) continue;
    EXPECT_OK(m.accumulate(frames[i].labels, r->labels));
    for (std::size_t k = 0; k < r->outcomes.size(); ++k) ++f.outcomes[k][int(r->outcomes[k])];
  }
  f.report = strictReport(m, a.classes());
  std::printf("%s", confusionToCsv(m, a.classes()).c_str());
  return f;
}

class SyntheticSequenceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sequence_ = new synth::SyntheticSequence(makeSynth());
    auto frames = synth::renderAll(*sequence_);
    ASSERT_TRUE(frames.isOk());
    frames_ = new std::vector<RgbdFrame>(std::move(*frames));
  }
  static void TearDownTestSuite() {
    delete frames_;
    delete sequence_;
  }
  static synth::SyntheticSequence* sequence_;
  static std::vector<RgbdFrame>* frames_;
};
synth::SyntheticSequence* SyntheticSequenceTest::sequence_ = nullptr;
std::vector<RgbdFrame>* SyntheticSequenceTest::frames_ = nullptr;

TEST_F(SyntheticSequenceTest, ShortScriptLabelsEveryFrameWithHighIoU) {
  const auto source = synth::makeFrameSource(*sequence_);
  const std::vector<Operation> ops = userScript(*sequence_, *frames_);
  ASSERT_LE(ops.size(), 10u);
  ASSERT_GE(ops.size(), 5u);
  auto a = Annotator::create(*source, synth::classTable());
  ASSERT_TRUE(a.isOk());
  ASSERT_OK((*a)->setOperations(ops));
  const Figures seeds = evaluate(**a, *frames_);
  std::printf("seed propagation: mean VOC accuracy (IoU) %.3f without background, %.3f with\n",
              seeds.report.without_background.accuracy, seeds.report.with_background.accuracy);
  for (const ClassMetrics& c : seeds.report.classes)
    std::printf("  %-10s IoU %.3f\n", c.name.c_str(), c.accuracy);
  for (std::size_t k = 0; k < ops.size(); ++k) {
    std::printf("  op %zu %-13s applied on %zu/%d frames\n", k,
                std::string(toString(ops[k].tool)).c_str(), seeds.outcomes[k][0], kFrames);
  }
  EXPECT_GE(seeds.report.with_background.accuracy, 0.90);
  EXPECT_GE(seeds.report.without_background.accuracy, 0.90);
  // The op was re-applied on most frames, and each skip has a reason.
  for (std::size_t k = 0; k < ops.size(); ++k) {
    std::size_t total = 0;
    for (std::size_t n : seeds.outcomes[k]) total += n;
    EXPECT_EQ(total, static_cast<std::size_t>(kFrames));
  }

  // Through the map: the three annotated images' labels carried by voxels.
  AnnotatorOptions mo;
  mo.propagation = Propagation::kMap;
  mo.map_voxel_size_m = 0.01;
  auto m = Annotator::create(*source, synth::classTable(), mo);
  ASSERT_TRUE(m.isOk());
  ASSERT_OK((*m)->setOperations(ops));
  const Figures map = evaluate(**m, *frames_);
  std::printf("map propagation: %.3f without background, %.3f with, coverage %.3f\n",
              map.report.without_background.accuracy, map.report.with_background.accuracy,
              map.report.coverage);
  // Objects come out well; the room behind them, which no annotated image
  // saw, stays unlabelled (coverage), so with background it is worse.
  EXPECT_GE(map.report.without_background.accuracy, 0.80);
  EXPECT_LT(map.report.coverage, 0.9);
  mo.propagation = Propagation::kSeedsThenMap;
  auto both = Annotator::create(*source, synth::classTable(), mo);
  ASSERT_TRUE(both.isOk());
  ASSERT_OK((*both)->setOperations(ops));
  const Figures b = evaluate(**both, *frames_);
  std::printf("seeds then map: %.3f without background, %.3f with\n",
              b.report.without_background.accuracy, b.report.with_background.accuracy);
  EXPECT_GE(b.report.without_background.accuracy, 0.90);
}

TEST_F(SyntheticSequenceTest, BatchWritesTheDatasetLayoutThatTheReaderReadsBack) {
  testing::TempDir tmp;
  const std::string data = tmp.file("seq"), out = tmp.file("annotated");
  ASSERT_TRUE(synth::writeSequence(*sequence_, data).isOk());
  auto source = openDataset(data);
  ASSERT_TRUE(source.isOk());
  const std::vector<Operation> ops = userScript(*sequence_, *frames_);
  auto a = Annotator::create(**source, *(*source)->classTable());
  ASSERT_TRUE(a.isOk());
  ASSERT_OK((*a)->setOperations(ops));
  BatchOptions bo;
  bo.evaluate = true;
  std::size_t calls = 0;
  bo.progress = [&](std::size_t done, std::size_t total) {
    ++calls;
    EXPECT_LE(done, total);
  };
  auto summary = annotateSequence(**a, out, bo);
  ASSERT_TRUE(summary.isOk()) << summary.status().toString();
  EXPECT_EQ(calls, static_cast<std::size_t>(kFrames));
  EXPECT_EQ(summary->frames_evaluated, static_cast<std::size_t>(kFrames));
  ASSERT_TRUE(summary->confusion);
  EXPECT_GE(strictReport(*summary->confusion, *(*source)->classTable()).without_background.accuracy,
            0.90);
  EXPECT_TRUE(fs::exists(fs::path(out) / "classes.txt"));
  EXPECT_TRUE(fs::exists(fs::path(out) / "label.txt"));
  EXPECT_TRUE(fs::exists(fs::path(out) / "instance.txt"));
  for (const auto& e : fs::directory_iterator(tmp.path()))
    EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos);
  // `semmap train --data seq --labels annotated` reads exactly these.
  DatasetOptions options;
  options.labels_dir = out;
  auto back = openDataset(data, options);
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  for (std::size_t i : {std::size_t{0}, std::size_t{5}, std::size_t{kFrames - 1}}) {
    auto f = (*back)->read(i);
    ASSERT_TRUE(f.isOk());
    auto expected = (*a)->annotate(i);
    ASSERT_TRUE(expected.isOk());
    EXPECT_EQ(cv::countNonZero(f->labels != expected->labels), 0) << i;
    EXPECT_EQ(cv::countNonZero(f->instances != expected->instances), 0) << i;
    EXPECT_GT(cv::countNonZero(f->instances), 0);
  }
  // A second run into the same folder needs overwrite.
  EXPECT_STATUS_CODE(annotateSequence(**a, out, {}).status(), StatusCode::kAlreadyExists);
}

TEST_F(SyntheticSequenceTest, AFailedRunLeavesNoLabelFiles) {
  testing::TempDir tmp;
  const std::string data = tmp.file("seq"), out = tmp.file("annotated");
  ASSERT_TRUE(synth::writeSequence(*sequence_, data).isOk());
  auto source = openDataset(data);
  ASSERT_TRUE(source.isOk());
  auto a = Annotator::create(**source, *(*source)->classTable());
  ASSERT_TRUE(a.isOk());
  ASSERT_OK((*a)->setOperations(userScript(*sequence_, *frames_)));
  // A frame goes bad after the sequence was opened: the run fails there.
  std::string victim;
  for (const auto& e : fs::directory_iterator(fs::path(data) / "depth")) victim = e.path().string();
  { std::ofstream(victim, std::ios::trunc) << "not a png"; }
  BatchOptions bo;
  bo.threads = 1;
  auto summary = annotateSequence(**a, out, bo);
  ASSERT_FALSE(summary.isOk());
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(tmp.path()))
    EXPECT_EQ(e.path().filename().string().find(".partial"), std::string::npos) << e.path();
  // An existing output folder survives a failed overwrite untouched.
  fs::create_directories(out);
  { std::ofstream(fs::path(out) / "keep.txt") << "x"; }
  bo.overwrite = true;
  EXPECT_FALSE(annotateSequence(**a, out, bo).isOk());
  EXPECT_TRUE(fs::exists(fs::path(out) / "keep.txt"));
}

TEST_F(SyntheticSequenceTest, BadOperationsAndSequencesWithoutPosesAreClearErrors) {
  const auto source = synth::makeFrameSource(*sequence_);
  auto a = Annotator::create(*source, synth::classTable());
  ASSERT_TRUE(a.isOk());
  Operation op;
  op.tool = Tool::kDepthGrow;
  op.image = kFrames + 3;
  Status s = (*a)->setOperations({op});
  EXPECT_STATUS_CODE(s, StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("operation 0 (depth_grow): image"), std::string::npos) << s.message();
  op.image = 1;
  op.seed_px = {320, 10};
  s = (*a)->setOperations({Operation{}, op});
  EXPECT_NE(s.message().find("operation 1 (depth_grow): seed [320, 10] is outside"),
            std::string::npos)
      << s.message();
  op.seed_px = {10, 10};
  op.tool = Tool::kAssignClass;
  op.class_id = 9;
  s = (*a)->setOperations({op});
  EXPECT_NE(s.message().find("class 9"), std::string::npos) << s.message();
  EXPECT_TRUE((*a)->operations().empty());  // nothing half-applied

  testing::TempDir tmp;
  const std::string data = tmp.file("seq");
  ASSERT_TRUE(synth::writeSequence(*sequence_, data).isOk());
  fs::remove(fs::path(data) / "groundtruth.txt");
  auto unposed = openDataset(data);
  ASSERT_TRUE(unposed.isOk());
  auto none = Annotator::create(**unposed, synth::classTable());
  ASSERT_FALSE(none.isOk());
  EXPECT_STATUS_CODE(none.status(), StatusCode::kFailedPrecondition);
  EXPECT_NE(none.status().message().find("no camera poses"), std::string::npos);
}

}  // namespace
}  // namespace semmap::annotate
