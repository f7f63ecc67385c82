#include "semmap/map/semantic_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <tuple>
#include <utility>

#include <gtest/gtest.h>

#include "map_test_scene.h"
#include "map_test_util.h"
#include "semmap/map/semantic_octree.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

using testing::mapTestClasses;

// A w×1 frame whose pixels all see (0.01, 0.01, 1.005) closely enough to
// share one 2 cm voxel; the camera looks along +z.
RgbdFrame pointFrame(int w = 1) {
  RgbdFrame frame;
  frame.name = "point";
  frame.camera = *PinholeCamera::create(w, 1, 1000.0, 1000.0, (w - 1) / 2.0, 0.0);
  frame.depth_m = cv::Mat(1, w, CV_32FC1, cv::Scalar(1.005f));
  frame.T_W_C = Eigen::Isometry3d(Eigen::Translation3d(0.01, 0.01, 0.0));
  return frame;
}

ClassProbabilityImage pixels(const std::vector<std::vector<float>>& per_pixel,
                             std::vector<float> prior = {}) {
  const int n = static_cast<int>(per_pixel.front().size());
  ClassProbabilityImage image =
      ClassProbabilityImage::create(static_cast<int>(per_pixel.size()), 1, n);
  for (std::size_t x = 0; x < per_pixel.size(); ++x) {
    for (int c = 0; c < n; ++c)
      image.pixel(static_cast<int>(x), 0)[c] = per_pixel[x][static_cast<std::size_t>(c)];
    image.setPrediction(static_cast<int>(x), 0);
  }
  image.prior = std::move(prior);
  return image;
}

std::vector<float> normalised(std::vector<double> v) {
  double s = 0;
  for (double x : v) s += x;
  std::vector<float> out;
  for (double x : v) out.push_back(static_cast<float>(x / s));
  return out;
}

std::vector<float> voxelAt(const SemanticMap& map, const Eigen::Vector3d& p) {
  const SemanticOcTreeNode* node = map.findVoxel(p);
  if (node == nullptr) return {};
  return map.distribution(*node);
}

void expectNear(const std::vector<float>& a, const std::vector<float>& b, float tol) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], tol) << "class " << i;
}

const Eigen::Vector3d kPoint(0.01, 0.01, 1.005);

// The rules without the evidence cap and with a uniform voxel prior: the
// plain sums of log evidence these tests compute by hand.
MapOptions plainOptions() {
  MapOptions options;
  options.evidence_cap = 0;
  options.voxel_prior = VoxelPrior::kUniform;
  return options;
}

TEST(SemanticMapUpdate, ProperRuleMatchesHandComputation) {
  MapOptions options = plainOptions();
  auto map = SemanticMap::create(options, mapTestClasses(3));
  ASSERT_TRUE(map.isOk());
  const std::vector<float> prior = {0.5f, 0.3f, 0.2f};
  ASSERT_OK(map->integrate(pointFrame(), pixels({{0.6f, 0.3f, 0.1f}}, prior)));
  // Bel ∝ Bel0 · p / π with Bel0 uniform.
  expectNear(voxelAt(*map, kPoint), normalised({0.6 / 0.5, 0.3 / 0.3, 0.1 / 0.2}), 2e-3f);
  ASSERT_OK(map->integrate(pointFrame(), pixels({{0.2f, 0.5f, 0.3f}}, prior)));
  expectNear(voxelAt(*map, kPoint),
             normalised({0.6 * 0.2 / 0.25, 0.3 * 0.5 / 0.09, 0.1 * 0.3 / 0.04}), 2e-3f);
  EXPECT_EQ(map->findVoxel(kPoint)->observationCount(), 2u);
}

