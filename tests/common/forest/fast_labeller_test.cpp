#include "semmap/forest/fast_labeller.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include "common/forest/forest_test_util.h"
#include "common/forest/geometry_test.h"
#include "common/forest/random_forest_gen.h"
#include "semmap/core/check.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/forest/forest_labeller.h"
#include "semmap/forest/forest_trainer.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

using testing::makeRandomForest;
using testing::RandomForestSpec;

FeatureImage featureImage(const RgbdFrame& frame) {
  auto image = FeatureImage::create(frame);
  SEMMAP_CHECK(image.isOk()) << image.status().toString();
  return std::move(image).value();
}

std::shared_ptr<const RandomForest> randomForest(const RandomForestSpec& spec,
                                                 const std::vector<const FeatureImage*>& samples) {
  auto forest = makeRandomForest(spec, samples);
  SEMMAP_CHECK(forest.isOk()) << forest.status().toString();
  return std::make_shared<const RandomForest>(std::move(forest).value());
}

FastLabeller fastLabeller(std::shared_ptr<const RandomForest> forest,
                          FastLabellerOptions options = {}) {
  auto labeller = FastLabeller::create(std::move(forest), options);
  SEMMAP_CHECK(labeller.isOk()) << labeller.status().toString();
  return std::move(labeller).value();
}

// Bit-exact comparison: probabilities and confidences compared as bytes.
void expectIdentical(const ClassProbabilityImage& expected, const ClassProbabilityImage& actual,
                     const std::string& what) {
  ASSERT_EQ(expected.width, actual.width) << what;
  ASSERT_EQ(expected.height, actual.height) << what;
  ASSERT_EQ(expected.num_classes, actual.num_classes) << what;
  ASSERT_EQ(expected.probabilities.size(), actual.probabilities.size()) << what;
  int mismatches = 0;
  for (int y = 0; y < expected.height; ++y) {
    for (int x = 0; x < expected.width; ++x) {
      const bool same_label =
          expected.labels.at<std::uint16_t>(y, x) == actual.labels.at<std::uint16_t>(y, x);
      const float ce = expected.confidence.at<float>(y, x);
      const float ca = actual.confidence.at<float>(y, x);
      const bool same_dist =
          std::memcmp(expected.pixel(x, y), actual.pixel(x, y),
                      sizeof(float) * static_cast<std::size_t>(expected.num_classes)) == 0;
      if (!same_label || std::memcmp(&ce, &ca, sizeof(float)) != 0 || !same_dist) {
        if (++mismatches <= 5) {
          ADD_FAILURE() << what << ": pixel (" << x << ", " << y << ") label "
                        << expected.labels.at<std::uint16_t>(y, x) << " vs "
                        << actual.labels.at<std::uint16_t>(y, x) << ", confidence " << ce << " vs "
                        << ca;
        }
      }
    }
  }
  EXPECT_EQ(mismatches, 0) << what;
}

ClassProbabilityImage reference(std::shared_ptr<const RandomForest> forest,
                                const FeatureImage& image) {
  return ForestLabeller(std::move(forest), LabellerOptions{}).label(image);
}

// Random forests of every shape on noise and structured frames, including
// odd sizes, single rows/columns and unnormalised features.
TEST(FastLabeller, MatchesReferenceOnRandomForestsAndFrames) {
  struct Case {
    int w, h;
    bool toy;
    RandomForestSpec spec;
  };
  std::vector<Case> cases;
  const int sizes[][2] = {{80, 60}, {37, 23}, {1, 1}, {3, 50}, {64, 1}, {96, 72}};
  std::uint64_t seed = 11;
  for (const auto& size : sizes) {
    for (bool normalized : {true, false}) {
      for (bool toy : {false, true}) {
        Case c{size[0], size[1], toy, {}};
        c.spec.seed = seed++;
        c.spec.num_trees = 1 + static_cast<int>(seed % 5);
        c.spec.max_depth = 4 + static_cast<int>(seed % 9);
        c.spec.num_classes = 2 + static_cast<int>(seed % 8);
        c.spec.depth_normalized = normalized;
        c.spec.max_offset = normalized ? 70 : 40;
        c.spec.max_region = normalized ? 30 : 12;
        cases.push_back(c);
      }
    }
  }
  for (const Case& c : cases) {
    const RgbdFrame frame = c.toy && c.w >= 4 && c.h >= 4
                                ? testing::toyFrame(c.w, c.h, c.spec.seed)
                                : testing::randomFrame(c.w, c.h, 3, c.spec.seed);
    const FeatureImage image = featureImage(frame);
    bool any_valid = false;
    for (int y = 0; y < image.height(); ++y)
      for (int x = 0; x < image.width(); ++x) any_valid |= image.depthAt(x, y) > 0.0f;
    if (!any_valid) continue;
    const auto forest = randomForest(c.spec, {&image});
    const std::string what =
        std::to_string(c.w) + "x" + std::to_string(c.h) + " seed " + std::to_string(c.spec.seed);
    expectIdentical(reference(forest, image), fastLabeller(forest).label(image), what);
  }
}

