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

std::int16_t SemanticOcTreeNode::quantise(float log_belief) {
  const float q = std::round(log_belief * kLogBeliefScale);
  // kUnusedBelief is reserved for unused slots, so real beliefs stop one above it.
  const float lo = static_cast<float>(kUnusedBelief) + 1.0f;
  return static_cast<std::int16_t>(std::clamp(q, lo, 0.0f));
}

int beliefArgmax(const std::int16_t* q, int n) {
  int best = 0;
  for (int c = 1; c < n; ++c) {
    if (q[c] > q[best]) best = c;
  }
  return best;
}

int beliefProbabilities(const std::int16_t* q, int n, float* out) {
  const int best = beliefArgmax(q, n);
  const float top = q[best] / SemanticOcTreeNode::kLogBeliefScale;
  float sum = 0.0f;
  for (int c = 0; c < n; ++c) {
    out[c] = std::exp(q[c] / SemanticOcTreeNode::kLogBeliefScale - top);
    sum += out[c];
  }
  for (int c = 0; c < n; ++c) out[c] /= sum;
  return best;
}

template <int N>
SemanticOcTreeNodeT<N>::SemanticOcTreeNodeT(const SemanticOcTreeNodeT& rhs)
    : SemanticOcTreeNode(), beliefs_(rhs.beliefs_) {
  value = rhs.value;
  count_ = rhs.count_;
  mean_ = rhs.mean_;
  if (rhs.children != nullptr) {
    allocChildren();
    for (unsigned i = 0; i < 8; ++i) {
      if (rhs.children[i] != nullptr) {
        children[i] =
            new SemanticOcTreeNodeT(*static_cast<const SemanticOcTreeNodeT*>(rhs.children[i]));
      }
    }
  }
}

template <int N>
std::istream& SemanticOcTreeNodeT<N>::readData(std::istream& s) {
  s.read(reinterpret_cast<char*>(&value), sizeof(value));
  s.read(reinterpret_cast<char*>(&count_), sizeof(count_));
  s.read(reinterpret_cast<char*>(&mean_), sizeof(mean_));
  s.read(reinterpret_cast<char*>(beliefs_.data()), sizeof(beliefs_));
  return s;
}

template <int N>
std::ostream& SemanticOcTreeNodeT<N>::writeData(std::ostream& s) const {
  s.write(reinterpret_cast<const char*>(&value), sizeof(value));
  s.write(reinterpret_cast<const char*>(&count_), sizeof(count_));
  s.write(reinterpret_cast<const char*>(&mean_), sizeof(mean_));
  s.write(reinterpret_cast<const char*>(beliefs_.data()), sizeof(beliefs_));
  return s;
}

