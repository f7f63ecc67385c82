#pragma once

#include <array>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <type_traits>

#include <octomap/OcTreeNode.h>
#include <octomap/OccupancyOcTreeBase.h>

namespace semmap {

class SemanticOcTree;

/// Classes a map voxel can hold. Class tables with more are rejected by the
/// map (the engine-wide kMaxClasses is larger; the map keeps its per-voxel
/// payload fixed so every node has the same small size).
inline constexpr int kMaxMapClasses = 16;

/// One voxel of the semantic map.
///
/// Payload on top of OctoMap's occupancy log-odds (`getLogOdds()`):
///  - per-class normalised log beliefs log Bel(c) ≤ 0, quantised to int16 in
///    units of 1/kLogBeliefScale nats (resolution ≈ 0.001 nats, i.e. 0.1 %
///    relative probability; range down to −32 nats, well below any floor
///    MapOptions accepts). Slots ≥ the map's class count hold kUnusedBelief.
///  - the number of observations that updated the class beliefs (one per
///    frame under the per-frame average model, one per pixel under the
///    independent model; maps of file format ≤ 2 counted pixels), a uint16
///    that saturates at kMaxObservationCount: the evidence cap
///    (MapOptions::evidence_cap) and the mean point's weight read it;
///  - the mean of the measured points that fell into the voxel (a running
///    mean over all observations), as three 5-bit offsets from the voxel's
///    minimum corner in units of 1/32 voxel (each value q stands for
///    (q + 0.5) / 32) plus a valid bit, 16 bits in all. Renderers draw the
///    voxel at this point instead of its centre: noise-free points on a
///    plane average onto the plane, so the surface is recovered to 1/64
///    voxel instead of ±1/2. Maps without it (format version 1) report the
///    centre. For a pruned leaf coarser than the leaf size the offsets are
///    relative to each leaf-size voxel it covers (pruning merges only equal
///    children, so they all carried the same offsets).
/// sizeof is 48 bytes (count and mean sit in OcTreeNode's tail padding).
///
/// Leaves hold the evidence. Inner nodes hold summaries, recomputed from the
/// children after every integration: occupancy = max of the children (as
/// OctoMap), beliefs = per-class max of the children (an upper bound: a query
/// for class c can skip a subtree whose max for c is below its threshold),
/// count = sum of the children (saturating), no mean point.
///
/// operator== compares occupancy, beliefs, count and mean point, so pruning
/// merges only children that carry identical payloads.
class SemanticOcTreeNode : public octomap::OcTreeNode {
 public:
  friend class SemanticOcTree;  // pruning manages the children array
  static constexpr float kLogBeliefScale = 1024.0f;
  static constexpr std::int16_t kUnusedBelief = INT16_MIN;
  static constexpr std::uint32_t kMaxObservationCount = 0xFFFF;
  /// Steps of the mean point's offsets per voxel edge.
  static constexpr int kMeanSteps = 32;
  /// Bit of the packed mean point that says it is set.
  static constexpr std::uint16_t kMeanValidBit = 0x8000;
  using LogBeliefs = std::array<std::int16_t, kMaxMapClasses>;

  SemanticOcTreeNode();
  /// Deep copy with children of this type (OctoMap's base copy constructor
  /// would slice the children to OcTreeDataNode<float>).
  SemanticOcTreeNode(const SemanticOcTreeNode& rhs);
  SemanticOcTreeNode& operator=(const SemanticOcTreeNode&) = delete;

  bool operator==(const SemanticOcTreeNode& rhs) const {
    return value == rhs.value && count_ == rhs.count_ && mean_ == rhs.mean_ &&
           beliefs_ == rhs.beliefs_;
  }
  /// Copies the payload only, not the children (OctoMap contract).
  void copyData(const SemanticOcTreeNode& from) {
    value = from.value;
    count_ = from.count_;
    mean_ = from.mean_;
    beliefs_ = from.beliefs_;
  }

  /// OctoMap .ot node layout, fixed little-endian: float log-odds, uint16
  /// count, uint16 packed mean point, 16 × int16 beliefs (40 bytes). Trees
  /// written before the mean point existed stored a uint32 count in the
  /// same 4 bytes; they read back with their count (when below 65536) and
  /// no mean point.
  std::istream& readData(std::istream& s);
  std::ostream& writeData(std::ostream& s) const;

  std::uint32_t observationCount() const { return count_; }
  /// Saturates at kMaxObservationCount.
  void setObservationCount(std::uint32_t count) {
    count_ =
        static_cast<std::uint16_t>(count < kMaxObservationCount ? count : kMaxObservationCount);
  }
  /// True once at least one class observation reached this voxel.
  bool hasObservations() const { return count_ > 0; }

