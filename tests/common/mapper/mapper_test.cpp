#include "semmap/mapper/mapper.h"

#include <cstring>
#include <future>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "common/forest/forest_test_util.h"
#include "common/forest/random_forest_gen.h"
#include "semmap/core/check.h"
#include "semmap/forest/feature_image.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

constexpr int kClasses = 4;

// Small posed frames (160x120) looking along +z from a few poses.
std::vector<RgbdFrame> posedFrames(int count) {
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < count; ++i) {
    RgbdFrame f = testing::toyFrame(160, 120, 30 + static_cast<std::uint64_t>(i));
    f.T_W_C = Eigen::Isometry3d(Eigen::Translation3d(0.02 * i, -0.01 * i, 0.0));
    frames.push_back(std::move(f));
  }
  return frames;
}

std::shared_ptr<const FastLabeller> labellerFor(const RgbdFrame& sample) {
  auto image = FeatureImage::create(sample);
  SEMMAP_CHECK(image.isOk()) << image.status().toString();
  testing::RandomForestSpec spec;
  spec.num_classes = kClasses;
  spec.seed = 3;
  auto forest = testing::makeRandomForest(spec, {&*image});
  SEMMAP_CHECK(forest.isOk()) << forest.status().toString();
  auto labeller =
      FastLabeller::create(std::make_shared<const RandomForest>(std::move(forest).value()));
  SEMMAP_CHECK(labeller.isOk()) << labeller.status().toString();
  return std::make_shared<const FastLabeller>(std::move(labeller).value());
}

SemanticMap emptyMap(const ClassTable& classes) {
  MapOptions options;
  options.voxel_size_m = 0.05;
  auto map = SemanticMap::create(options, classes);
  SEMMAP_CHECK(map.isOk()) << map.status().toString();
  return std::move(map).value();
}

bool sameBytes(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(Mapper, LabelIsTheLabellersOutputWithArgmaxConfidenceAndPrior) {
  const std::vector<RgbdFrame> frames = posedFrames(1);
  const auto labeller = labellerFor(frames[0]);
  const Mapper mapper(emptyMap(labeller->forest().classes()), labeller);
  auto labelling = mapper.label(frames[0]);
  ASSERT_OK(labelling.status());
  auto direct = labeller->label(frames[0]);
  ASSERT_OK(direct.status());
  EXPECT_TRUE(sameBytes(labelling->probabilities, direct->probabilities));
  EXPECT_EQ(cv::countNonZero(labelling->labels != direct->labels), 0);
  EXPECT_EQ(labelling->prior, labeller->forest().prior());
  ASSERT_OK(labelling->validate());
  int predicted = 0;
  for (int y = 0; y < labelling->height; ++y) {
    for (int x = 0; x < labelling->width; ++x) {
      const bool has_depth = frames[0].depth_m.at<float>(y, x) > 0.0f;
      ASSERT_EQ(labelling->hasPrediction(x, y), has_depth) << x << "," << y;
      if (!has_depth) continue;
      ++predicted;
      const float* p = labelling->pixel(x, y);
      const std::uint16_t best = labelling->labels.at<std::uint16_t>(y, x);
      for (int c = 0; c < kClasses; ++c) ASSERT_LE(p[c], p[best]);
      EXPECT_EQ(labelling->confidence.at<float>(y, x), p[best]);
    }
  }
  EXPECT_GT(predicted, 0);

  FastLabellerOptions strided = labeller->options();
  strided.stride = 4;
  auto coarse = mapper.label(frames[0], strided);
  ASSERT_OK(coarse.status());
  EXPECT_FALSE(sameBytes(coarse->probabilities, labelling->probabilities));
  strided.stride = 0;
  EXPECT_STATUS_CODE(mapper.label(frames[0], strided).status(), StatusCode::kInvalidArgument);
}

TEST(Mapper, FuseOfItsLabellingIsTheMapsIntegration) {
  const std::vector<RgbdFrame> frames = posedFrames(3);
  const auto labeller = labellerFor(frames[0]);
  Mapper mapper(emptyMap(labeller->forest().classes()), labeller);
  SemanticMap reference = emptyMap(labeller->forest().classes());
  for (const RgbdFrame& frame : frames) {
    auto labelling = mapper.label(frame);
    ASSERT_OK(labelling.status());
    IntegrationStats stats;
    ASSERT_OK(mapper.fuse(frame, *labelling, &stats));
    EXPECT_GT(stats.points_integrated, 0u);
    auto direct = labeller->label(frame);
    ASSERT_OK(direct.status());
    ASSERT_OK(reference.integrate(frame, *direct));
  }
  EXPECT_GT(mapper.map().counts().occupied_voxels, 0u);
  EXPECT_EQ(mapper.map().serialize(), reference.serialize());
}

// Issue 14 overlaps the stages across frames: labelling frame N+1 while
// frame N fuses must give the map the sequential order gives.
TEST(Mapper, LabellingTheNextFrameWhileFusingGivesTheSameMap) {
  const std::vector<RgbdFrame> frames = posedFrames(4);
  const auto labeller = labellerFor(frames[0]);
  Mapper sequential(emptyMap(labeller->forest().classes()), labeller);
  for (const RgbdFrame& frame : frames) {
    auto labelling = sequential.label(frame);
    ASSERT_OK(labelling.status());
    ASSERT_OK(sequential.fuse(frame, *labelling));
  }
  Mapper pipelined(emptyMap(labeller->forest().classes()), labeller);
  auto current = pipelined.label(frames[0]);
  ASSERT_OK(current.status());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    std::future<Result<ClassProbabilityImage>> next;
    if (i + 1 < frames.size()) {
      next = std::async(std::launch::async,
                        [&pipelined, &frames, i] { return pipelined.label(frames[i + 1]); });
    }
    ASSERT_OK(pipelined.fuse(frames[i], *current));
    if (next.valid()) {
      current = next.get();
      ASSERT_OK(current.status());
    }
  }
  EXPECT_EQ(pipelined.map().serialize(), sequential.map().serialize());
}

TEST(Mapper, WithoutALabellerItFusesLabellingsMadeElsewhere) {
  const std::vector<RgbdFrame> frames = posedFrames(1);
  const auto labeller = labellerFor(frames[0]);
  Mapper mapper(emptyMap(labeller->forest().classes()));
  EXPECT_EQ(mapper.labeller(), nullptr);
  EXPECT_STATUS_CODE(mapper.label(frames[0]).status(), StatusCode::kFailedPrecondition);
  auto labelling = labeller->label(frames[0]);
  ASSERT_OK(labelling.status());
  ASSERT_OK(mapper.fuse(frames[0], *labelling));
  EXPECT_GT(mapper.map().counts().occupied_voxels, 0u);
  RgbdFrame unposed = frames[0];
  unposed.T_W_C.reset();
  EXPECT_STATUS_CODE(mapper.fuse(unposed, *labelling), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap
