#include <cmath>

#include <gtest/gtest.h>

#include "forest_test_util.h"
#include "semmap/forest/forest_labeller.h"
#include "semmap/forest/forest_trainer.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

using internal::correctedLeafDistribution;
using internal::entropyBits;
using internal::informationGain;
using testing::randomFrame;
using testing::smallTrainOptions;
using testing::toyClasses;
using testing::toyFrame;

TEST(InformationGainTest, HandComputedSplits) {
  EXPECT_NEAR(entropyBits({1, 1}, {}), 1.0, 1e-12);
  EXPECT_NEAR(entropyBits({5, 5, 5, 5}, {}), 2.0, 1e-12);
  EXPECT_NEAR(entropyBits({7, 0}, {}), 0.0, 1e-12);
  EXPECT_NEAR(entropyBits({0, 0}, {}), 0.0, 1e-12);
  // A perfect split of two balanced classes gains one bit.
  EXPECT_NEAR(informationGain({4, 4}, {4, 0}, {}), 1.0, 1e-12);
  // [3,1] -> [2,0] | [1,1]: H = 0.811278, gain = H - 0.5*0 - 0.5*1.
  const double h31 = -(0.75 * std::log2(0.75) + 0.25 * std::log2(0.25));
  EXPECT_NEAR(informationGain({3, 1}, {2, 0}, {}), h31 - 0.5, 1e-12);
  EXPECT_NEAR(h31, 0.811278, 1e-6);
  // A split that keeps proportions gains nothing.
  EXPECT_NEAR(informationGain({4, 2}, {2, 1}, {}), 0.0, 1e-12);
  // Inverse-frequency weights make [3,1] look balanced: weighted [4,4].
  EXPECT_NEAR(entropyBits({3, 1}, {4.0 / 3.0, 4.0}), 1.0, 1e-12);
  // Weighted gain of [3,1] -> [3,0] | [0,1]: weighted [4,0] | [0,4].
  EXPECT_NEAR(informationGain({3, 1}, {3, 0}, {4.0 / 3.0, 4.0}), 1.0, 1e-12);
}

TEST(LeafPriorTest, MatchesHandComputation) {
  // p(c|l,Q) = [0.6, 0.2, 0.2]; times pi/p(c|Q) = [1.6, 0.4, 0.4]
  // gives [0.96, 0.08, 0.08], normalised by 1.12.
  const std::vector<float> p =
      correctedLeafDistribution({6, 2, 2}, {0.5, 0.25, 0.25}, {0.8, 0.1, 0.1});
  ASSERT_EQ(p.size(), 3u);
  EXPECT_NEAR(p[0], 0.96 / 1.12, 1e-6);
  EXPECT_NEAR(p[1], 0.08 / 1.12, 1e-6);
  EXPECT_NEAR(p[2], 0.08 / 1.12, 1e-6);
  // Prior equal to the sample frequency: no change.
  const std::vector<float> q =
      correctedLeafDistribution({6, 2, 2}, {0.5, 0.25, 0.25}, {0.5, 0.25, 0.25});
  EXPECT_NEAR(q[0], 0.6, 1e-6);
  // A class missing from the tree's sample gets 0.
  const std::vector<float> r =
      correctedLeafDistribution({3, 1, 0}, {0.5, 0.5, 0.0}, {0.4, 0.4, 0.2});
  EXPECT_NEAR(r[0], 0.75, 1e-6);
  EXPECT_NEAR(r[2], 0.0, 1e-9);
}

std::vector<RgbdFrame> toyFrames(int n, std::uint64_t seed0, int w = 48, int h = 36) {
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < n; ++i)
    frames.push_back(toyFrame(w, h, seed0 + static_cast<std::uint64_t>(i)));
  return frames;
}

void expectSameModel(const RandomForest& a, const RandomForest& b) {
  EXPECT_EQ(a.trees(), b.trees());
  EXPECT_EQ(a.prior(), b.prior());
  EXPECT_EQ(a.trainingStats().num_samples, b.trainingStats().num_samples);
}