// The voxel keeps the running mean of its points (1/32-voxel steps, each
// step q standing for (q + 0.5) / 32), weighted by observations: frames
// under the average model, pixels under the independent one. Offsets chosen
// away from step boundaries.
TEST(SemanticMapUpdate, VoxelsKeepTheMeanOfTheirPoints) {
  for (const ObservationMode model :
       {ObservationMode::kPerFrameAverage, ObservationMode::kIndependent}) {
    SCOPED_TRACE(std::string(toString(model)));
    MapOptions options;
    options.voxel_size_m = 0.02;
    options.observation_mode = model;
    auto map = SemanticMap::create(options, mapTestClasses(2));
    ASSERT_TRUE(map.isOk());
    const Eigen::Vector3d point(0.013, 0.007, 1.0075);  // offsets (0.65, 0.35, 0.375)
    RgbdFrame one = pointFrame();
    one.T_W_C = Eigen::Isometry3d(Eigen::Translation3d(0.013, 0.007, 0.0));
    one.depth_m.setTo(1.0075f);
    ASSERT_OK(map->integrate(one, pixels({{0.6f, 0.4f}})));
    const SemanticOcTreeNode* node = map->findVoxel(point);
    ASSERT_NE(node, nullptr);
    ASSERT_TRUE(node->hasMeanPoint());
    EXPECT_FLOAT_EQ(node->meanOffset(0), 20.5f / 32);
    EXPECT_FLOAT_EQ(node->meanOffset(1), 11.5f / 32);
    EXPECT_FLOAT_EQ(node->meanOffset(2), 12.5f / 32);
    // Three pixels at depth 1.0155 (z offset 0.775), x offsets 0.65 ± 0.05.
    // Average model, one frame each: x → (0.641 + 0.65) / 2 = 0.645 (step
    // 20), z → (0.391 + 0.775) / 2 = 0.583 (step 18). Independent, one
    // pixel each: x → (0.641 + 0.65·3) / 4 = 0.648 (step 20), z → (0.391 +
    // 0.775·3) / 4 = 0.679 (step 21).
    RgbdFrame three = pointFrame(3);
    three.T_W_C = one.T_W_C;
    three.depth_m.setTo(1.0155f);
    ASSERT_OK(map->integrate(three, pixels({{0.6f, 0.4f}, {0.6f, 0.4f}, {0.6f, 0.4f}})));
    node = map->findVoxel(point);
    ASSERT_NE(node, nullptr);
    const bool average = model == ObservationMode::kPerFrameAverage;
    EXPECT_EQ(node->observationCount(), average ? 2u : 4u);
    EXPECT_FLOAT_EQ(node->meanOffset(0), 20.5f / 32);
    EXPECT_FLOAT_EQ(node->meanOffset(1), 11.5f / 32);
    EXPECT_FLOAT_EQ(node->meanOffset(2), (average ? 18.5f : 21.5f) / 32);
  }
}

TEST(SemanticMapUpdate, ThesisRuleMultipliesRawOutputs) {
  MapOptions options;
  options.update_rule = UpdateRule::kThesis;
  auto map = SemanticMap::create(options, mapTestClasses(3));
  ASSERT_TRUE(map.isOk());
  const std::vector<float> prior = {0.5f, 0.3f, 0.2f};
  ASSERT_OK(map->integrate(pointFrame(), pixels({{0.6f, 0.3f, 0.1f}}, prior)));
  ASSERT_OK(map->integrate(pointFrame(), pixels({{0.2f, 0.5f, 0.3f}}, prior)));
  expectNear(voxelAt(*map, kPoint), normalised({0.6 * 0.2, 0.3 * 0.5, 0.1 * 0.3}), 2e-3f);
}

TEST(SemanticMapUpdate, MapPriorIsAppliedOnceAtCreation) {
  MapOptions options;
  options.map_prior = {0.7f, 0.2f, 0.1f};
  auto map = SemanticMap::create(options, mapTestClasses(3));
  ASSERT_TRUE(map.isOk());
  for (int i = 0; i < 3; ++i) ASSERT_OK(map->integrate(pointFrame(), pixels({{0.3f, 0.3f, 0.4f}})));
  // Uniform labeller prior: Bel ∝ Bel0 · p³ (not Bel0³ · p³).
  expectNear(voxelAt(*map, kPoint), normalised({0.7 * 0.027, 0.2 * 0.027, 0.1 * 0.064}), 2e-3f);
}

TEST(SemanticMapUpdate, ObservationModesCombinePixelsOfAFrameDifferently) {
  const std::vector<std::vector<float>> two = {{0.8f, 0.2f}, {0.4f, 0.6f}};
  MapOptions independent;
  independent.observation_mode = ObservationMode::kIndependent;
  auto a = SemanticMap::create(independent, mapTestClasses(2));
  ASSERT_TRUE(a.isOk());
  ASSERT_OK(a->integrate(pointFrame(2), pixels(two)));
  expectNear(voxelAt(*a, kPoint), normalised({0.8 * 0.4, 0.2 * 0.6}), 2e-3f);
  EXPECT_EQ(a->counts().leaf_voxels, 1u) << "both pixels must land in one voxel for this test";
  EXPECT_EQ(a->findVoxel(kPoint)->observationCount(), 2u);

  MapOptions average;
  average.observation_mode = ObservationMode::kPerFrameAverage;
  auto b = SemanticMap::create(average, mapTestClasses(2));
  ASSERT_TRUE(b.isOk());
  ASSERT_OK(b->integrate(pointFrame(2), pixels(two)));
  expectNear(voxelAt(*b, kPoint), normalised({0.6, 0.4}), 2e-3f);
}