// Huge unnormalised colour boxes on a bright image push colour sums past
// 2^24, where float sums stop being exact (the scalar fallback lanes).
TEST(FastLabeller, MatchesReferenceWithHugeColourRegions) {
  RgbdFrame frame = testing::randomFrame(320, 240, 3, 5);
  frame.color.setTo(cv::Scalar(250, 250, 250));
  const FeatureImage image = featureImage(frame);
  const auto forest = randomForest(
      {.max_depth = 6, .depth_normalized = false, .max_offset = 60, .max_region = 320, .seed = 99},
      {&image});
  // The test is only meaningful if some box is large enough.
  bool big = false;
  for (const DecisionTree& tree : forest->trees())
    for (const ForestNode& n : tree.nodes)
      big |= !n.isLeaf() && n.feature.kind == FeatureKind::kColorRegion &&
             n.feature.wu * n.feature.hu > 70000;
  ASSERT_TRUE(big);
  expectIdentical(reference(forest, image), fastLabeller(forest).label(image),
                  "huge colour regions");
}

TEST(FastLabeller, MatchesReferenceOnTrainedForest) {
  std::vector<RgbdFrame> train;
  for (std::uint64_t s = 1; s <= 4; ++s) train.push_back(testing::toyFrame(64, 48, s));
  TrainOptions options = testing::smallTrainOptions();
  options.trees.num_trees = 3;
  auto trained =
      trainForest(trainingDataFromFrames(std::move(train), testing::toyClasses(3)), options);
  ASSERT_TRUE(trained.isOk()) << trained.status().toString();
  const auto forest = std::make_shared<const RandomForest>(std::move(trained).value());
  const FastLabeller fast = fastLabeller(forest);
  for (std::uint64_t s = 100; s < 104; ++s) {
    const FeatureImage image = featureImage(testing::toyFrame(64, 48, s));
    expectIdentical(reference(forest, image), fast.label(image),
                    "trained, frame seed " + std::to_string(s));
  }
}

// The geometric kinds (issue 23): random forests over all eight kinds on
// posed frames with every geometry plane, on every compiled target, both
// gather paths, normalised and not, at strides 1 (against the reference)
// and 2 (against the baseline path).
TEST(FastLabeller, GeometricKindsMatchReferenceBitForBit) {
  std::vector<RgbdFrame> frames = {testing::floorFrame(0.2, 1.7, 0.5, 70, 90, 60, 75),
                                   testing::floorFrame(0.0, 1.2, 0.3, 10, 60, 30, 90)};
  RgbdFrame noisy = testing::randomFrame(160, 120, 3, 8);
  noisy.camera = testing::geometryCamera();
  noisy.T_W_C = frames[0].T_W_C;
  frames.push_back(noisy);
  GeometrySpec spec;
  spec.planes = kGeometryNormalCamera | kGeometryNormalWorld | kGeometryHeight | kGeometryVariation;
  std::uint64_t seed = 300;
  int geometric_nodes = 0;
  const std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
  for (const RgbdFrame& frame : frames) {
    auto image = FeatureImage::create(frame, spec);
    ASSERT_OK(image.status());
    for (bool normalized : {true, false}) {
      RandomForestSpec rs;
      rs.geometric = true;
      rs.seed = seed++;
      rs.depth_normalized = normalized;
      rs.max_offset = normalized ? 70 : 40;
      rs.max_depth = 9;
      const auto forest = randomForest(rs, {&*image});
      for (const DecisionTree& tree : forest->trees())
        for (const ForestNode& n : tree.nodes)
          geometric_nodes += !n.isLeaf() && isGeometricKind(n.feature.kind) ? 1 : 0;
      EXPECT_EQ(forest->geometryPlanes(), spec.planes);
      const ClassProbabilityImage expected = reference(forest, *image);
      const std::string what = frame.name + " seed " + std::to_string(rs.seed);
      for (std::int64_t target : targets) {
        hwy::SetSupportedTargetsForTest(target);
        for (GatherPath gather : {GatherPath::kHardware, GatherPath::kScalarLoads}) {
          FastLabellerOptions options;
          options.gather = gather;
          expectIdentical(expected, fastLabeller(forest, options).label(*image),
                          what + " " + FastLabeller::simdTargetName());
        }
      }
      hwy::SetSupportedTargetsForTest(0);
      FastLabellerOptions strided;
      strided.stride = 2;
      auto fast2 = fastLabeller(forest, strided).label(*image, strided);
      strided.simd = SimdPath::kBaseline;
      auto base2 = fastLabeller(forest, strided).label(*image, strided);
      ASSERT_OK(fast2.status());
      ASSERT_OK(base2.status());
      expectIdentical(*base2, *fast2, what + " stride 2");
      // From the frame: the labeller computes the planes itself.
      auto from_frame = fastLabeller(forest).label(frame);
      ASSERT_OK(from_frame.status());
      expectIdentical(expected, *from_frame, what + " from the frame");
    }
  }
  EXPECT_GT(geometric_nodes, 100) << "the forests must exercise the new kinds";
}