template <int N>
void SemanticOcTreeNodeT<N>::updateFromChildren() {
  if (children == nullptr) return;
  bool any = false;
  float max_log_odds = -std::numeric_limits<float>::max();
  std::uint64_t count = 0;
  LogBeliefs beliefs;
  beliefs.fill(kUnusedBelief);
  for (unsigned i = 0; i < 8; ++i) {
    const auto* child = static_cast<const SemanticOcTreeNodeT*>(children[i]);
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

template class SemanticOcTreeNodeT<4>;
template class SemanticOcTreeNodeT<8>;
template class SemanticOcTreeNodeT<16>;
template class SemanticOcTreeNodeT<32>;

namespace {

/// The prototype that reads .ot files of the single tree size before issue
/// 15 ("SemanticOcTree_v1": 16 slots, the node layout of
/// SemanticOcTree16_v2): the factory calls create(), which makes an
/// ordinary 16-slot tree, so the file reads back as a SemanticOcTreeT<16>.
class LegacyTreeV1Prototype final : public SemanticOcTreeT<16> {
 public:
  LegacyTreeV1Prototype() : SemanticOcTreeT<16>(0.1) {}
  std::string getTreeType() const override { return std::string(kLegacySemanticTreeType); }
  /// AbstractOcTree::registerTreeType is protected: a tree class calls it.
  static void registerPrototype(octomap::AbstractOcTree* tree) { registerTreeType(tree); }
};

}  // namespace

/// Registers the prototypes in OctoMap's classIDMapping once per process
/// (OctoMap's documented pattern, as in ColorOcTree). One object for every
/// size, referenced from each tree's constructor (ensureLinking) so a
/// program that builds trees keeps it even when linked statically.
class SemanticOcTreeRegistration {
 public:
  SemanticOcTreeRegistration() {
    registerPrototype(new SemanticOcTreeT<4>(0.1));
    registerPrototype(new SemanticOcTreeT<8>(0.1));
    registerPrototype(new SemanticOcTreeT<16>(0.1));
    registerPrototype(new SemanticOcTreeT<32>(0.1));
    registerPrototype(new LegacyTreeV1Prototype());
  }
  void ensureLinking() {}

 private:
  // The factory owns the prototypes for the life of the process; they need
  // no key ray buffers.
  template <class Tree>
  static void registerPrototype(Tree* tree) {
    tree->clearKeyRays();
    LegacyTreeV1Prototype::registerPrototype(tree);
  }
};

namespace {
SemanticOcTreeRegistration registration;
}  // namespace

template <int N>
SemanticOcTreeT<N>::SemanticOcTreeT(double resolution_m, int num_classes)
    : octomap::OccupancyOcTreeBase<NodeType>(resolution_m),
      num_classes_(std::clamp(num_classes, 1, N)) {
  registration.ensureLinking();
}

template <int N>
SemanticOcTreeT<N>* SemanticOcTreeT<N>::create() const {
  return new SemanticOcTreeT(this->resolution, num_classes_);
}

template <int N>
std::string SemanticOcTreeT<N>::getTreeType() const {
  return semanticTreeTypeName(N);
}

template <int N>
bool SemanticOcTreeT<N>::isNodeCollapsible(const NodeType* node) const {
  if (!this->nodeChildExists(node, 0)) return false;
  const NodeType* first = this->getNodeChild(node, 0);
  if (this->nodeHasChildren(first)) return false;
  for (unsigned i = 1; i < 8; ++i) {
    if (!this->nodeChildExists(node, i)) return false;
    const NodeType* child = this->getNodeChild(node, i);
    if (this->nodeHasChildren(child) || !(*child == *first)) return false;
  }
  return true;
}

template <int N>
void SemanticOcTreeT<N>::updateInnerOccupancy() {
  if (this->root != nullptr) updateInnerRecurs(this->root, 0);
}

template <int N>
void SemanticOcTreeT<N>::updateInnerRecurs(NodeType* node, unsigned depth) {
  if (!this->nodeHasChildren(node)) return;
  if (depth < this->tree_depth) {
    for (unsigned i = 0; i < 8; ++i) {
      if (this->nodeChildExists(node, i)) updateInnerRecurs(this->getNodeChild(node, i), depth + 1);
    }
  }
  node->updateFromChildren();
}

template <int N>
typename SemanticOcTreeT<N>::NodeType* SemanticOcTreeT<N>::ensureRoot() {
  if (this->root == nullptr) {
    this->root = new NodeType();
    ++this->tree_size;
    this->size_changed = true;
  }
  return this->root;
}

namespace {

template <class Tree, class Node>
bool sameRecurs(const Tree& ta, const Node* a, const Tree& tb, const Node* b) {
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

template <int N>
bool SemanticOcTreeT<N>::sameContent(const SemanticOcTreeT& other) const {
  return this->resolution == other.resolution && num_classes_ == other.num_classes_ &&
         this->size() == other.size() && sameRecurs(*this, this->root, other, other.root);
}

template class SemanticOcTreeT<4>;
template class SemanticOcTreeT<8>;
template class SemanticOcTreeT<16>;
template class SemanticOcTreeT<32>;

}  // namespace semmap