// The labeller's prior makes a rare class look unlikely in every single
// output; only dividing it out lets repeated true evidence accumulate.
TEST(SemanticMapUpdate, PriorIsNotCompoundedSoRareClassesSurvive) {
  const std::vector<float> prior = {0.95f, 0.05f};
  // True likelihood ratio 2:1 for the mug; the labeller's posterior is still
  // "background" by argmax: p(mug) = 0.05·2 / (0.05·2 + 0.95).
  const float p_mug = 0.05f * 2.0f / (0.05f * 2.0f + 0.95f);
  for (const UpdateRule rule : {UpdateRule::kProper, UpdateRule::kThesis}) {
    MapOptions options = plainOptions();
    options.update_rule = rule;
    auto map = SemanticMap::create(options, mapTestClasses(2));
    ASSERT_TRUE(map.isOk());
    for (int i = 0; i < 50; ++i)
      ASSERT_OK(map->integrate(pointFrame(), pixels({{1.0f - p_mug, p_mug}}, prior)));
    const std::vector<float> bel = voxelAt(*map, kPoint);
    if (rule == UpdateRule::kProper) {
      EXPECT_GT(bel[1], 0.99f) << "the mug should win under the proper rule";
    } else {
      EXPECT_LT(bel[1], 1e-3f) << "the thesis rule drowns the mug";
    }
  }
}

int framesToFlip(float floor, int evidence_cap = 0) {
  MapOptions options = plainOptions();
  options.log_belief_floor = floor;
  options.evidence_cap = evidence_cap;
  auto map = SemanticMap::create(options, mapTestClasses(2));
  for (int i = 0; i < 60; ++i)
    SEMMAP_CHECK(map->integrate(pointFrame(), pixels({{0.9f, 0.1f}})).isOk());
  for (int i = 1; i <= 100; ++i) {
    SEMMAP_CHECK(map->integrate(pointFrame(), pixels({{0.1f, 0.9f}})).isOk());
    if (map->argmax(*map->findVoxel(kPoint)) == 1) return i;
  }
  return 1000;
}

TEST(SemanticMapUpdate, ClampingLetsAVoxelChangeItsMind) {
  // 60 frames at 9:1 push class 1 131 nats down, i.e. onto any floor; each
  // contrary frame moves the log ratio by ln 9 ≈ 2.2 nats. From the −10
  // floor five frames suffice; from −30 it takes fourteen.
  EXPECT_EQ(framesToFlip(-10.0f), 5);
  EXPECT_EQ(framesToFlip(-30.0f), 14);
  // The price of the evidence cap: the voxel follows its mean evidence, so
  // after 60 agreeing frames it takes 61 contrary ones (symmetric evidence)
  // to change its mind, floor or not.
  EXPECT_NEAR(framesToFlip(-10.0f, 3), 61, 1);
}

// A double-precision replay of the proper rule against the stored int16
// beliefs, plain and with the evidence cap and the labeller's prior (the
// reference keeps Σx and n; the map only its normalised, floored beliefs
// and the count): the quantisation and the cap's incremental form must
// cost no measurable accuracy.
// Every node size (issue 15): class counts 3, 8, 13 and 32 give maps of 4,
// 8, 16 and 32 belief slots, each replayed against the same double
// precision rule.
class QuantisedBeliefs : public ::testing::TestWithParam<int> {};

TEST_P(QuantisedBeliefs, MatchADoubleReference) {
  const int n = GetParam();
  // The floor clips what the capped reference keeps (a separate, intended
  // effect): −10 is far enough for 8 classes, not for 32, where a class a
  // few frames call unlikely sums below it before the cap averages.
  const float floor = n <= 8 ? -10.0f : -20.0f;
  std::vector<float> labeller_prior(n);
  float prior_sum = 0.0f;
  for (int c = 0; c < n; ++c) prior_sum += static_cast<float>(c + n);
  for (int c = 0; c < n; ++c)
    labeller_prior[static_cast<std::size_t>(c)] = static_cast<float>(c + n) / prior_sum;
  for (const int cap : {0, 3, 8}) {
    SCOPED_TRACE("evidence cap " + std::to_string(cap));
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> uni(0.01f, 1.0f);
    MapOptions options;
    options.log_belief_floor = floor;
    options.evidence_cap = cap;
    options.voxel_prior = cap == 0 ? VoxelPrior::kUniform : VoxelPrior::kLabeller;
    const std::vector<float> prior = cap == 0 ? std::vector<float>{} : labeller_prior;
    auto map = SemanticMap::create(options, mapTestClasses(n));
    ASSERT_TRUE(map.isOk());
    EXPECT_EQ(map->beliefSlots(), beliefSlotsFor(n));
    std::vector<double> log_pi(n, std::log(1.0 / n));
    if (!prior.empty()) {
      for (int c = 0; c < n; ++c)
        log_pi[static_cast<std::size_t>(c)] = std::log(prior[static_cast<std::size_t>(c)]);
    }
    std::vector<double> ref(n, std::log(1.0 / n));  // plain: normalised, floored log beliefs
    std::vector<double> sum(n, 0.0);                // capped: Σx
    float worst = 0.0f;
    for (int frame = 1; frame <= 300; ++frame) {
      std::vector<float> p(n);
      float s = 0;
      for (int c = 0; c < n; ++c) s += (p[c] = uni(rng) * (c == 2 ? 1.3f : 1.0f));
      for (float& x : p) x /= s;
      ASSERT_OK(map->integrate(pointFrame(), pixels({p}, prior)));
      std::vector<double> want(n);
      if (cap == 0) {
        double top = -1e300;
        for (int c = 0; c < n; ++c)
          top = std::max(top, ref[c] += std::log(std::max(p[c], 1e-4f)) - log_pi[c]);
        double z = 0;
        for (int c = 0; c < n; ++c) z += std::exp(ref[c] - top);
        for (int c = 0; c < n; ++c)
          ref[c] = std::max(ref[c] - top - std::log(z), static_cast<double>(floor));
        want = ref;
      } else {
        const double scale = std::min(1.0, static_cast<double>(cap) / frame);
        for (int c = 0; c < n; ++c) {
          sum[c] += std::log(std::max(p[c], 1e-4f)) - log_pi[c];
          want[c] = log_pi[c] + scale * sum[c];
        }
      }
      double wz = 0;
      for (int c = 0; c < n; ++c) wz += std::exp(want[c]);
      const std::vector<float> got = voxelAt(*map, kPoint);
      ASSERT_EQ(got.size(), static_cast<std::size_t>(n));
      for (int c = 0; c < n; ++c) {
        worst = std::max(worst, std::abs(got[c] - static_cast<float>(std::exp(want[c]) / wz)));
      }
    }
    // The slots beyond the class count stay unused.
    const SemanticOcTreeNode* node = map->findVoxel(kPoint);
    ASSERT_NE(node, nullptr);
    EXPECT_EQ(map->quantisedLogBeliefs(*node).size(), static_cast<std::size_t>(n));
    RecordProperty(
        "worst_abs_probability_error_classes_" + std::to_string(n) + "_cap_" + std::to_string(cap),
        std::to_string(worst));
    EXPECT_LT(worst, 5e-3f);
  }
}