// A forest with world-frame features refuses a pose-less frame with a clear
// error; one with camera-frame features only labels it; a colour+depth
// forest never computes geometry (a frame without a usable camera works).
TEST(FastLabeller, PoseLessFramesAndGeometryCost) {
  RgbdFrame frame = testing::floorFrame(0.2, 1.7, 0.5, 70, 90, 60, 75);
  GeometrySpec all;
  all.planes = kGeometryNormalCamera | kGeometryNormalWorld | kGeometryHeight | kGeometryVariation;
  auto image = FeatureImage::create(frame, all);
  ASSERT_OK(image.status());
  RandomForestSpec rs;
  rs.geometric = true;
  rs.seed = 77;
  const auto world_forest = randomForest(rs, {&*image});
  ASSERT_NE(world_forest->geometryPlanes() & kGeometryWorldFrame, 0u);
  RgbdFrame unposed = frame;
  unposed.T_W_C.reset();
  auto refused = fastLabeller(world_forest).label(unposed);
  ASSERT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("no pose"), std::string::npos) << refused.status();
  auto refused_ref = ForestLabeller(world_forest).label(unposed);
  EXPECT_EQ(refused_ref.status().code(), StatusCode::kInvalidArgument);
  // A feature image without the planes is refused by the checked entry point.
  const FeatureImage plain = featureImage(frame);
  EXPECT_STATUS_CODE(fastLabeller(world_forest).label(plain, FastLabellerOptions{}).status(),
                     StatusCode::kInvalidArgument);

  // Camera-frame geometric kinds only: rewrite the world kinds as camera ones.
  std::vector<DecisionTree> trees = world_forest->trees();
  for (DecisionTree& tree : trees) {
    for (ForestNode& n : tree.nodes) {
      if (n.isLeaf()) continue;
      if (n.feature.kind == FeatureKind::kWorldNormalPoint)
        n.feature.kind = FeatureKind::kNormalPoint;
      if (n.feature.kind == FeatureKind::kHeightPoint)
        n.feature.kind = FeatureKind::kCurvaturePoint;
    }
  }
  auto camera_only = RandomForest::create(
      world_forest->classes(), world_forest->prior(), world_forest->featureParams(),
      world_forest->trainingParams(), world_forest->trainingStats(), std::move(trees));
  ASSERT_OK(camera_only.status());
  const auto camera_forest = std::make_shared<const RandomForest>(std::move(camera_only).value());
  EXPECT_EQ(camera_forest->geometryPlanes() & kGeometryWorldFrame, 0u);
  auto labelled = fastLabeller(camera_forest).label(unposed);
  ASSERT_OK(labelled.status());
  auto labelled_ref = ForestLabeller(camera_forest).label(unposed);
  ASSERT_OK(labelled_ref.status());
  expectIdentical(*labelled_ref, *labelled, "camera-frame kinds on a pose-less frame");

  // The thesis's kinds: no geometry, so no camera is needed at all.
  RandomForestSpec thesis;
  thesis.seed = 78;
  const auto thesis_forest = randomForest(thesis, {&plain});
  EXPECT_EQ(thesis_forest->geometryPlanes(), 0u);
  unposed.camera = PinholeCamera{};
  auto thesis_labelled = fastLabeller(thesis_forest).label(unposed);
  ASSERT_OK(thesis_labelled.status());
  expectIdentical(reference(thesis_forest, plain), *thesis_labelled, "thesis kinds");
}

