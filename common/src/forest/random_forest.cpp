#include "semmap/forest/random_forest.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

namespace semmap {
namespace {
std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}
}  // namespace

std::string_view toString(FeatureKind kind) {
  switch (kind) {
    case FeatureKind::kDepthPoint:
      return "depth-point";
    case FeatureKind::kColorPoint:
      return "color-point";
    case FeatureKind::kDepthRegion:
      return "depth-region";
    case FeatureKind::kColorRegion:
      return "color-region";
    case FeatureKind::kNormalPoint:
      return "normal-point";
    case FeatureKind::kWorldNormalPoint:
      return "world-normal-point";
    case FeatureKind::kHeightPoint:
      return "height-point";
    case FeatureKind::kCurvaturePoint:
      return "curvature-point";
  }
  return "unknown";
}

namespace {
struct FamilyName {
  FeatureFamilies family;
  const char* name;
};
constexpr FamilyName kFamilyNames[] = {
    {FeatureFamilies::kColor, "color"},   {FeatureFamilies::kDepth, "depth"},
    {FeatureFamilies::kNormal, "normal"}, {FeatureFamilies::kWorldNormal, "world-normal"},
    {FeatureFamilies::kHeight, "height"}, {FeatureFamilies::kCurvature, "curvature"},
};
}  // namespace

std::string toString(FeatureFamilies families) {
  switch (families) {
    case FeatureFamilies::kColor:
      return "color";
    case FeatureFamilies::kDepth:
      return "depth";
    case FeatureFamilies::kColorAndDepth:
      return "both";
    default:
      break;
  }
  std::string out;
  for (const FamilyName& f : kFamilyNames) {
    if (!hasFamily(families, f.family)) continue;
    if (!out.empty()) out += ',';
    out += f.name;
  }
  return out.empty() ? "none" : out;
}