  /// True when the mean point was recorded (see the class comment).
  bool hasMeanPoint() const { return (mean_ & kMeanValidBit) != 0; }
  /// The mean point's offset from the voxel's minimum corner along axis a
  /// (0 = x, 1 = y, 2 = z), in voxels, in (0, 1); 0.5 (the centre) when no
  /// mean point is recorded.
  float meanOffset(int a) const {
    if (!hasMeanPoint()) return 0.5f;
    const int q = (mean_ >> (5 * a)) & (kMeanSteps - 1);
    return (static_cast<float>(q) + 0.5f) / static_cast<float>(kMeanSteps);
  }
  /// Records offsets in voxels (clamped to [0, 1)), quantised to 1/32.
  void setMeanOffsets(float x, float y, float z);
  void clearMeanPoint() { mean_ = 0; }
  std::uint16_t packedMeanPoint() const { return mean_; }
  void setPackedMeanPoint(std::uint16_t packed) { mean_ = packed; }

  /// Quantised normalised log belief of class c (< kMaxMapClasses).
  std::int16_t quantisedLogBelief(int c) const { return beliefs_[static_cast<std::size_t>(c)]; }
  float logBelief(int c) const { return beliefs_[static_cast<std::size_t>(c)] / kLogBeliefScale; }
  const LogBeliefs& quantisedLogBeliefs() const { return beliefs_; }
  void setQuantisedLogBeliefs(const LogBeliefs& beliefs) { beliefs_ = beliefs; }
  void setQuantisedLogBelief(int c, std::int16_t q) { beliefs_[static_cast<std::size_t>(c)] = q; }

  /// Normalised probabilities of the first num_classes classes into `out`
  /// (sums to 1 up to rounding). Returns the argmax (lowest index on ties).
  int probabilities(int num_classes, float* out) const;
  /// Argmax over the first num_classes classes (lowest index on ties).
  int argmax(int num_classes) const;

  /// Inner-node summary from the existing children; see the class comment.
  void updateFromChildren();

  static std::int16_t quantise(float log_belief);

 private:
  std::uint16_t count_ = 0;
  std::uint16_t mean_ = 0;
  LogBeliefs beliefs_;
};

static_assert(sizeof(SemanticOcTreeNode) <= 48, "keep the voxel small: it multiplies by millions");
static_assert(std::is_trivially_copyable_v<SemanticOcTreeNode::LogBeliefs>);

/// The OctoMap tree of the semantic map (type "SemanticOcTree_v1").
///
/// A plain data structure: integration, persistence and statistics live in
/// SemanticMap, which owns one. The class count is not stored by OctoMap's
/// .ot format; trees read through AbstractOcTree::read report
/// kMaxMapClasses and the unused slots hold kUnusedBelief.
///
/// Registered with OctoMap's tree factory when the engine library loads, so
/// `octomap::AbstractOcTree::read(file)` returns a SemanticOcTree for our .ot
/// files in every binary that links semmap_map (a SHARED library, so the
/// static registration is never dropped: TOOLCHAIN.md pitfall 7).
///
/// Pruning: isNodeCollapsible requires the 8 children to be equal under
/// SemanticOcTreeNode::operator==, so label differences are never pruned
/// away. Integration never prunes; prune() may be called explicitly.
///
/// Not safe for concurrent writes (OctoMap trees are not); concurrent const
/// reads are fine while no one writes.
class SemanticOcTree : public octomap::OccupancyOcTreeBase<SemanticOcTreeNode> {
 public:
  static constexpr const char* kTreeType = "SemanticOcTree_v1";

  explicit SemanticOcTree(double resolution_m, int num_classes = kMaxMapClasses);
  SemanticOcTree(const SemanticOcTree& rhs) = default;  ///< deep copy

  SemanticOcTree* create() const override { return new SemanticOcTree(resolution, num_classes_); }
  std::string getTreeType() const override { return kTreeType; }

  bool isNodeCollapsible(const SemanticOcTreeNode* node) const override;
  bool pruneNode(SemanticOcTreeNode* node) override;

  /// Recomputes every inner node's summary (occupancy and semantics) from
  /// its children; hides OccupancyOcTreeBase::updateInnerOccupancy, which
  /// is not virtual. Full traversal: integration updates only the touched
  /// paths and does not need it.
  void updateInnerOccupancy();

  int numClasses() const { return num_classes_; }

  /// Structural and payload equality of two trees (same nodes at the same
  /// places, equal payloads, same resolution and class count).
  bool sameContent(const SemanticOcTree& other) const;

  /// For SemanticMap, which builds the tree itself during integration.
  SemanticOcTreeNode* mutableRoot() { return root; }
  SemanticOcTreeNode* ensureRoot();
  void markSizeChanged() { size_changed = true; }

 private:
  void updateInnerRecurs(SemanticOcTreeNode* node, unsigned depth);

  int num_classes_;

  /// Registers the prototype in OctoMap's classIDMapping once per process
  /// (OctoMap's documented pattern, as in ColorOcTree).
  class StaticMemberInitializer {
   public:
    StaticMemberInitializer();
    void ensureLinking() {}
  };
  static StaticMemberInitializer registration_;
};

}  // namespace semmap
