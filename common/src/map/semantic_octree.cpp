#include "semmap/map/semantic_octree.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <istream>
#include <limits>
#include <ostream>

namespace semmap {

static_assert(std::endian::native == std::endian::little,
              "the map's file layouts are little-endian and written raw");

SemanticOcTreeNode::SemanticOcTreeNode() : OcTreeNode() {
  beliefs_.fill(kUnusedBelief);
}

SemanticOcTreeNode::SemanticOcTreeNode(const SemanticOcTreeNode& rhs)
    : OcTreeNode(), count_(rhs.count_), mean_(rhs.mean_), beliefs_(rhs.beliefs_) {
  value = rhs.value;
  if (rhs.children != nullptr) {
    allocChildren();
    for (unsigned i = 0; i < 8; ++i) {
      if (rhs.children[i] != nullptr) {
        children[i] =
            new SemanticOcTreeNode(*static_cast<const SemanticOcTreeNode*>(rhs.children[i]));
      }
    }
  }
}

std::istream& SemanticOcTreeNode::readData(std::istream& s) {
  s.read(reinterpret_cast<char*>(&value), sizeof(value));
  s.read(reinterpret_cast<char*>(&count_), sizeof(count_));
  s.read(reinterpret_cast<char*>(&mean_), sizeof(mean_));
  s.read(reinterpret_cast<char*>(beliefs_.data()), sizeof(beliefs_));
  return s;
}

std::ostream& SemanticOcTreeNode::writeData(std::ostream& s) const {
  s.write(reinterpret_cast<const char*>(&value), sizeof(value));
  s.write(reinterpret_cast<const char*>(&count_), sizeof(count_));
  s.write(reinterpret_cast<const char*>(&mean_), sizeof(mean_));
  s.write(reinterpret_cast<const char*>(beliefs_.data()), sizeof(beliefs_));
  return s;
}

void SemanticOcTreeNode::setMeanOffsets(float x, float y, float z) {
  const auto step = [](float f) {
    // Clamp in float first (also maps NaN to 0): a float → int conversion
    // out of range is undefined.
    const float scaled = f * static_cast<float>(kMeanSteps);
    if (!(scaled > 0.0f)) return std::uint16_t{0};
    if (scaled >= static_cast<float>(kMeanSteps - 1))
      return static_cast<std::uint16_t>(kMeanSteps - 1);
    return static_cast<std::uint16_t>(scaled);
  };
  mean_ = static_cast<std::uint16_t>(kMeanValidBit | step(x) | (step(y) << 5) | (step(z) << 10));
}

int SemanticOcTreeNode::argmax(int num_classes) const {
  int best = 0;
  for (int c = 1; c < num_classes; ++c) {
    if (beliefs_[static_cast<std::size_t>(c)] > beliefs_[static_cast<std::size_t>(best)]) best = c;
  }
  return best;
}

int SemanticOcTreeNode::probabilities(int num_classes, float* out) const {
  const int best = argmax(num_classes);
  const float top = logBelief(best);
  float sum = 0.0f;
  for (int c = 0; c < num_classes; ++c) {
    out[c] = std::exp(logBelief(c) - top);
    sum += out[c];
  }
  for (int c = 0; c < num_classes; ++c) out[c] /= sum;
  return best;
}

void SemanticOcTreeNode::updateFromChildren() {
  if (children == nullptr) return;
  bool any = false;
  float max_log_odds = -std::numeric_limits<float>::max();
  std::uint64_t count = 0;
  LogBeliefs beliefs;
  beliefs.fill(kUnusedBelief);
  for (unsigned i = 0; i < 8; ++i) {
    const auto* child = static_cast<const SemanticOcTreeNode*>(children[i]);
    if (child == nullptr) continue;
    any = true;
    max_log_odds = std::max(max_log_odds, child->value);
    count += child->count_;
    for (std::size_t c = 0; c < beliefs.size(); ++c) {
      beliefs[c] = std::max(beliefs[c], child->beliefs_[c]);
    }
  }
  if (!any) return;
  value = max_log_odds;
  count_ = static_cast<std::uint16_t>(std::min<std::uint64_t>(count, kMaxObservationCount));
  mean_ = 0;
  beliefs_ = beliefs;
}

std::int16_t SemanticOcTreeNode::quantise(float log_belief) {
  const float q = std::round(log_belief * kLogBeliefScale);
  // kUnusedBelief is reserved for unused slots, so real beliefs stop one above it.
  const float lo = static_cast<float>(kUnusedBelief) + 1.0f;
  return static_cast<std::int16_t>(std::clamp(q, lo, 0.0f));
}

SemanticOcTree::StaticMemberInitializer SemanticOcTree::registration_;

SemanticOcTree::StaticMemberInitializer::StaticMemberInitializer() {
  auto* tree = new SemanticOcTree(0.1);
  tree->clearKeyRays();
  AbstractOcTree::registerTreeType(tree);
}

SemanticOcTree::SemanticOcTree(double resolution_m, int num_classes)
    : OccupancyOcTreeBase<SemanticOcTreeNode>(resolution_m),
      num_classes_(std::clamp(num_classes, 1, kMaxMapClasses)) {
  registration_.ensureLinking();
}

bool SemanticOcTree::isNodeCollapsible(const SemanticOcTreeNode* node) const {
  if (!nodeChildExists(node, 0)) return false;
  const SemanticOcTreeNode* first = getNodeChild(node, 0);
  if (nodeHasChildren(first)) return false;
  for (unsigned i = 1; i < 8; ++i) {
    if (!nodeChildExists(node, i)) return false;
    const SemanticOcTreeNode* child = getNodeChild(node, i);
    if (nodeHasChildren(child) || !(*child == *first)) return false;
  }
  return true;
}

bool SemanticOcTree::pruneNode(SemanticOcTreeNode* node) {
  if (!isNodeCollapsible(node)) return false;
  node->copyData(*getNodeChild(node, 0));
  for (unsigned i = 0; i < 8; ++i) deleteNodeChild(node, i);
  delete[] node->children;
  node->children = nullptr;
  return true;
}

void SemanticOcTree::updateInnerOccupancy() {
  if (root != nullptr) updateInnerRecurs(root, 0);
}

void SemanticOcTree::updateInnerRecurs(SemanticOcTreeNode* node, unsigned depth) {
  if (!nodeHasChildren(node)) return;
  if (depth < tree_depth) {
    for (unsigned i = 0; i < 8; ++i) {
      if (nodeChildExists(node, i)) updateInnerRecurs(getNodeChild(node, i), depth + 1);
    }
  }
  node->updateFromChildren();
}

SemanticOcTreeNode* SemanticOcTree::ensureRoot() {
  if (root == nullptr) {
    root = new SemanticOcTreeNode();
    ++tree_size;
    size_changed = true;
  }
  return root;
}

namespace {

bool sameRecurs(const SemanticOcTree& ta, const SemanticOcTreeNode* a, const SemanticOcTree& tb,
                const SemanticOcTreeNode* b) {
  if ((a == nullptr) != (b == nullptr)) return false;
  if (a == nullptr) return true;
  if (!(*a == *b)) return false;
  if (ta.nodeHasChildren(a) != tb.nodeHasChildren(b)) return false;
  if (!ta.nodeHasChildren(a)) return true;
  for (unsigned i = 0; i < 8; ++i) {
    const bool ea = ta.nodeChildExists(a, i);
    if (ea != tb.nodeChildExists(b, i)) return false;
    if (ea && !sameRecurs(ta, ta.getNodeChild(a, i), tb, tb.getNodeChild(b, i))) return false;
  }
  return true;
}

}  // namespace

bool SemanticOcTree::sameContent(const SemanticOcTree& other) const {
  return resolution == other.resolution && num_classes_ == other.num_classes_ &&
         size() == other.size() && sameRecurs(*this, root, other, other.root);
}

}  // namespace semmap