TEST(TrainerTest, DeterministicForASeedWhateverTheThreadCount) {
  TrainOptions o = smallTrainOptions();
  o.trees.seed = 7;
  o.threads = 1;
  auto a = trainForest(trainingDataFromFrames(toyFrames(6, 100), toyClasses(3)), o);
  ASSERT_OK(a.status());
  o.threads = 2;
  auto b = trainForest(trainingDataFromFrames(toyFrames(6, 100), toyClasses(3)), o);
  ASSERT_OK(b.status());
  expectSameModel(*a, *b);
  o.threads = 3;
  auto c = trainForest(trainingDataFromFrames(toyFrames(6, 100), toyClasses(3)), o);
  ASSERT_OK(c.status());
  expectSameModel(*a, *c);
  o.trees.seed = 8;
  auto d = trainForest(trainingDataFromFrames(toyFrames(6, 100), toyClasses(3)), o);
  ASSERT_OK(d.status());
  EXPECT_NE(a->trees(), d->trees());
}

TEST(TrainerTest, GrowsValidTreesAndRespectsLimits) {
  TrainOptions o = smallTrainOptions();
  o.trees.max_depth = 3;
  auto f = trainForest(trainingDataFromFrames(toyFrames(4, 1), toyClasses(3)), o);
  ASSERT_OK(f.status());
  EXPECT_EQ(f->numTrees(), 2);
  for (const auto& t : f->trees()) {
    EXPECT_LE(t.depth(), 3);
    EXPECT_GT(t.numNodes(), 1) << "the toy data is separable, the root must split";
  }
  // p(c|D) of the toy data: every valid labelled pixel counts.
  double sum = 0.0;
  for (float p : f->prior()) sum += p;
  EXPECT_NEAR(sum, 1.0, 1e-5);
  EXPECT_GT(f->prior()[0], f->prior()[2]);

  o.trees.min_support = 100000;  // root below support: one leaf per tree
  auto g = trainForest(trainingDataFromFrames(toyFrames(4, 1), toyClasses(3)), o);
  ASSERT_OK(g.status());
  for (const auto& t : g->trees()) EXPECT_EQ(t.numNodes(), 1);
}

TEST(TrainerTest, EvenSamplingDrawsTheSameCountPerClass) {
  TrainOptions o = smallTrainOptions();
  o.trees.num_trees = 1;
  o.trees.pixels_per_image = 90;
  o.trees.min_support = 100000;
  o.trees.prior = PriorMode::kNone;
  auto f = trainForest(trainingDataFromFrames(toyFrames(1, 5), toyClasses(3)), o);
  ASSERT_OK(f.status());
  EXPECT_EQ(f->trainingStats().num_samples, 90u);
  // The single leaf holds the sample histogram: 30 per class.
  const float* p = f->leafDistribution(0, 0);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(p[c], 1.0 / 3.0, 1e-6);
  o.trees.sampling = SamplingMode::kUneven;
  auto g = trainForest(trainingDataFromFrames(toyFrames(1, 5), toyClasses(3)), o);
  ASSERT_OK(g.status());
  EXPECT_GT(g->leafDistribution(0, 0)[0], 0.5f)
      << "uniform sampling follows the background-heavy image";
}

/// A plane at 2 m with 2 cm bumps (class 1), uniform grey, and a third of
/// the pixels without depth, so nearly every node subset holds a feature
/// value with an invalid probe (±kInvalidProbeValue). Only centimetre depth
/// differences separate the classes.
RgbdFrame bumpFrame(int w, int h, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  RgbdFrame f = testing::randomFrame(w, h, 2, seed);
  const int ox = static_cast<int>(rng() % 6), oy = static_cast<int>(rng() % 6);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool bump = ((x + ox) / 6 + (y + oy) / 6) % 3 == 0;
      f.color.at<cv::Vec3b>(y, x) = cv::Vec3b(128, 128, 128);
      f.depth_m.at<float>(y, x) = (rng() % 3) == 0 ? 0.0f : (bump ? 1.98f : 2.0f);
      f.labels.at<std::uint16_t>(y, x) = bump ? 1 : 0;
    }
  }
  return f;
}

