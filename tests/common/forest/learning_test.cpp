// The learning test: a small forest trained on generated tabletop scenes
// must label frames of other scenes (other seeds) well, and colour+depth
// must beat colour only (synthetic objects share colour distributions, so
// shape is what separates them). The setup and the figures it asserts are
// in docs/forest.md ("Learning test").
#include <cstdio>

#include <gtest/gtest.h>

#include "common/forest/forest_test_util.h"
#include "semmap/eval/segmentation_metrics.h"
#include "semmap/forest/forest_labeller.h"
#include "semmap/forest/forest_trainer.h"
#include "semmap/synth/scene.h"
#include "semmap/synth/sequence.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

constexpr int kWidth = 320;
constexpr int kHeight = 240;
constexpr int kFramesPerSeed = 3;
// Measured values are in docs/forest.md; the bounds sit within 0.1 of them.
// Training and labelling are deterministic, so the figures are exact for a
// build: colour+depth 0.282 with / 0.135 without background, colour only
// 0.179 / 0.043 (depth only, not run here: 0.363 / 0.226). Before
// thresholds ignored the invalid-probe marker (docs/forest.md, "Threshold
// range") colour+depth reached only 0.219 / 0.066.
constexpr double kMinAccuracyWithBackground = 0.2;
constexpr double kMinAccuracyWithoutBackground = 0.05;
// Measured margins: 0.103 with, 0.092 without background.
constexpr double kMinDepthMargin = 0.05;

std::vector<RgbdFrame> framesOf(std::uint64_t seed) {
  synth::SequenceOptions o;
  o.width_px = kWidth;
  o.height_px = kHeight;
  o.trajectory.num_frames = kFramesPerSeed;
  // Closer than the default orbit, so the objects cover enough pixels at this size.
  o.trajectory.radius_m = 0.7;
  o.trajectory.height_above_target_m = 0.35;
  auto seq = synth::makeSequence(o, seed);
  EXPECT_TRUE(seq.isOk()) << seq.status();
  if (!seq.isOk()) return {};
  auto frames = synth::renderAll(*seq);
  EXPECT_TRUE(frames.isOk()) << frames.status();
  return frames.isOk() ? *frames : std::vector<RgbdFrame>{};
}

TrainOptions learningOptions(FeatureFamilies families) {
  TrainOptions o = testing::quickTrainOptions(3, 1000, 200, 14);
  o.features.families = families;
  o.features.max_offset = 20;  // px*m; objects are ~10 px wide at 320x240
  o.features.max_region = 8;
  o.trees.prior = PriorMode::kDataset;
  o.trees.seed = 11;
  return o;
}

SegmentationReport evaluate(const RandomForest& forest, const std::vector<RgbdFrame>& test) {
  auto shared = std::make_shared<const RandomForest>(forest);
  ForestLabeller labeller(shared);
  ConfusionMatrix m(forest.numClasses());
  for (const RgbdFrame& f : test) {
    auto out = labeller.label(f);
    EXPECT_TRUE(out.isOk()) << out.status();
    if (out.isOk()) EXPECT_OK(m.accumulate(f.labels, out->labels, f.name));
  }
  return computeReport(m, forest.classes());
}

TEST(ForestLearningTest, LearnsSyntheticScenesAndDepthHelps) {
  std::vector<RgbdFrame> train;
  for (std::uint64_t seed : {101u, 102u, 103u, 104u, 105u, 106u, 107u, 108u, 109u, 110u}) {
    auto f = framesOf(seed);
    train.insert(train.end(), f.begin(), f.end());
  }
  std::vector<RgbdFrame> test;
  for (std::uint64_t seed : {201u, 202u, 203u, 204u}) {
    auto f = framesOf(seed);
    test.insert(test.end(), f.begin(), f.end());
  }
  ASSERT_EQ(train.size(), 10u * kFramesPerSeed);
  ASSERT_EQ(test.size(), 4u * kFramesPerSeed);

  auto both = trainForest(trainingDataFromFrames(train, synth::classTable()),
                          learningOptions(FeatureFamilies::kColorAndDepth));
  ASSERT_OK(both.status());
  auto color = trainForest(trainingDataFromFrames(train, synth::classTable()),
                           learningOptions(FeatureFamilies::kColor));
  ASSERT_OK(color.status());
  const SegmentationReport rb = evaluate(*both, test);
  const SegmentationReport rc = evaluate(*color, test);
  std::printf(
      "colour+depth: mean accuracy %.3f without background, %.3f with; colour only: %.3f / %.3f\n",
      rb.without_background.accuracy, rb.with_background.accuracy, rc.without_background.accuracy,
      rc.with_background.accuracy);
  EXPECT_GE(rb.with_background.accuracy, kMinAccuracyWithBackground);
  EXPECT_GE(rb.without_background.accuracy, kMinAccuracyWithoutBackground);
  EXPECT_GE(rb.without_background.accuracy - rc.without_background.accuracy, kMinDepthMargin);
  EXPECT_GE(rb.with_background.accuracy - rc.with_background.accuracy, kMinDepthMargin);
  EXPECT_NEAR(rb.coverage, 1.0, 1e-9)
      << "every pixel with ground truth has depth in synthetic frames";
}

}  // namespace
}  // namespace semmap