// A trained forest with every family on posed frames uses the new kinds and
// labels like the reference.
TEST(FastLabeller, TrainedGeometricForestMatchesReference) {
  std::vector<RgbdFrame> train;
  for (int k = 0; k < 4; ++k)
    train.push_back(testing::floorFrame(0.1 * k, 1.5 + 0.1 * k, 0.3 + 0.1 * k, 20 + 10 * k,
                                        70 + 10 * k, 30, 80));
  TrainOptions options = testing::smallTrainOptions();
  options.trees.num_trees = 2;
  options.features.families =
      parseFeatureFamilies("both,normal,world-normal,height,curvature").value();
  options.features.normals.block_px = 7;
  auto trained = trainForest(trainingDataFromFrames(train, testing::toyClasses(2)), options);
  ASSERT_OK(trained.status());
  const auto forest = std::make_shared<const RandomForest>(std::move(trained).value());
  EXPECT_NE(forest->geometryPlanes(), 0u) << "a box on a floor is a height split";
  for (const RgbdFrame& frame : train) {
    auto image = FeatureImage::create(frame, forest->geometrySpec());
    ASSERT_OK(image.status());
    expectIdentical(reference(forest, *image), fastLabeller(forest).label(*image), "trained");
  }
}

// Every instruction set Highway compiled and this CPU supports, one at a
// time (AVX-512 off means the AVX2 / SSE4 paths a smaller machine takes).
TEST(FastLabeller, EveryCompiledTargetMatchesReference) {
  const FeatureImage image = featureImage(testing::toyFrame(72, 54, 3));
  const auto forest = randomForest({.max_depth = 10, .seed = 5}, {&image});
  const ClassProbabilityImage expected = reference(forest, image);
  std::set<std::string> names;
  const std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
  for (std::int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    const std::string name = FastLabeller::simdTargetName();
    EXPECT_EQ(name, hwy::TargetName(target));
    names.insert(name);
    // Gather instructions and scalar loads, whichever this CPU prefers.
    for (GatherPath gather : {GatherPath::kHardware, GatherPath::kScalarLoads}) {
      FastLabellerOptions options;
      options.gather = gather;
      expectIdentical(expected, fastLabeller(forest, options).label(image),
                      "target " + name + (gather == GatherPath::kHardware ? " gathers" : " loads"));
    }
  }
  hwy::SetSupportedTargetsForTest(0);
  EXPECT_EQ(names.size(), targets.size());
  // x86-64 always has at least the portable baseline and SSSE3.
  EXPECT_GE(names.size(), 2u);
}