TEST(TrainerTest, ThresholdsFollowRealValuesNotTheInvalidMarker) {
  TrainOptions o = smallTrainOptions();
  o.features.families = FeatureFamilies::kDepth;
  o.trees.num_trees = 1;
  o.trees.max_depth = 10;
  o.trees.prior = PriorMode::kUniform;
  std::vector<RgbdFrame> frames;
  for (std::uint64_t s = 0; s < 4; ++s) frames.push_back(bumpFrame(48, 36, 300 + s));
  auto f = trainForest(trainingDataFromFrames(frames, toyClasses(2)), o);
  ASSERT_OK(f.status());
  auto forest = std::make_shared<const RandomForest>(std::move(f).value());
  const RgbdFrame test = bumpFrame(48, 36, 777);
  auto out = ForestLabeller(forest).label(test);
  ASSERT_OK(out.status());
  int correct = 0, valid = 0;
  for (int y = 0; y < 36; ++y) {
    for (int x = 0; x < 48; ++x) {
      if (!(test.depth_m.at<float>(y, x) > 0.0f)) continue;
      ++valid;
      correct += out->labels.at<std::uint16_t>(y, x) == test.labels.at<std::uint16_t>(y, x) ? 1 : 0;
    }
  }
  // Thresholds drawn over a range stretched to ±1000 by invalid probes
  // almost never fall between 0 and 2 cm, and the tree then cannot beat
  // the one-class guess (about 0.67 here).
  EXPECT_GT(static_cast<double>(correct) / valid, 0.8)
      << "measured 0.864 (0.631 with the marker in the range)";
}

TEST(TrainerTest, RejectsBadInput) {
  TrainOptions o = smallTrainOptions();
  o.trees.num_trees = 5;
  EXPECT_STATUS_CODE(
      trainForest(trainingDataFromFrames(toyFrames(2, 1), toyClasses(3)), o).status(),
      StatusCode::kInvalidArgument);
  o = smallTrainOptions();
  auto frames = toyFrames(2, 1);
  frames[1].labels.at<std::uint16_t>(3, 4) = 9;
  const Status s = trainForest(trainingDataFromFrames(frames, toyClasses(3)), o).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("label 9"), std::string::npos) << s.message();
  frames = toyFrames(2, 1);
  frames[0].labels = cv::Mat();
  EXPECT_STATUS_CODE(trainForest(trainingDataFromFrames(frames, toyClasses(3)), o).status(),
                     StatusCode::kInvalidArgument);
  o.trees.max_depth = 99;
  EXPECT_STATUS_CODE(o.validate(), StatusCode::kInvalidArgument);
}

TEST(LabellerTest, DistributionsAreNormalisedAndThreadIndependent) {
  TrainOptions o = smallTrainOptions();
  auto f = trainForest(trainingDataFromFrames(toyFrames(6, 100), toyClasses(3)), o);
  ASSERT_OK(f.status());
  auto forest = std::make_shared<const RandomForest>(std::move(f).value());
  const RgbdFrame test = toyFrame(48, 36, 999);
  LabellerOptions one;
  one.threads = 1;
  LabellerOptions two;
  two.threads = 2;
  auto a = ForestLabeller(forest, one).label(test);
  auto b = ForestLabeller(forest, two).label(test);
  ASSERT_OK(a.status());
  ASSERT_OK(b.status());
  EXPECT_EQ(a->probabilities, b->probabilities);
  int correct = 0, valid = 0;
  for (int y = 0; y < 36; ++y) {
    for (int x = 0; x < 48; ++x) {
      const bool has_depth = test.depth_m.at<float>(y, x) > 0.0f;
      EXPECT_EQ(a->hasPrediction(x, y), has_depth);
      if (!has_depth) {
        EXPECT_EQ(a->confidence.at<float>(y, x), 0.0f);
        continue;
      }
      double sum = 0.0;
      for (int c = 0; c < 3; ++c) sum += a->pixel(x, y)[c];
      EXPECT_NEAR(sum, 1.0, 1e-5);
      ++valid;
      correct += a->labels.at<std::uint16_t>(y, x) == test.labels.at<std::uint16_t>(y, x) ? 1 : 0;
    }
  }
  EXPECT_GT(static_cast<double>(correct) / valid, 0.9)
      << "the toy classes are separable by colour and depth";
}

}  // namespace
}  // namespace semmap