INSTANTIATE_TEST_SUITE_P(EveryNodeSize, QuantisedBeliefs, ::testing::Values(3, 8, 13, 32),
                         [](const ::testing::TestParamInfo<int>& info) {
                           return std::to_string(info.param) + "_classes_" +
                                  std::to_string(beliefSlotsFor(info.param)) + "_slots";
                         });

// A map takes the smallest node size that holds its classes, and 33
// classes are too many.
TEST(SemanticMapCreate, NodeSizeFollowsTheClassCount) {
  for (const auto& [classes, slots] : std::vector<std::pair<int, int>>{
           {1, 4}, {4, 4}, {5, 8}, {8, 8}, {9, 16}, {16, 16}, {17, 32}, {32, 32}}) {
    auto map = SemanticMap::create({}, mapTestClasses(classes));
    ASSERT_TRUE(map.isOk()) << map.status();
    EXPECT_EQ(map->beliefSlots(), slots) << classes << " classes";
    EXPECT_EQ(map->tree().getTreeType(), semanticTreeTypeName(slots));
  }
  std::string text;
  for (int c = 0; c < 33; ++c) text += std::to_string(c) + " c" + std::to_string(c) + " 0 0 0\n";
  const Result<ClassTable> classes = ClassTable::parse(text, "33 classes");
  ASSERT_TRUE(classes.isOk()) << classes.status();
  const Status too_many = SemanticMap::create({}, *classes).status();
  EXPECT_EQ(too_many.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(too_many.message().find("at most 32"), std::string::npos) << too_many;
}

// The evidence cap on a sequence a hand can follow: prior π = (0.8, 0.2),
// the labeller says p = (0.5, 0.5) every frame, a likelihood ratio of 4:1
// for class 1 per frame. Plain Bayes: Bel(1)/Bel(0) = (0.2/0.8)·4ⁿ, which
// is certainty after a few frames; with cap K it stops at (0.2/0.8)·4^K.
// One frame gives the labeller's own posterior (the voxel prior is π).
TEST(SemanticMapUpdate, EvidenceCapBoundsCorrelatedEvidence) {
  const std::vector<float> prior = {0.8f, 0.2f};
  MapOptions options;
  options.evidence_cap = 2;
  ASSERT_EQ(options.voxel_prior, VoxelPrior::kLabeller);
  auto map = SemanticMap::create(options, mapTestClasses(2));
  ASSERT_TRUE(map.isOk());
  ASSERT_OK(map->integrate(pointFrame(), pixels({{0.5f, 0.5f}}, prior)));
  expectNear(voxelAt(*map, kPoint), {0.5f, 0.5f}, 2e-3f);
  ASSERT_OK(map->integrate(pointFrame(), pixels({{0.5f, 0.5f}}, prior)));
  expectNear(voxelAt(*map, kPoint), normalised({0.8, 0.2 * 16}), 2e-3f);
  for (int i = 0; i < 40; ++i)
    ASSERT_OK(map->integrate(pointFrame(), pixels({{0.5f, 0.5f}}, prior)));
  expectNear(voxelAt(*map, kPoint), normalised({0.8, 0.2 * 16}), 2e-3f);
  EXPECT_EQ(map->findVoxel(kPoint)->observationCount(), 42u);
  // A contrary frame (likelihood 1:4) moves the mean, not the sum: the mean
  // log ratio becomes (42·ln 4 − ln 4) / 43.
  ASSERT_OK(map->integrate(
      pointFrame(), pixels({{0.8f * 4 / (0.8f * 4 + 0.2f), 0.2f / (0.8f * 4 + 0.2f)}}, prior)));
  const double mean = (42.0 * std::log(4.0) - std::log(4.0)) / 43.0;
  expectNear(voxelAt(*map, kPoint), normalised({0.8, 0.2 * std::exp(2.0 * mean)}), 2e-3f);

  // Without the cap the same 42 frames are certainty.
  options.evidence_cap = 0;
  auto plain = SemanticMap::create(options, mapTestClasses(2));
  ASSERT_TRUE(plain.isOk());
  for (int i = 0; i < 42; ++i)
    ASSERT_OK(plain->integrate(pointFrame(), pixels({{0.5f, 0.5f}}, prior)));
  EXPECT_GT(voxelAt(*plain, kPoint)[1], 0.9999f);
}

// The voxel prior: under the proper rule a voxel seen once holds the
// labeller's posterior (kLabeller) or its likelihood (kUniform); an
// explicit map prior overrides both; the thesis rule starts uniform.
TEST(SemanticMapUpdate, VoxelPriorSources) {
  const std::vector<float> prior = {0.5f, 0.3f, 0.2f};
  const std::vector<float> p = {0.6f, 0.3f, 0.1f};
  const auto once = [&](const MapOptions& options) {
    auto map = SemanticMap::create(options, mapTestClasses(3));
    SEMMAP_CHECK(map.isOk());
    SEMMAP_CHECK(map->integrate(pointFrame(), pixels({p}, prior)).isOk());
    return voxelAt(*map, kPoint);
  };
  MapOptions labeller;
  expectNear(once(labeller), p, 2e-3f);
  MapOptions uniform;
  uniform.voxel_prior = VoxelPrior::kUniform;
  expectNear(once(uniform), normalised({0.6 / 0.5, 0.3 / 0.3, 0.1 / 0.2}), 2e-3f);
  MapOptions fixed;
  fixed.map_prior = {0.1f, 0.1f, 0.8f};
  expectNear(once(fixed), normalised({0.1 * 0.6 / 0.5, 0.1 * 0.3 / 0.3, 0.8 * 0.1 / 0.2}), 2e-3f);
  MapOptions thesis;
  thesis.update_rule = UpdateRule::kThesis;
  expectNear(once(thesis), p, 2e-3f);
  // A frame without a prior: the labeller's prior is taken as uniform.
  auto map = SemanticMap::create(labeller, mapTestClasses(3));
  ASSERT_TRUE(map.isOk());
  ASSERT_OK(map->integrate(pointFrame(), pixels({p})));
  expectNear(voxelAt(*map, kPoint), p, 2e-3f);
}

class PlaneAndBox : public ::testing::TestWithParam<double> {};

TEST_P(PlaneAndBox, LandInTheRightVoxelsWithTheRightClasses) {
  const double res = GetParam();
  testing::MapScene scene;
  scene.floor_class = 1;
  scene.boxes.push_back({Eigen::Vector3d(0.1, -0.15, 0.0), Eigen::Vector3d(0.4, 0.15, 0.25), 2});
  MapOptions options;
  options.voxel_size_m = res;
  auto map = SemanticMap::create(options, mapTestClasses(3));
  ASSERT_TRUE(map.isOk());
  // Pixel footprints must stay below a voxel so every sample point is hit.
  const PinholeCamera camera =
      res < 0.015 ? testing::smallCamera(200, 150, 150.0) : testing::smallCamera(80, 60, 60.0);
  for (const auto& T_W_C : testing::orbitPoses({0.25, 0.0, 0.1}, 1.0, 0.8, 8)) {
    const auto view = testing::renderScene(scene, camera, T_W_C);
    IntegrationStats stats;
    ASSERT_OK(
        map->integrate(view.frame, testing::softFromLabels(view.frame.labels, 3, 0.7f), &stats));
    EXPECT_GT(stats.points_integrated, 1000u);
  }
  const auto argmaxAt = [&](const Eigen::Vector3d& p) {
    const SemanticOcTreeNode* node = map->findVoxel(p);
    return node == nullptr ? -1 : map->argmax(*node);
  };
  EXPECT_EQ(argmaxAt({0.25, 0.0, 0.25 - 0.25 * res}), 2);  // box top
  EXPECT_EQ(argmaxAt({0.1 + 0.25 * res, 0.0, 0.12}), 2);   // box side facing -x
  EXPECT_EQ(argmaxAt({-0.3, 0.3, -0.25 * res}), 1);        // floor
  EXPECT_EQ(map->findVoxel({0.25, 0.0, 0.6}), nullptr);    // air above the box
  EXPECT_EQ(map->findVoxel({0.25, 0.0, 0.12}), nullptr);   // unseen box interior

  // Every occupied voxel touches a surface and carries that surface's class.
  std::size_t occupied = 0;
  std::size_t wrong = 0;
  for (const testing::MapLeaf& leaf : testing::mapLeaves(*map)) {
    if (!map->isOccupied(*leaf.node)) continue;
    ++occupied;
    const octomap::point3d c = leaf.center;
    const double h = 0.5 * res + 1e-6;
    const bool touches_floor = c.z() - h <= 0.0 && c.z() + h >= 0.0;
    const auto& b = scene.boxes[0];
    const bool in_box_shell = c.x() + h >= b.min_W.x() && c.x() - h <= b.max_W.x() &&
                              c.y() + h >= b.min_W.y() && c.y() - h <= b.max_W.y() &&
                              c.z() + h >= b.min_W.z() && c.z() - h <= b.max_W.z();
    ASSERT_TRUE(touches_floor || in_box_shell) << "voxel at " << c << " is on no surface";
    const int cls = map->argmax(*leaf.node);
    if (in_box_shell && !touches_floor && cls != 2) ++wrong;
    if (touches_floor && !in_box_shell && cls != 1) ++wrong;
  }
  EXPECT_GT(occupied, 100u);
  EXPECT_EQ(wrong, 0u);
  const MapCounts incremental = map->counts();
  map->recomputeCounts();
  EXPECT_EQ(incremental.leaf_voxels, map->counts().leaf_voxels);
  EXPECT_EQ(incremental.occupied_voxels, map->counts().occupied_voxels);
  EXPECT_EQ(incremental.inner_nodes, map->counts().inner_nodes);
  EXPECT_EQ(map->counts().occupied_voxels, occupied);
  EXPECT_EQ(map->beliefSlots(), 4);
  EXPECT_GT(map->memoryUsageBytes(), occupied * sizeof(SemanticOcTreeNodeT<4>));
}

INSTANTIATE_TEST_SUITE_P(VoxelSizes, PlaneAndBox, ::testing::Values(0.01, 0.02, 0.05, 0.1));

TEST(SemanticMapIntegrate, IsDeterministic) {
  testing::MapScene scene;
  scene.boxes.push_back({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.2, 0.2, 0.2), 2});
  const PinholeCamera camera = testing::smallCamera();
  MapOptions options;
  options.free_space = true;
  auto a = SemanticMap::create(options, mapTestClasses(3));
  auto b = SemanticMap::create(options, mapTestClasses(3));
  options.num_threads = 2;
  auto two_threads = SemanticMap::create(options, mapTestClasses(3));
  for (const auto& T_W_C : testing::orbitPoses({0.1, 0.1, 0.1}, 0.9, 0.6, 5)) {
    const auto view = testing::renderScene(scene, camera, T_W_C);
    const auto probs = testing::softFromLabels(view.frame.labels, 3, 0.6f);
    ASSERT_OK(a->integrate(view.frame, probs));
    ASSERT_OK(b->integrate(view.frame, probs));
    ASSERT_OK(two_threads->integrate(view.frame, probs));
  }
  EXPECT_TRUE(a->sameTree(*b));
  EXPECT_TRUE(a->sameTree(*two_threads)) << "threads changed the map";
  SemanticMap c = a->clone();
  EXPECT_TRUE(c.sameTree(*a));
}

