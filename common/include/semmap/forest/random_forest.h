#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/class_table.h"
#include "semmap/core/result.h"
#include "semmap/forest/features.h"

namespace semmap {

/// One node of a decision tree (POD, 28 bytes). Trees are flat arrays in
/// breadth-first order: node 0 is the root, the two children of an inner
/// node are adjacent (right = left + 1) and always come after their parent,
/// so the hot top levels of a tree share a few cache lines.
///
/// Inner node: go left when evaluateFeature(...) < threshold, else right;
/// `index` is the left child's position in the tree's node array.
/// Leaf (is_leaf): `index` is the leaf number; its class distribution is
/// DecisionTree::leaf_distributions[index·C .. index·C + C).
struct ForestNode {
  Feature feature;
  float threshold = 0.0f;
  std::uint32_t index = 0;

  bool isLeaf() const { return feature.reserved == kLeafMarker; }
  /// Leaves are marked in Feature::reserved so the node stays 28 bytes.
  static constexpr std::uint8_t kLeafMarker = 1;
  static ForestNode makeLeaf(std::uint32_t leaf_index) {
    ForestNode n;
    n.feature.reserved = kLeafMarker;
    n.index = leaf_index;
    return n;
  }
  friend bool operator==(const ForestNode&, const ForestNode&) = default;
};
static_assert(sizeof(ForestNode) == 28);

/// One tree: nodes as described at ForestNode, and one normalised class
/// distribution p(c|l) (with the prior correction of SPEC §3 applied) per
/// leaf, C floats each, contiguous.
struct DecisionTree {
  std::vector<ForestNode> nodes;
  std::vector<float> leaf_distributions;

  int numNodes() const { return static_cast<int>(nodes.size()); }
  int numLeaves(int num_classes) const {
    return num_classes > 0 ? static_cast<int>(leaf_distributions.size()) / num_classes : 0;
  }
  /// Longest root-to-leaf path in edges (a lone root leaf has depth 0).
  int depth() const;
  friend bool operator==(const DecisionTree&, const DecisionTree&) = default;
};

/// Per-image pixel sampling (SPEC §3, thesis Table 5.10).
enum class SamplingMode : std::uint8_t {
  kEven = 0,    ///< the same number of pixels per class present in the image
  kUneven = 1,  ///< uniformly over the image's usable pixels
};
/// The target prior π of the leaf correction p(c|l) ∝ p(c|l,Q)·π(c)/p(c|Q).
enum class PriorMode : std::uint8_t {
  kDataset = 0,  ///< π = p(c|D) over all labelled pixels of the training set (default)
  kUniform = 1,  ///< π uniform
  kNone = 2,     ///< no correction: p(c|l) = p(c|l,Q); π is then p(c|Q) averaged over trees
};
std::string_view toString(SamplingMode mode);
std::string_view toString(PriorMode mode);
Result<SamplingMode> parseSamplingMode(std::string_view text);  ///< "even" / "uneven"
Result<PriorMode> parsePriorMode(std::string_view text);        ///< "dataset" / "uniform" / "none"

/// The tree-growing parameters of SPEC §3 (stored in the model as a record
/// of how it was trained). Defaults are SPEC §3's (the thesis's best).
struct TreeTrainingParams {
  static constexpr int kDefaultNumTrees = 3;
  static constexpr int kDefaultPixelsPerImage = 2000;
  static constexpr int kDefaultCandidatesPerFamily = 1000;
  static constexpr int kDefaultMinSupport = 1000;
  static constexpr int kDefaultMaxDepth = 20;
  static constexpr int kMaxTrees = 64;
  static constexpr int kMaxDepthLimit = 40;

  int num_trees = kDefaultNumTrees;
  int pixels_per_image = kDefaultPixelsPerImage;
  int candidates_per_family = kDefaultCandidatesPerFamily;
  /// Each drawn feature contributes this many thresholds (so M = 1000
  /// candidates are 100 features × 10 thresholds per family).
  int thresholds_per_feature = 10;
  /// Each threshold is drawn between the min and max of the feature on its
  /// own random subset of this many node pixels (all when the node is
  /// smaller).
  int threshold_sample_pixels = 200;
  /// A node with fewer training pixels than this becomes a leaf.
  int min_support = kDefaultMinSupport;
  int max_depth = kDefaultMaxDepth;  ///< root = depth 0
  SamplingMode sampling = SamplingMode::kEven;
  /// Entropy weighted by inverse class frequency of the tree's sample
  /// (matters with uneven sampling).
  bool class_weights = false;
  PriorMode prior = PriorMode::kDataset;
  std::uint64_t seed = 1;