// Depth-region splits at and next to exact ties, where the scalar-load
// path's division-free decision must hand over to the reference's own
// operations (docs/labelling.md, "Exactness"): thresholds equal to a
// feature value at a real pixel and one float step either side of it, zero
// on a frame of flat patches (equal means, u − v = 0 exactly) with holes
// (boxes without valid depth read 1000 on both sides), and the invalid
// value's differences ±(1000 − d). Every compiled target, both probe paths.
TEST(FastLabeller, DepthRegionTiesMatchReference) {
  RgbdFrame frame = testing::randomFrame(96, 72, 3, 21);
  for (int y = 0; y < frame.depth_m.rows; ++y) {
    for (int x = 0; x < frame.depth_m.cols; ++x) {
      float& d = frame.depth_m.at<float>(y, x);
      const bool hole = (x / 12 + y / 9) % 5 == 0;  // whole boxes without depth
      if (hole)
        d = 0.0f;
      else if (d > 0.0f && (x / 24 + y / 18) % 2 == 0)
        d = 1.25f;  // flat patches
    }
  }
  const FeatureImage image = featureImage(frame);
  RandomForestSpec spec;
  spec.seed = 23;
  spec.max_depth = 9;
  spec.leaf_probability = 0.05;
  spec.max_region = 12;
  const auto random = randomForest(spec, {&image});
  std::vector<DecisionTree> trees = random->trees();
  std::mt19937_64 rng(5);
  std::vector<std::pair<int, int>> valid;
  for (int y = 0; y < image.height(); ++y)
    for (int x = 0; x < image.width(); ++x)
      if (image.depthAt(x, y) > 0.0f) valid.emplace_back(x, y);
  ASSERT_FALSE(valid.empty());
  for (DecisionTree& tree : trees) {
    for (ForestNode& node : tree.nodes) {
      if (node.isLeaf()) continue;
      node.feature.kind = FeatureKind::kDepthRegion;
      const auto [x, y] = valid[rng() % valid.size()];
      const float value =
          evaluateFeature(image, node.feature, x, y, featureScale(image.depthAt(x, y), true));
      switch (rng() % 6) {
        case 0:
          node.threshold = value;
          break;
        case 1:
          node.threshold = std::nextafter(value, std::numeric_limits<float>::infinity());
          break;
        case 2:
          node.threshold = std::nextafter(value, -std::numeric_limits<float>::infinity());
          break;
        case 3:
          node.threshold = 0.0f;
          break;
        case 4:
          node.threshold = kInvalidProbeValue - 1.25f;
          break;
        default:
          node.threshold = 1.25f - kInvalidProbeValue;
          break;
      }
    }
  }
  auto ties =
      RandomForest::create(random->classes(), random->prior(), random->featureParams(),
                           random->trainingParams(), random->trainingStats(), std::move(trees));
  ASSERT_TRUE(ties.isOk()) << ties.status().toString();
  const auto forest = std::make_shared<const RandomForest>(std::move(ties).value());
  const ClassProbabilityImage expected = reference(forest, image);
  for (std::int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    for (GatherPath gather : {GatherPath::kHardware, GatherPath::kScalarLoads}) {
      FastLabellerOptions options;
      options.gather = gather;
      expectIdentical(expected, fastLabeller(forest, options).label(image),
                      std::string("ties, target ") + hwy::TargetName(target) +
                          (gather == GatherPath::kHardware ? " gathers" : " loads"));
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

TEST(FastLabeller, WithoutAvx512MatchesReference) {
  const FeatureImage image = featureImage(testing::toyFrame(72, 54, 4));
  const auto forest = randomForest({.seed = 6}, {&image});
  hwy::DisableTargets(HWY_AVX3 | HWY_AVX3_DL);
  const std::string name = FastLabeller::simdTargetName();
  const ClassProbabilityImage actual = fastLabeller(forest).label(image);
  hwy::DisableTargets(0);
  EXPECT_EQ(name.find("AVX3"), std::string::npos) << name;
  expectIdentical(reference(forest, image), actual, "without AVX-512 (" + name + ")");
}

TEST(FastLabeller, ForcedBaselinePathMatchesReference) {
  const FeatureImage image = featureImage(testing::randomFrame(90, 70, 3, 8));
  const auto forest = randomForest({.max_depth = 12, .seed = 7}, {&image});
  FastLabellerOptions options;
  options.simd = SimdPath::kBaseline;
  EXPECT_EQ(FastLabeller::simdTargetName(SimdPath::kBaseline), hwy::TargetName(HWY_STATIC_TARGET));
  expectIdentical(reference(forest, image), fastLabeller(forest, options).label(image), "baseline");
}

TEST(FastLabeller, OutputDoesNotDependOnThreadsOrBands) {
  const FeatureImage image = featureImage(testing::toyFrame(100, 77, 9));
  const auto forest = randomForest({.seed = 8}, {&image});
  const ClassProbabilityImage expected = reference(forest, image);
  for (int threads : {1, 2, 3}) {
    for (int band : {1, 5, 200}) {
      FastLabellerOptions options;
      options.threads = threads;
      options.rows_per_band = band;
      expectIdentical(expected, fastLabeller(forest, options).label(image),
                      std::to_string(threads) + " threads, bands of " + std::to_string(band));
    }
  }
}

// A stream reuses the pooled buffers and recycled outputs: frame after
// frame, of changing sizes, strides and thread counts, from a FeatureImage
// or an RgbdFrame, each result is the one a fresh labeller gives (stale
// predictions of an earlier frame never survive).
TEST(FastLabeller, ReusedBuffersGiveFreshResults) {
  const RgbdFrame big = testing::toyFrame(90, 70, 21);
  const RgbdFrame other = testing::toyFrame(90, 70, 22);
  RgbdFrame holes = testing::toyFrame(90, 70, 23);
  holes.depth_m(cv::Rect(10, 5, 60, 40)).setTo(0.0f);  // pixels that had predictions lose them
  const RgbdFrame small = testing::toyFrame(41, 29, 24);
  const FeatureImage big_image = featureImage(big);
  const auto forest = randomForest({.max_depth = 9, .seed = 31}, {&big_image});
  const FastLabeller stream = fastLabeller(forest);
  const FastLabeller shared_pool = stream;  // copies share the pool
  int step = 0;
  const std::vector<const RgbdFrame*> sequence = {&big, &other, &holes, &small,
                                                  &big, &holes, &other};
  for (const RgbdFrame* frame : sequence) {
    for (int stride : {1, 2, 3}) {
      FastLabellerOptions options;
      options.stride = stride;
      options.threads = 1 + step % 2;
      const std::string what = "step " + std::to_string(step) + " stride " + std::to_string(stride);
      const ClassProbabilityImage fresh = fastLabeller(forest, options).label(featureImage(*frame));
      const FastLabeller& labeller = step % 2 == 0 ? stream : shared_pool;
      auto from_frame = labeller.label(*frame, options);
      ASSERT_TRUE(from_frame.isOk()) << from_frame.status().toString();
      expectIdentical(fresh, *from_frame, what + " (frame)");
      labeller.recycle(std::move(from_frame).value());
      auto from_image = labeller.label(featureImage(*frame), options);
      ASSERT_TRUE(from_image.isOk());
      expectIdentical(fresh, *from_image, what + " (image)");
      if (stride != 2) labeller.recycle(std::move(from_image).value());  // and some are kept
      ++step;
    }
  }
  // An output whose Mats are still shared is not written into again.
  ClassProbabilityImage kept = stream.label(featureImage(big));
  const cv::Mat labels_view = kept.labels;
  const cv::Mat before = labels_view.clone();
  stream.recycle(std::move(kept));
  (void)stream.label(featureImage(holes));
  EXPECT_EQ(cv::countNonZero(labels_view != before), 0);
}

// A FeatureImage rebuilt in place equals a fresh one, across sizes.
TEST(FeatureImage, AssignInPlaceEqualsCreate) {
  FeatureImage reused;
  for (int seed : {1, 2, 3}) {
    const RgbdFrame frame = testing::toyFrame(seed == 2 ? 33 : 64, seed == 2 ? 20 : 48, seed);
    ASSERT_TRUE(reused.assign(frame).isOk());
    const FeatureImage fresh = featureImage(frame);
    ASSERT_EQ(reused.width(), fresh.width());
    ASSERT_EQ(reused.height(), fresh.height());
    const std::size_t pixels = static_cast<std::size_t>(fresh.width()) * fresh.height();
    EXPECT_EQ(std::memcmp(reused.lab(), fresh.lab(), pixels * 3), 0);
    EXPECT_EQ(std::memcmp(reused.depth(), fresh.depth(), pixels * sizeof(float)), 0);
    EXPECT_EQ(std::memcmp(reused.integral(), fresh.integral(),
                          (pixels + fresh.width() + fresh.height() + 1) * sizeof(IntegralCell)),
              0);
  }
  RgbdFrame bad = testing::toyFrame(10, 10, 4);
  bad.depth_m = cv::Mat(5, 5, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_FALSE(reused.assign(bad).isOk());
  EXPECT_TRUE(reused.empty());
}

TEST(FastLabeller, StrideLabelsGridExactlyAndBlendsTheRest) {
  RgbdFrame frame = testing::toyFrame(83, 61, 12);
  // A block whose grid pixels all lack depth while the others keep it:
  // those pixels must be labelled directly.
  for (int y = 20; y < 40; ++y)
    for (int x = 20; x < 40; ++x)
      if (x % 3 == 0 || y % 3 == 0) frame.depth_m.at<float>(y, x) = 0.0f;
  const FeatureImage image = featureImage(frame);
  const auto forest = randomForest({.num_classes = 4, .seed = 21}, {&image});
  const ClassProbabilityImage expected = reference(forest, image);
  for (int k : {2, 3, 5}) {
    FastLabellerOptions options;
    options.stride = k;
    const ClassProbabilityImage out = fastLabeller(forest, options).label(image);
    int blended = 0;
    int direct = 0;
    for (int y = 0; y < image.height(); ++y) {
      for (int x = 0; x < image.width(); ++x) {
        const bool valid = image.depthAt(x, y) > 0.0f;
        ASSERT_EQ(out.hasPrediction(x, y), valid) << "k " << k << " at " << x << "," << y;
        if (!valid) continue;
        const float* p = out.pixel(x, y);
        double sum = 0.0;
        for (int c = 0; c < out.num_classes; ++c) sum += p[c];
        EXPECT_NEAR(sum, 1.0, 1e-5);
        const bool on_grid = x % k == 0 && y % k == 0;
        // The documented blend, in double: bilinear weights of the grid
        // neighbours that exist and have depth, renormalised.
        const int gx = x - x % k;
        const int gy = y - y % k;
        const double fx = gx + k < image.width() ? static_cast<double>(x - gx) / k : 0.0;
        const double fy = gy + k < image.height() ? static_cast<double>(y - gy) / k : 0.0;
        std::vector<double> blend(static_cast<std::size_t>(out.num_classes), 0.0);
        double total = 0.0;
        for (int j = 0; j < 4; ++j) {
          const int nx = gx + (j % 2) * k;
          const int ny = gy + (j / 2) * k;
          const double wgt = (j % 2 ? fx : 1.0 - fx) * (j / 2 ? fy : 1.0 - fy);
          if (wgt <= 0.0 || nx >= image.width() || ny >= image.height() ||
              !(image.depthAt(nx, ny) > 0.0f))
            continue;
          for (int c = 0; c < out.num_classes; ++c)
            blend[static_cast<std::size_t>(c)] += wgt * expected.pixel(nx, ny)[c];
          total += wgt;
        }
        if (on_grid || total <= 0.0) {
          // Grid pixels and pixels without labelled neighbours: the reference.
          ++direct;
          EXPECT_EQ(std::memcmp(p, expected.pixel(x, y), sizeof(float) * out.num_classes), 0)
              << "k " << k << " at " << x << "," << y;
        } else {
          ++blended;
          for (int c = 0; c < out.num_classes; ++c) {
            EXPECT_NEAR(p[c], blend[static_cast<std::size_t>(c)] / total, 1e-6)
                << "k " << k << " at " << x << "," << y;
          }
        }
        EXPECT_EQ(out.confidence.at<float>(y, x), p[out.labels.at<std::uint16_t>(y, x)]);
      }
    }
    EXPECT_GT(blended, 0);
    EXPECT_GT(direct, 0);
  }
}

TEST(FastLabeller, BilinearWeightsOnAStraightLine) {
  // One split on the query pixel's own lightness: columns 0–3 dark
  // (class 0), 4–8 bright (class 1); stride 4 labels columns 0, 4 and 8.
  RgbdFrame frame = testing::randomFrame(9, 3, 2, 1);
  frame.depth_m.setTo(cv::Scalar(1.0f));
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 9; ++x)
      frame.color.at<cv::Vec3b>(y, x) = x < 4 ? cv::Vec3b(0, 0, 0) : cv::Vec3b(255, 255, 255);
  const FeatureImage image = featureImage(frame);
  DecisionTree tree;
  ForestNode root;
  // u probes q itself, v lands far outside the image and reads 1000.
  root.feature.kind = FeatureKind::kColorPoint;
  root.feature.vx = 1000;
  root.threshold = -900.0f;  // L(q) − 1000 ≥ −900 ⇔ L(q) ≥ 100
  root.index = 1;
  tree.nodes = {root, ForestNode::makeLeaf(0), ForestNode::makeLeaf(1)};
  tree.leaf_distributions = {1.0f, 0.0f, 0.0f, 1.0f};
  TreeTrainingParams tp;
  tp.num_trees = 1;
  auto created = RandomForest::create(testing::randomForestClasses(2), {0.5f, 0.5f},
                                      FeatureParams{}, tp, TrainingStats{}, {tree});
  ASSERT_TRUE(created.isOk()) << created.status().toString();
  const auto forest = std::make_shared<const RandomForest>(std::move(created).value());
  FastLabellerOptions options;
  options.stride = 4;
  const ClassProbabilityImage out = fastLabeller(forest, options).label(image);
  // Grid columns 0, 4, 8: class 0, 1, 1. Column 1 lies 1/4 of the way from 0 to 4.
  EXPECT_FLOAT_EQ(out.pixel(1, 0)[1], 0.25f);
  EXPECT_FLOAT_EQ(out.pixel(2, 0)[1], 0.5f);
  EXPECT_FLOAT_EQ(out.pixel(3, 2)[1], 0.75f);
  EXPECT_FLOAT_EQ(out.pixel(6, 1)[1], 1.0f);
  EXPECT_EQ(out.labels.at<std::uint16_t>(0, 1), 0);
  EXPECT_EQ(out.labels.at<std::uint16_t>(0, 3), 1);
}

TEST(FastLabeller, RejectsBadOptionsAndInputs) {
  const FeatureImage image = featureImage(testing::randomFrame(8, 8, 2, 1));
  const auto forest = randomForest(RandomForestSpec{}, {&image});
  using Edit = void (*)(FastLabellerOptions&);
  for (Edit bad : std::initializer_list<Edit>{
           [](FastLabellerOptions& o) { o.stride = 0; },
           [](FastLabellerOptions& o) { o.stride = 17; },
           [](FastLabellerOptions& o) { o.threads = -1; },
           [](FastLabellerOptions& o) { o.rows_per_band = 0; },
           [](FastLabellerOptions& o) { o.simd = static_cast<SimdPath>(7); },
           [](FastLabellerOptions& o) { o.gather = static_cast<GatherPath>(9); }}) {
    FastLabellerOptions o;
    bad(o);
    EXPECT_STATUS_CODE(o.validate(), StatusCode::kInvalidArgument);
    EXPECT_STATUS_CODE(FastLabeller::create(forest, o).status(), StatusCode::kInvalidArgument);
    EXPECT_STATUS_CODE(fastLabeller(forest).label(image, o).status(), StatusCode::kInvalidArgument);
  }
  EXPECT_STATUS_CODE(FastLabeller::create(nullptr).status(), StatusCode::kInvalidArgument);
  RgbdFrame no_depth = testing::randomFrame(8, 8, 2, 1);
  no_depth.depth_m = cv::Mat();
  EXPECT_STATUS_CODE(fastLabeller(forest).label(no_depth).status(), StatusCode::kInvalidArgument);
}

TEST(CompiledForest, BreadthFirstSelfLoopingLayout) {
  const FeatureImage image = featureImage(testing::toyFrame(40, 30, 2));
  const auto forest = randomForest({.num_trees = 2, .max_depth = 6}, {&image});
  auto compiled = CompiledForest::compile(*forest);
  ASSERT_TRUE(compiled.isOk());
  const auto& nodes = compiled->nodes();
  std::size_t total = 0;
  for (const DecisionTree& t : forest->trees()) total += t.nodes.size();
  ASSERT_EQ(nodes.size(), total);
  EXPECT_EQ(compiled->maxDepth(), 6);
  for (int t = 0; t < compiled->numTrees(); ++t) {
    const std::uint32_t begin = compiled->roots()[static_cast<std::size_t>(t)];
    const std::uint32_t end = t + 1 < compiled->numTrees()
                                  ? compiled->roots()[static_cast<std::size_t>(t) + 1]
                                  : static_cast<std::uint32_t>(nodes.size());
    // Breadth-first: children in increasing order of their parents.
    std::uint32_t last_child = begin;
    for (std::uint32_t i = begin; i < end; ++i) {
      const auto& n = nodes[i];
      if (n.meta & CompiledForest::kLeafFlag) {
        EXPECT_EQ(n.child, i);
        EXPECT_TRUE(std::isinf(n.threshold));
        EXPECT_LT(n.leaf * static_cast<std::size_t>(compiled->numClasses()),
                  compiled->distributions().size());
      } else {
        EXPECT_GT(n.child, last_child);
        EXPECT_LT(n.child + 1, end);
        last_child = n.child;
      }
    }
  }
}

// Real Kinect frames (the kitchen, 640×480): random forests whose
// thresholds come from the real images, full depth 14.
TEST(FastLabeller, MatchesReferenceOnRealKitchenFrames) {
  SEMMAP_SKIP_WITHOUT_SHARED_DATA(data);
  DatasetOptions options;
  auto selection = FrameSelection::parse("0,499");
  ASSERT_TRUE(selection.isOk());
  options.frames = *selection;
  auto source = openDataset((data / "7scenes-redkitchen").string(), options);
  ASSERT_TRUE(source.isOk()) << source.status().toString();
  std::vector<FeatureImage> images;
  for (std::size_t i = 0; i < (*source)->size(); ++i) {
    auto frame = (*source)->read(i);
    ASSERT_TRUE(frame.isOk()) << frame.status().toString();
    images.push_back(featureImage(*frame));
  }
  ASSERT_EQ(images.size(), 2u);
  RandomForestSpec spec;
  spec.num_trees = 3;
  spec.max_depth = 14;
  spec.leaf_probability = 0.2;
  for (std::uint64_t seed : {1, 2}) {
    spec.seed = seed;
    const auto forest = randomForest(spec, {&images[0], &images[1]});
    FastLabellerOptions fo;
    fo.threads = 2;
    const FastLabeller fast = fastLabeller(forest, fo);
    for (std::size_t i = 0; i < images.size(); ++i) {
      expectIdentical(reference(forest, images[i]), fast.label(images[i]),
                      "kitchen frame " + std::to_string(i) + " forest " + std::to_string(seed));
    }
  }
}

}  // namespace
}  // namespace semmap