// The journal's contract: the updates prepared from the frames, applied to
// a fresh map with the same options, restore the live map voxel for voxel,
// under both observation models and both free-space modes; no labeller, no
// images.
TEST(SemanticMapIntegrate, PreparedUpdatesReplayToTheSameMap) {
  testing::MapScene scene;
  scene.boxes.push_back({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.2, 0.2, 0.2), 2});
  const PinholeCamera camera = testing::smallCamera();
  for (const auto& [model, mode] :
       {std::pair{ObservationMode::kPerFrameAverage, FreeSpaceMode::kClearSeenSurface},
        std::pair{ObservationMode::kIndependent, FreeSpaceMode::kClearSeenSurface},
        std::pair{ObservationMode::kPerFrameAverage, FreeSpaceMode::kFullRayCast},
        std::pair{ObservationMode::kIndependent, FreeSpaceMode::kFullRayCast}}) {
    SCOPED_TRACE(std::string(toString(model)) + " " + std::string(toString(mode)));
    MapOptions options;
    options.free_space = true;
    options.free_space_mode = mode;
    options.observation_mode = model;
    auto live = SemanticMap::create(options, mapTestClasses(3));
    auto replayed = SemanticMap::create(options, mapTestClasses(3));
    ASSERT_TRUE(live.isOk() && replayed.isOk());
    std::vector<MapFrameUpdate> journal;
    std::size_t freed = 0;
    std::size_t free_created = 0;
    for (const auto& T_W_C : testing::orbitPoses({0.1, 0.1, 0.1}, 0.9, 0.6, 6)) {
      const auto view = testing::renderScene(scene, camera, T_W_C);
      const auto probs = testing::softFromLabels(view.frame.labels, 3, 0.6f);
      IntegrationStats stats;
      ASSERT_OK(live->integrate(view.frame, probs, &stats));
      freed += stats.voxels_freed;
      free_created += stats.free_voxels_created;
      auto update = live->prepareUpdate(view.frame, probs);
      ASSERT_TRUE(update.isOk()) << update.status();
      EXPECT_EQ(update->voxelCount(), stats.voxels_updated);
      EXPECT_TRUE(std::is_sorted(update->voxel_morton.begin(), update->voxel_morton.end()));
      journal.push_back(*std::move(update));
    }
    EXPECT_GT(freed, 0u) << "the sequence must exercise free space";
    if (mode == FreeSpaceMode::kFullRayCast) {
      EXPECT_GT(free_created, 1000u) << "full ray casting creates free voxels";
      EXPECT_GT(live->counts().leaf_voxels, live->counts().occupied_voxels + 1000);
    } else {
      EXPECT_EQ(free_created, 0u);
    }
    for (const MapFrameUpdate& update : journal) ASSERT_OK(replayed->applyUpdate(update));
    EXPECT_TRUE(replayed->sameTree(*live));
    EXPECT_EQ(replayed->counts().occupied_voxels, live->counts().occupied_voxels);
    EXPECT_EQ(replayed->counts().leaf_voxels, live->counts().leaf_voxels);
  }
}