Result<FeatureFamilies> parseFeatureFamilies(std::string_view text) {
  const std::string t = lower(text);
  unsigned bits = 0;
  std::size_t start = 0;
  while (start <= t.size()) {
    const std::size_t end = t.find_first_of(",+", start);
    const std::string token = t.substr(start, end == std::string::npos ? end : end - start);
    unsigned bit = 0;
    if (token == "color" || token == "colour")
      bit = 1;
    else if (token == "depth")
      bit = 2;
    else if (token == "both")
      bit = 3;
    for (const FamilyName& f : kFamilyNames)
      if (token == f.name) bit = static_cast<unsigned>(f.family);
    if (token == "world-normals" || token == "normal-world") bit = 8;
    if (token == "normals") bit = 4;
    if (bit == 0) {
      return invalidArgumentError(
          "feature families: expected color, depth, both or a list of color, depth, normal, "
          "world-normal, height, curvature separated by ',' (e.g. both,normal,curvature), got '" +
          std::string(text) + "'");
    }
    bits |= bit;
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return static_cast<FeatureFamilies>(bits);
}

unsigned geometryPlanesOf(FeatureKind kind) {
  switch (kind) {
    case FeatureKind::kNormalPoint:
      return kGeometryNormalCamera;
    case FeatureKind::kWorldNormalPoint:
      return kGeometryNormalWorld;
    case FeatureKind::kHeightPoint:
      return kGeometryHeight;
    case FeatureKind::kCurvaturePoint:
      return kGeometryVariation;
    default:
      return 0;
  }
}

unsigned geometryPlanesOf(FeatureFamilies families) {
  unsigned planes = 0;
  if (hasFamily(families, FeatureFamilies::kNormal)) planes |= kGeometryNormalCamera;
  if (hasFamily(families, FeatureFamilies::kWorldNormal)) planes |= kGeometryNormalWorld;
  if (hasFamily(families, FeatureFamilies::kHeight)) planes |= kGeometryHeight;
  if (hasFamily(families, FeatureFamilies::kCurvature)) planes |= kGeometryVariation;
  return planes;
}

std::string_view toString(SamplingMode mode) {
  return mode == SamplingMode::kEven ? "even" : "uneven";
}

std::string_view toString(PriorMode mode) {
  switch (mode) {
    case PriorMode::kDataset:
      return "dataset";
    case PriorMode::kUniform:
      return "uniform";
    case PriorMode::kNone:
      return "none";
  }
  return "unknown";
}

Result<SamplingMode> parseSamplingMode(std::string_view text) {
  const std::string t = lower(text);
  if (t == "even") return SamplingMode::kEven;
  if (t == "uneven") return SamplingMode::kUneven;
  return invalidArgumentError("sampling: expected even or uneven, got '" + std::string(text) + "'");
}

Result<PriorMode> parsePriorMode(std::string_view text) {
  const std::string t = lower(text);
  if (t == "dataset") return PriorMode::kDataset;
  if (t == "uniform") return PriorMode::kUniform;
  if (t == "none" || t == "off") return PriorMode::kNone;
  return invalidArgumentError("prior: expected dataset, uniform or none, got '" +
                              std::string(text) + "'");
}

Status FeatureParams::validate() const {
  const auto bits = static_cast<unsigned>(families);
  if (bits == 0 || (bits & ~kAllFeatureFamilyBits) != 0) {
    return invalidArgumentError("feature families: invalid value " + std::to_string(bits));
  }
  SEMMAP_RETURN_IF_ERROR(normals.validate().withContext("feature normals"));
  if (max_offset < 0 || max_offset > kMaxOffsetLimit) {
    return invalidArgumentError("max_offset: " + std::to_string(max_offset) + " outside [0, " +
                                std::to_string(kMaxOffsetLimit) + "]");
  }
  if (max_region < 1 || max_region > kMaxRegionLimit) {
    return invalidArgumentError("max_region: " + std::to_string(max_region) + " outside [1, " +
                                std::to_string(kMaxRegionLimit) + "]");
  }
  return okStatus();
}

Status TreeTrainingParams::validate() const {
  auto range = [](const char* name, long long v, long long lo, long long hi) -> Status {
    if (v < lo || v > hi) {
      return invalidArgumentError(std::string(name) + ": " + std::to_string(v) + " outside [" +
                                  std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return okStatus();
  };
  SEMMAP_RETURN_IF_ERROR(range("num_trees", num_trees, 1, kMaxTrees));
  SEMMAP_RETURN_IF_ERROR(range("pixels_per_image", pixels_per_image, 1, 10'000'000));
  SEMMAP_RETURN_IF_ERROR(range("candidates_per_family", candidates_per_family, 1, 1'000'000));
  SEMMAP_RETURN_IF_ERROR(range("thresholds_per_feature", thresholds_per_feature, 1, 10'000));
  SEMMAP_RETURN_IF_ERROR(range("threshold_sample_pixels", threshold_sample_pixels, 2, 10'000'000));
  SEMMAP_RETURN_IF_ERROR(range("min_support", min_support, 1, 1'000'000'000));
  SEMMAP_RETURN_IF_ERROR(range("max_depth", max_depth, 0, kMaxDepthLimit));
  if (sampling != SamplingMode::kEven && sampling != SamplingMode::kUneven) {
    return invalidArgumentError("sampling: invalid value " +
                                std::to_string(static_cast<int>(sampling)));
  }
  if (prior != PriorMode::kDataset && prior != PriorMode::kUniform && prior != PriorMode::kNone) {
    return invalidArgumentError("prior: invalid value " + std::to_string(static_cast<int>(prior)));
  }
  return okStatus();
}

int DecisionTree::depth() const {
  if (nodes.empty()) return 0;
  std::vector<int> d(nodes.size(), 0);
  int best = 0;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    best = std::max(best, d[i]);
    if (!nodes[i].isLeaf() && nodes[i].index + 1 < nodes.size()) {
      d[nodes[i].index] = d[i] + 1;
      d[nodes[i].index + 1] = d[i] + 1;
    }
  }
  return best;
}

namespace {
Status validateTree(const DecisionTree& tree, int t, int num_classes) {
  const std::string where = "tree " + std::to_string(t);
  const std::size_t n = tree.nodes.size();
  if (n == 0) return invalidArgumentError(where + ": no nodes");
  if (n > static_cast<std::size_t>(RandomForest::kMaxNodesPerTree)) {
    return invalidArgumentError(where + ": " + std::to_string(n) + " nodes exceed the limit");
  }
  if (tree.leaf_distributions.size() % static_cast<std::size_t>(num_classes) != 0) {
    return invalidArgumentError(where +
                                ": leaf distribution array is not a multiple of the class count");
  }
  const std::size_t leaves = tree.leaf_distributions.size() / static_cast<std::size_t>(num_classes);
  // Each node except the root must be the child of exactly one earlier node;
  // with children strictly after parents this rules out cycles and sharing.
  std::vector<int> depth(n, -1);
  std::vector<char> leaf_used(leaves, 0);
  depth[0] = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const ForestNode& node = tree.nodes[i];
    const std::string at = where + " node " + std::to_string(i);
    if (depth[i] < 0) return invalidArgumentError(at + ": not reachable from the root");
    if (node.isLeaf()) {
      if (node.index >= leaves)
        return invalidArgumentError(at + ": leaf index " + std::to_string(node.index) +
                                    " out of range");
      if (leaf_used[node.index])
        return invalidArgumentError(at + ": leaf index " + std::to_string(node.index) +
                                    " used twice");
      leaf_used[node.index] = 1;
      continue;
    }
    if (node.feature.reserved != 0) return invalidArgumentError(at + ": bad node marker");
    const Feature& f = node.feature;
    if (static_cast<int>(f.kind) >= kNumFeatureKinds) {
      return invalidArgumentError(at + ": unknown feature kind " +
                                  std::to_string(static_cast<int>(f.kind)));
    }
    if (isGeometricKind(f.kind)) {
      const int real = geometricChannels(f.kind);
      auto ok = [&](std::uint8_t c) { return c < real || c == kZeroChannel; };
      if (!ok(f.channel_u) || !ok(f.channel_v))
        return invalidArgumentError(at + ": geometric channel out of range");
    } else if (f.channel_u > 2 || f.channel_v > 2) {
      return invalidArgumentError(at + ": colour channel out of range");
    }
    if (f.wu < 1 || f.hu < 1 || f.wv < 1 || f.hv < 1)
      return invalidArgumentError(at + ": region extent 0");
    if (!std::isfinite(node.threshold)) return invalidArgumentError(at + ": threshold not finite");
    if (node.index <= i || static_cast<std::size_t>(node.index) + 1 >= n) {
      return invalidArgumentError(at + ": child index " + std::to_string(node.index) +
                                  " not after the node or out of range");
    }
    for (std::size_t c = node.index; c <= node.index + 1u; ++c) {
      if (depth[c] >= 0)
        return invalidArgumentError(at + ": child " + std::to_string(c) + " has two parents");
      depth[c] = depth[i] + 1;
      if (depth[c] > TreeTrainingParams::kMaxDepthLimit)
        return invalidArgumentError(at + ": tree deeper than the limit");
    }
  }
  for (std::size_t l = 0; l < leaves; ++l) {
    if (!leaf_used[l])
      return invalidArgumentError(where + ": leaf " + std::to_string(l) + " has no node");
    double sum = 0.0;
    for (int c = 0; c < num_classes; ++c) {
      const float p = tree.leaf_distributions[l * static_cast<std::size_t>(num_classes) +
                                              static_cast<std::size_t>(c)];
      if (!std::isfinite(p) || p < 0.0f)
        return invalidArgumentError(where + " leaf " + std::to_string(l) + ": bad probability");
      sum += p;
    }
    if (std::abs(sum - 1.0) > 1e-3) {
      return invalidArgumentError(where + " leaf " + std::to_string(l) + ": distribution sums to " +
                                  std::to_string(sum));
    }
  }
  return okStatus();
}
}  // namespace

Result<RandomForest> RandomForest::create(ClassTable classes, std::vector<float> prior,
                                          FeatureParams features, TreeTrainingParams training,
                                          TrainingStats stats, std::vector<DecisionTree> trees) {
  if (classes.empty()) return invalidArgumentError("forest: empty class table");
  if (classes.size() > kMaxClasses) return invalidArgumentError("forest: too many classes");
  SEMMAP_RETURN_IF_ERROR(features.validate().withContext("forest feature parameters"));
  SEMMAP_RETURN_IF_ERROR(training.validate().withContext("forest training parameters"));
  if (prior.size() != static_cast<std::size_t>(classes.size())) {
    return invalidArgumentError("forest: prior has " + std::to_string(prior.size()) +
                                " entries for " + std::to_string(classes.size()) + " classes");
  }
  double sum = 0.0;
  for (float p : prior) {
    if (!std::isfinite(p) || p < 0.0f)
      return invalidArgumentError("forest: prior entry not a probability");
    sum += p;
  }
  if (std::abs(sum - 1.0) > 1e-3)
    return invalidArgumentError("forest: prior sums to " + std::to_string(sum));
  if (trees.empty() || trees.size() > static_cast<std::size_t>(TreeTrainingParams::kMaxTrees)) {
    return invalidArgumentError("forest: " + std::to_string(trees.size()) + " trees, expected 1.." +
                                std::to_string(TreeTrainingParams::kMaxTrees));
  }
  for (std::size_t t = 0; t < trees.size(); ++t) {
    SEMMAP_RETURN_IF_ERROR(validateTree(trees[t], static_cast<int>(t), classes.size()));
  }
  RandomForest f;
  f.classes_ = std::move(classes);
  f.prior_ = std::move(prior);
  f.features_ = features;
  f.training_ = training;
  f.stats_ = stats;
  f.trees_ = std::move(trees);
  for (const DecisionTree& tree : f.trees_)
    for (const ForestNode& node : tree.nodes)
      if (!node.isLeaf()) f.geometry_planes_ |= geometryPlanesOf(node.feature.kind);
  return f;
}

Status RandomForest::checkGeometry(const FeatureImage& image) const {
  if (image.hasGeometry(geometry_planes_)) return okStatus();
  return invalidArgumentError(
      "forest labelling: the forest's geometric features need geometry planes " +
      std::to_string(geometry_planes_) + " but the feature image has " +
      std::to_string(image.geometryPlanes()) +
      " (build it with FeatureImage::assign(frame, forest.geometrySpec(...)))");
}

std::uint32_t RandomForest::findLeaf(int t, const FeatureImage& image, int x, int y,
                                     float scale) const {
  const ForestNode* nodes = trees_[static_cast<std::size_t>(t)].nodes.data();
  std::uint32_t i = 0;
  while (!nodes[i].isLeaf()) {
    const float v = evaluateFeature(image, nodes[i].feature, x, y, scale);
    i = nodes[i].index + (v < nodes[i].threshold ? 0u : 1u);
  }
  return nodes[i].index;
}

}  // namespace semmap
