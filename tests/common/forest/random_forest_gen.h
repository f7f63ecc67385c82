#pragma once

// Random (untrained) forests with every feature kind, for testing the fast
// labeller against the reference and for benchmarking when no trained
// model is at hand. Thresholds are feature values at random valid pixels
// of sample images, so splits are balanced and exact ties (value ==
// threshold, which must go right) occur.

#include <algorithm>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "semmap/core/class_table.h"
#include "semmap/forest/feature_image.h"
#include "semmap/forest/features.h"
#include "semmap/forest/random_forest.h"

namespace semmap::testing {

struct RandomForestSpec {
  int num_trees = 3;
  int max_depth = 10;
  int num_classes = 5;
  bool depth_normalized = true;
  int max_offset = 70;  ///< px·m (or px when not normalised)
  int max_region = 20;
  /// Chance that a node above max_depth becomes a leaf anyway.
  double leaf_probability = 0.1;
  /// Chance of a threshold drawn uniformly from [−1000, 1000] instead of a
  /// sampled feature value (exercises the invalid-probe constant).
  double wild_threshold_probability = 0.05;
  std::uint64_t seed = 1;
  /// Draw the geometric kinds (4–7) too; the sample images must then hold
  /// every geometry plane.
  bool geometric = false;
};

/// `n` classes named "background", "class1", "class2", ... coloured
/// (step·c, 255 − step·c, blue): a table for tests that need one and
/// nothing particular in it.
inline ClassTable numberedClasses(int n, int colour_step, std::uint8_t blue) {
  std::vector<ClassInfo> infos;
  for (int c = 0; c < n; ++c) {
    ClassInfo i;
    i.index = static_cast<ClassId>(c);
    i.name = c == 0 ? "background" : "class" + std::to_string(c);
    i.rgb = {static_cast<std::uint8_t>(colour_step * c),
             static_cast<std::uint8_t>(255 - colour_step * c), blue};
    infos.push_back(i);
  }
  return ClassTable::create(std::move(infos)).value();
}

inline ClassTable randomForestClasses(int n) {
  return numberedClasses(n, 30, 100);
}

/// `samples` must hold at least one image with a valid-depth pixel.
inline Result<RandomForest> makeRandomForest(const RandomForestSpec& spec,
                                             const std::vector<const FeatureImage*>& samples) {
  std::mt19937_64 rng(spec.seed);
  auto uniform = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  auto chance = [&](double p) { return std::uniform_real_distribution<double>(0.0, 1.0)(rng) < p; };
  struct Pixel {
    const FeatureImage* image;
    int x, y;
  };
  std::vector<Pixel> valid;
  for (const FeatureImage* img : samples) {
    for (int y = 0; y < img->height(); ++y) {
      for (int x = 0; x < img->width(); ++x) {
        if (img->depthAt(x, y) > 0.0f) valid.push_back({img, x, y});
      }
    }
  }
  if (valid.empty()) return invalidArgumentError("makeRandomForest: no valid-depth sample pixel");

  auto randomFeature = [&]() {
    Feature f;
    f.kind = static_cast<FeatureKind>(uniform(0, spec.geometric ? kNumFeatureKinds - 1 : 3));
    if (isColorKind(f.kind)) {
      f.channel_u = static_cast<std::uint8_t>(uniform(0, 2));
      f.channel_v = static_cast<std::uint8_t>(uniform(0, 2));
    } else if (isGeometricKind(f.kind)) {
      const int real = geometricChannels(f.kind);
      const int cu = uniform(0, real);
      const int cv = uniform(0, real);
      f.channel_u = static_cast<std::uint8_t>(cu == real ? kZeroChannel : cu);
      f.channel_v = static_cast<std::uint8_t>(cv == real ? kZeroChannel : cv);
    }
    f.ux = static_cast<std::int16_t>(uniform(-spec.max_offset, spec.max_offset));
    f.uy = static_cast<std::int16_t>(uniform(-spec.max_offset, spec.max_offset));
    f.vx = static_cast<std::int16_t>(uniform(-spec.max_offset, spec.max_offset));
    f.vy = static_cast<std::int16_t>(uniform(-spec.max_offset, spec.max_offset));
    if (isRegionKind(f.kind)) {
      f.wu = static_cast<std::uint16_t>(uniform(1, spec.max_region));
      f.hu = static_cast<std::uint16_t>(uniform(1, spec.max_region));
      f.wv = static_cast<std::uint16_t>(uniform(1, spec.max_region));
      f.hv = static_cast<std::uint16_t>(uniform(1, spec.max_region));
    }
    return f;
  };

  std::vector<DecisionTree> trees;
  for (int t = 0; t < spec.num_trees; ++t) {
    DecisionTree tree;
    tree.nodes.emplace_back();
    int num_leaves = 0;
    // Depth-first, children allocated as adjacent pairs (the trainer's
    // order, not breadth-first, so the compiler's re-layout is exercised).
    std::function<void(std::size_t, int)> grow = [&](std::size_t at, int depth) {
      if (depth >= spec.max_depth || (depth > 0 && chance(spec.leaf_probability))) {
        tree.nodes[at] = ForestNode::makeLeaf(static_cast<std::uint32_t>(num_leaves++));
        std::vector<float> p(static_cast<std::size_t>(spec.num_classes));
        float sum = 0.0f;
        for (float& v : p) {
          v = chance(0.3) ? 0.0f : std::uniform_real_distribution<float>(0.0f, 1.0f)(rng);
          sum += v;
        }
        if (sum <= 0.0f) {
          p[0] = 1.0f;
          sum = 1.0f;
        }
        for (float& v : p) tree.leaf_distributions.push_back(v / sum);
        return;
      }
      ForestNode node;
      node.feature = randomFeature();
      if (chance(spec.wild_threshold_probability)) {
        node.threshold = std::uniform_real_distribution<float>(-1000.0f, 1000.0f)(rng);
      } else {
        const Pixel& q =
            valid[static_cast<std::size_t>(uniform(0, static_cast<int>(valid.size()) - 1))];
        const float scale = featureScale(q.image->depthAt(q.x, q.y), spec.depth_normalized);
        node.threshold = evaluateFeature(*q.image, node.feature, q.x, q.y, scale);
      }
      const std::size_t left = tree.nodes.size();
      node.index = static_cast<std::uint32_t>(left);
      tree.nodes[at] = node;
      tree.nodes.emplace_back();
      tree.nodes.emplace_back();
      grow(left, depth + 1);
      grow(left + 1, depth + 1);
    };
    grow(0, 0);
    trees.push_back(std::move(tree));
  }
  FeatureParams fp;
  fp.depth_normalized = spec.depth_normalized;
  fp.max_offset = spec.max_offset;
  fp.max_region = spec.max_region;
  TreeTrainingParams tp;
  tp.num_trees = spec.num_trees;
  tp.max_depth = spec.max_depth;
  std::vector<float> prior(static_cast<std::size_t>(spec.num_classes),
                           1.0f / static_cast<float>(spec.num_classes));
  return RandomForest::create(randomForestClasses(spec.num_classes), std::move(prior), fp, tp,
                              TrainingStats{}, std::move(trees));
}

}  // namespace semmap::testing