TEST(SemanticMapIntegrate, MalformedUpdatesAreRejectedAndLeaveTheMapUnchanged) {
  auto map = SemanticMap::create({}, mapTestClasses(2));
  ASSERT_TRUE(map.isOk());
  auto good = map->prepareUpdate(pointFrame(), pixels({{0.3f, 0.7f}}));
  ASSERT_TRUE(good.isOk()) << good.status();
  ASSERT_EQ(good->voxelCount(), 1u);
  const auto rejected = [&](const MapFrameUpdate& u) {
    const Status status = map->applyUpdate(u);
    return status.code() == StatusCode::kInvalidArgument && map->counts().leaf_voxels == 0;
  };
  MapFrameUpdate u = *good;
  u.num_classes = 3;
  EXPECT_TRUE(rejected(u));
  u = *good;
  u.voxel_evidence.pop_back();
  EXPECT_TRUE(rejected(u));
  u = *good;
  u.voxel_morton.push_back(u.voxel_morton[0]);  // duplicate key
  u.voxel_pixels.push_back(1);
  u.voxel_evidence.insert(u.voxel_evidence.end(), {0, 0});
  u.voxel_mean.insert(u.voxel_mean.end(), {0, 0, 0});
  EXPECT_TRUE(rejected(u));
  u = *good;
  u.voxel_morton[0] = 1ull << 48;
  EXPECT_TRUE(rejected(u));
  u = *good;
  u.voxel_pixels[0] = 0;
  EXPECT_TRUE(rejected(u));
  u = *good;
  u.log_voxel_prior[0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(rejected(u));
  u = *good;
  u.free_space = MapFrameUpdate::FreeSpace::kClearSeenSurface;
  u.free_level = 1;
  u.free_cells = {9};  // not aligned to a 2-leaf cell
  EXPECT_TRUE(rejected(u));
  u = *good;
  u.free_space = static_cast<MapFrameUpdate::FreeSpace>(3);
  EXPECT_TRUE(rejected(u));
  u = *good;
  u.free_space = MapFrameUpdate::FreeSpace::kFullRayCast;
  u.free_level = 1;
  u.free_cells = {8};  // full ray casting needs leaf cells
  EXPECT_TRUE(rejected(u));
  u = *good;
  u.free_space = MapFrameUpdate::FreeSpace::kFullRayCast;
  u.free_cells = {u.voxel_morton[0]};  // a surface voxel cannot also be free
  EXPECT_TRUE(rejected(u));
  ASSERT_OK(map->applyUpdate(*good));
  EXPECT_EQ(map->counts().leaf_voxels, 1u);
}

// The SIMD keys (every lane and the scalar tail: 67 columns) are OctoMap's
// coordToKey of the point computed in float as documented in map_keys.h, for
// random depths, some out of range, and a rotated, translated camera: the
// map's voxels are exactly the set of those keys.
TEST(SemanticMapIntegrate, KeysAreOctomapKeysOfEveryPixel) {
  const int w = 67;
  const int h = 9;
  RgbdFrame frame;
  frame.name = "random";
  frame.camera = *PinholeCamera::create(w, h, 60.0, 61.0, 33.3, 4.1);
  frame.depth_m = cv::Mat(h, w, CV_32FC1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> depth(0.1f, 4.5f);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) frame.depth_m.at<float>(v, u) = depth(rng);
  }
  frame.depth_m.at<float>(2, 5) = std::numeric_limits<float>::quiet_NaN();
  frame.depth_m.at<float>(3, 66) = 0.0f;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).matrix();
  T.translation() = Eigen::Vector3d(1.234, -0.567, 0.891);
  frame.T_W_C = T;
  ClassProbabilityImage probs = ClassProbabilityImage::create(w, h, 2);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      probs.pixel(u, v)[0] = 0.4f;
      probs.pixel(u, v)[1] = 0.6f;
      probs.setPrediction(u, v);
    }
  }
  MapOptions options;
  options.voxel_size_m = 0.013;  // not a power of two: keys land anywhere in a voxel
  auto map = SemanticMap::create(options, mapTestClasses(2));
  ASSERT_TRUE(map.isOk());
  IntegrationStats stats;
  ASSERT_OK(map->integrate(frame, probs, &stats));
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  const octomap::OcTree probe = testing::keyProbe(*map);
  std::set<std::tuple<int, int, int>> want;
  std::size_t in_range = 0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const float d = frame.depth_m.at<float>(v, u);
      if (!(d >= options.min_range_m && d <= options.max_range_m)) continue;
      ++in_range;
      const Eigen::Vector3d ray = frame.camera.rayAtUnitDepth(u, v);
      const float c[3] = {d * static_cast<float>(ray.x() / ray.z()),
                          d * static_cast<float>(ray.y() / ray.z()), d};
      float p[3];
      for (int r = 0; r < 3; ++r)
        p[r] = (R(r, 0) * c[0] + (R(r, 1) * c[1] + R(r, 2) * c[2])) + t(r);
      const octomap::OcTreeKey key = probe.coordToKey(octomap::point3d(p[0], p[1], p[2]));
      want.insert({key[0], key[1], key[2]});
    }
  }
  EXPECT_EQ(stats.points_integrated, in_range);
  std::set<std::tuple<int, int, int>> got;
  for (const testing::MapLeaf& leaf : testing::mapLeaves(*map))
    got.insert({leaf.key[0], leaf.key[1], leaf.key[2]});
  EXPECT_GT(want.size(), 100u);
  EXPECT_EQ(got, want);
}