  Status validate() const;
  friend bool operator==(const TreeTrainingParams&, const TreeTrainingParams&) = default;
};

/// Facts about a training run, kept in the model for inspection.
struct TrainingStats {
  std::uint32_t num_images = 0;   ///< training images over all trees
  std::uint64_t num_samples = 0;  ///< sampled training pixels over all trees
  /// Wall time of the training run that made this forest; NaN when not
  /// recorded (model files of format 2 leave it out so they depend on the
  /// data, options and seed alone). Not part of equality, for the same
  /// reason: two runs with the same seed make equal forests.
  double training_time_s = 0.0;
  friend bool operator==(const TrainingStats& a, const TrainingStats& b) {
    return a.num_images == b.num_images && a.num_samples == b.num_samples;
  }
};

/// An immutable trained random forest: the class table, the prior π that
/// its outputs carry (SPEC §3, divided out by map fusion), the feature and
/// training parameters, and T trees. create() checks every structural
/// invariant, so a RandomForest that exists can be traversed without bounds
/// checks. Thread safe (const); share it as std::shared_ptr<const
/// RandomForest>.
class RandomForest {
 public:
  static constexpr int kMaxNodesPerTree = 1 << 22;

  /// kInvalidArgument when a tree breaks the ForestNode layout rules (child
  /// after parent, right = left + 1, every node reached once, leaf indices
  /// 0..L−1 each used once), a feature field is out of range, depth exceeds
  /// kMaxDepthLimit, a distribution is not finite/non-negative/normalised,
  /// or the prior does not match the class table.
  static Result<RandomForest> create(ClassTable classes, std::vector<float> prior,
                                     FeatureParams features, TreeTrainingParams training,
                                     TrainingStats stats, std::vector<DecisionTree> trees);

  int numClasses() const { return classes_.size(); }
  int numTrees() const { return static_cast<int>(trees_.size()); }
  const ClassTable& classes() const { return classes_; }
  /// π(c), sums to 1.
  const std::vector<float>& prior() const { return prior_; }
  const FeatureParams& featureParams() const { return features_; }
  const TreeTrainingParams& trainingParams() const { return training_; }
  const TrainingStats& trainingStats() const { return stats_; }
  const std::vector<DecisionTree>& trees() const { return trees_; }
  const DecisionTree& tree(int t) const { return trees_[static_cast<std::size_t>(t)]; }
  /// The FeatureImage geometry groups (kGeometry*) its inner nodes read: 0
  /// for a forest of the thesis's kinds, whose labelling then costs exactly
  /// what it did before the geometric kinds existed.
  unsigned geometryPlanes() const { return geometry_planes_; }
  /// What a labeller passes to FeatureImage::assign for this forest, with
  /// the floor of the session or dataset.
  GeometrySpec geometrySpec(const FloorOptions& floor = {}) const {
    return GeometrySpec{geometry_planes_, features_.normals, floor};
  }
  /// kInvalidArgument naming the frame when `image` lacks a plane this
  /// forest reads (a pose-less frame for a world-frame forest).
  Status checkGeometry(const FeatureImage& image) const;

  /// The leaf of tree t reached from query pixel (x, y) with valid depth
  /// (the reference traversal) and its distribution (numClasses() floats).
  std::uint32_t findLeaf(int t, const FeatureImage& image, int x, int y, float scale) const;
  const float* leafDistribution(int t, std::uint32_t leaf) const {
    return trees_[static_cast<std::size_t>(t)].leaf_distributions.data() +
           static_cast<std::size_t>(leaf) * static_cast<std::size_t>(numClasses());
  }

  friend bool operator==(const RandomForest&, const RandomForest&) = default;

 private:
  RandomForest() = default;
  ClassTable classes_;
  std::vector<float> prior_;
  FeatureParams features_;
  TreeTrainingParams training_;
  TrainingStats stats_;
  std::vector<DecisionTree> trees_;
  unsigned geometry_planes_ = 0;
};

}  // namespace semmap
