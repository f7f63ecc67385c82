#pragma once

#include <string>
#include <string_view>

#include <octomap/OccupancyOcTreeBase.h>

#include "semmap/map/semantic_octree_node.h"

namespace semmap {

/// The `.ot` type name of the tree with N belief slots.
constexpr const char* semanticTreeTypeName(int slots) {
  switch (slots) {
    case 4:
      return "SemanticOcTree4_v2";
    case 8:
      return "SemanticOcTree8_v2";
    case 16:
      return "SemanticOcTree16_v2";
    case 32:
      return "SemanticOcTree32_v2";
    default:
      return "";
  }
}

/// The `.ot` type name of the one tree size before issue 15 (16 slots, the
/// same node layout as SemanticOcTree16_v2). Still registered, so those
/// files read back, as a SemanticOcTreeT<16>.
inline constexpr std::string_view kLegacySemanticTreeType = "SemanticOcTree_v1";

/// The OctoMap tree of a semantic map with up to N classes (N one of
/// kBeliefSlotSizes; type semanticTreeTypeName(N), e.g.
/// "SemanticOcTree8_v2").
///
/// A plain data structure: integration, persistence and statistics live in
/// SemanticMap, which owns one of the four sizes. The class count is not
/// stored by OctoMap's .ot format; trees read through AbstractOcTree::read
/// report N classes and the unused slots hold kUnusedBelief.
///
/// Why templates over the slot count: a node's beliefs must be inline (a
/// pointer to out-of-line beliefs costs 8 B plus a second allocation, more
/// than the slots it saves) and OctoMap's trees are templates over their
/// node type, so each size is its own node and tree type. Our member bodies
/// are compiled once per size in semantic_octree.cpp (explicit
/// instantiations, declared extern below). OctoMap's own bodies stay
/// implicit: the tree walks of integration inline its small accessors
/// (getNodeChild, nodeChildExists), which an extern declaration would stop.
/// Only common/src/map and tests include this header; the rest of the
/// engine sees SemanticMap and SemanticOcTreeNode (semantic_octree_node.h).
///
/// Registered with OctoMap's tree factory when the engine library loads, so
/// `octomap::AbstractOcTree::read(file)` returns a SemanticOcTreeT<N> for
/// our .ot files in every binary that links semmap_map (a SHARED library,
/// so the static registration is never dropped: TOOLCHAIN.md pitfall 7).
///
/// Pruning: isNodeCollapsible requires the 8 children to be equal under
/// SemanticOcTreeNodeT::operator==, so label differences are never pruned
/// away. Integration prunes only free space of the full ray cast mode;
/// prune() may be called explicitly.
///
/// Not safe for concurrent writes (OctoMap trees are not); concurrent const
/// reads are fine while no one writes.
template <int N>
class SemanticOcTreeT : public octomap::OccupancyOcTreeBase<SemanticOcTreeNodeT<N>> {
 public:
  using NodeType = SemanticOcTreeNodeT<N>;
  static constexpr int kSlots = N;

  explicit SemanticOcTreeT(double resolution_m, int num_classes = N);
  SemanticOcTreeT(const SemanticOcTreeT& rhs) = default;  ///< deep copy

  SemanticOcTreeT* create() const override;
  std::string getTreeType() const override;

  /// OctoMap's pruneNode asks this (virtual) before it merges children.
  bool isNodeCollapsible(const NodeType* node) const override;

  /// Recomputes every inner node's summary (occupancy and semantics) from
  /// its children; hides OccupancyOcTreeBase::updateInnerOccupancy, which
  /// is not virtual. Full traversal: integration updates only the touched
  /// paths and does not need it.
  void updateInnerOccupancy();

  int numClasses() const { return num_classes_; }

  /// Structural and payload equality of two trees (same nodes at the same
  /// places, equal payloads, same resolution and class count).
  bool sameContent(const SemanticOcTreeT& other) const;

  /// For SemanticMap, which builds the tree itself during integration.
  NodeType* mutableRoot() { return this->root; }
  NodeType* ensureRoot();
  void markSizeChanged() { this->size_changed = true; }

 private:
  void updateInnerRecurs(NodeType* node, unsigned depth);

  int num_classes_;
};

using SemanticOcTree4 = SemanticOcTreeT<4>;
using SemanticOcTree8 = SemanticOcTreeT<8>;
using SemanticOcTree16 = SemanticOcTreeT<16>;
using SemanticOcTree32 = SemanticOcTreeT<32>;

extern template class SemanticOcTreeT<4>;
extern template class SemanticOcTreeT<8>;
extern template class SemanticOcTreeT<16>;
extern template class SemanticOcTreeT<32>;

}  // namespace semmap