TEST(SemanticMapIntegrate, RejectsBadInputAndLeavesTheMapUnchanged) {
  auto map = SemanticMap::create({}, mapTestClasses(2));
  ASSERT_TRUE(map.isOk());
  RgbdFrame no_pose = pointFrame();
  no_pose.T_W_C.reset();
  EXPECT_STATUS_CODE(map->integrate(no_pose, pixels({{0.5f, 0.5f}})), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(map->integrate(pointFrame(2), pixels({{0.5f, 0.5f}})),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(map->integrate(pointFrame(), pixels({{0.3f, 0.3f, 0.4f}})),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(map->integrate(pointFrame(), pixels({{0.5f, -0.5f}})),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(map->integrate(pointFrame(), pixels({{std::nanf(""), 0.5f}})),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(map->integrate(pointFrame(), pixels({{0.0f, 0.0f}})),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(map->integrate(pointFrame(), pixels({{0.5f, 0.5f}}, {1.0f, 0.0f})),
                     StatusCode::kInvalidArgument);
  RgbdFrame u16 = pointFrame();
  u16.depth_m = cv::Mat(1, 1, CV_16UC1, cv::Scalar(1000));
  EXPECT_STATUS_CODE(map->integrate(u16, pixels({{0.5f, 0.5f}})), StatusCode::kInvalidArgument);
  EXPECT_EQ(map->tree().size(), 0u);
  EXPECT_EQ(map->counts().leaf_voxels, 0u);
}

TEST(SemanticMapIntegrate, CountsSkippedPixels) {
  MapOptions options;
  options.max_range_m = 3.0f;
  auto map = SemanticMap::create(options, mapTestClasses(2));
  ASSERT_TRUE(map.isOk());
  RgbdFrame frame = pointFrame(4);
  frame.depth_m.at<float>(0, 1) = 0.0f;  // invalid
  frame.depth_m.at<float>(0, 2) = 5.0f;  // beyond max range
  RgbdFrame far = frame;
  far.T_W_C = Eigen::Isometry3d(Eigen::Translation3d(1e4, 0, 0));  // beyond the 2^16-voxel cube
  auto probs = pixels({{0.5f, 0.5f}, {0.5f, 0.5f}, {0.5f, 0.5f}, {0.5f, 0.5f}});
  probs.clearPrediction(3, 0);
  IntegrationStats stats;
  ASSERT_OK(map->integrate(frame, probs, &stats));
  EXPECT_EQ(stats.pixels_with_distribution, 3u);
  EXPECT_EQ(stats.points_out_of_depth_range, 2u);
  EXPECT_EQ(stats.points_integrated, 1u);
  ASSERT_OK(map->integrate(far, probs, &stats));
  EXPECT_EQ(stats.points_outside_map, 1u);
  EXPECT_EQ(stats.points_integrated, 0u);
}

}  // namespace
}  // namespace semmap
