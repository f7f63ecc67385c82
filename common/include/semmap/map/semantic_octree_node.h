#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <type_traits>

#include <octomap/OcTreeKey.h>
#include <octomap/OcTreeNode.h>

namespace semmap {

/// Classes a map voxel can hold. Class tables with more are rejected by the
/// map (the engine-wide kMaxClasses is larger: a voxel's beliefs multiply by
/// millions, so the map offers a few fixed node sizes instead).
inline constexpr int kMaxMapClasses = 32;

/// The node sizes a map can be built with: belief slots per voxel. A map
/// takes the smallest size that holds its class count (beliefSlotsFor), so
/// a 5-class map pays for 8 slots, not 32. Each size is its own OctoMap node
/// and tree type (SemanticOcTreeNodeT<N>, SemanticOcTreeT<N>).
inline constexpr std::array<int, 4> kBeliefSlotSizes = {4, 8, 16, 32};

/// The smallest of kBeliefSlotSizes that holds num_classes classes; 0 when
/// none does (num_classes < 1 or > kMaxMapClasses).
constexpr int beliefSlotsFor(int num_classes) {
  if (num_classes < 1) return 0;
  for (const int slots : kBeliefSlotSizes) {
    if (num_classes <= slots) return slots;
  }
  return 0;
}

template <int N>
class SemanticOcTreeNodeT;
template <int N>
class SemanticOcTreeT;

/// One voxel of the semantic map: what every node size has in common. The
/// class beliefs live in SemanticOcTreeNodeT<N>, the type every node of a
/// tree actually has; code that only needs occupancy, counts, mean points
/// and the tree's structure works on this type whatever the size, and reads
/// beliefs through the map (SemanticMap::quantisedLogBeliefs), which knows
/// the size.
///
/// Payload on top of OctoMap's occupancy log-odds (`getLogOdds()`):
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
/// Both sit in OcTreeNode's 4 bytes of tail padding: sizeof is 16, the same
/// as OctoMap's OcTreeNode.
///
/// Inner nodes hold summaries, recomputed from the children after every
/// integration: occupancy = max of the children (as OctoMap), count = sum of
/// the children (saturating), no mean point (beliefs: SemanticOcTreeNodeT).
class SemanticOcTreeNode : public octomap::OcTreeNode {
 public:
  static constexpr float kLogBeliefScale = 1024.0f;
  static constexpr std::int16_t kUnusedBelief = INT16_MIN;
  static constexpr std::uint32_t kMaxObservationCount = 0xFFFF;
  /// Steps of the mean point's offsets per voxel edge.
  static constexpr int kMeanSteps = 32;
  /// Bit of the packed mean point that says it is set.
  static constexpr std::uint16_t kMeanValidBit = 0x8000;

  SemanticOcTreeNode(const SemanticOcTreeNode&) = delete;
  SemanticOcTreeNode& operator=(const SemanticOcTreeNode&) = delete;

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

  /// The tree's structure without the tree object (same answers as
  /// OcTreeBaseImpl::nodeHasChildren / getNodeChild): true when at least
  /// one child exists.
  bool hasChildren() const {
    if (children == nullptr) return false;
    for (unsigned i = 0; i < 8; ++i) {
      if (children[i] != nullptr) return true;
    }
    return false;
  }
  /// Child i (0..7, OctoMap's child order), nullptr when absent.
  const SemanticOcTreeNode* child(unsigned i) const {
    return children == nullptr ? nullptr : static_cast<const SemanticOcTreeNode*>(children[i]);
  }

  static std::int16_t quantise(float log_belief);

 protected:
  SemanticOcTreeNode() = default;
  ~SemanticOcTreeNode() = default;

  std::uint16_t count_ = 0;
  std::uint16_t mean_ = 0;
};

static_assert(sizeof(SemanticOcTreeNode) == sizeof(octomap::OcTreeNode),
              "count and mean point belong in OcTreeNode's tail padding");

/// Argmax of q[0..n) (lowest index on ties).
int beliefArgmax(const std::int16_t* q, int n);
/// Normalised probabilities of the quantised log beliefs q[0..n) into out
/// (sums to 1 up to rounding); returns the argmax (lowest index on ties).
int beliefProbabilities(const std::int16_t* q, int n, float* out);

/// A voxel of a map with up to N classes: SemanticOcTreeNode plus N
/// per-class normalised log beliefs log Bel(c) ≤ 0, quantised to int16 in
/// units of 1/kLogBeliefScale nats (resolution ≈ 0.001 nats, i.e. 0.1 %
/// relative probability; range down to −32 nats, well below any floor
/// MapOptions accepts). Slots ≥ the map's class count hold kUnusedBelief.
/// The beliefs are inline (no pointer, no second allocation): sizeof is
/// 16 + 2N rounded to 8, i.e. 24, 32, 48 and 80 bytes for 4, 8, 16 and 32
/// slots (glibc chunks of 32, 48, 64 and 96 bytes).
///
/// Inner nodes' beliefs are the per-class max of the children (an upper
/// bound: a query for class c can skip a subtree whose max for c is below
/// its threshold). operator== compares occupancy, beliefs, count and mean
/// point, so pruning merges only children that carry identical payloads.
///
/// Small inline accessors only; the copy constructor, the .ot node I/O and
/// the inner summary are compiled once per size in semantic_octree.cpp.
template <int N>
class SemanticOcTreeNodeT final : public SemanticOcTreeNode {
 public:
  static_assert(N >= 1 && N <= kMaxMapClasses);
  static constexpr int kSlots = N;
  using LogBeliefs = std::array<std::int16_t, N>;

  SemanticOcTreeNodeT() { beliefs_.fill(kUnusedBelief); }
  /// Deep copy with children of this type (OctoMap's base copy constructor
  /// would slice the children to OcTreeDataNode<float>).
  SemanticOcTreeNodeT(const SemanticOcTreeNodeT& rhs);
  SemanticOcTreeNodeT& operator=(const SemanticOcTreeNodeT&) = delete;

  bool operator==(const SemanticOcTreeNodeT& rhs) const {
    return value == rhs.value && count_ == rhs.count_ && mean_ == rhs.mean_ &&
           beliefs_ == rhs.beliefs_;
  }
  /// Copies the payload only, not the children (OctoMap contract).
  void copyData(const SemanticOcTreeNodeT& from) {
    value = from.value;
    count_ = from.count_;
    mean_ = from.mean_;
    beliefs_ = from.beliefs_;
  }

  /// OctoMap .ot node layout, fixed little-endian: float log-odds, uint16
  /// count, uint16 packed mean point, N × int16 beliefs (8 + 2N bytes).
  /// 16-slot trees written before the mean point existed stored a uint32
  /// count in the same 4 bytes; they read back with their count (when below
  /// 65536) and no mean point.
  std::istream& readData(std::istream& s);
  std::ostream& writeData(std::ostream& s) const;

  /// Quantised normalised log belief of class c (< N).
  std::int16_t quantisedLogBelief(int c) const { return beliefs_[static_cast<std::size_t>(c)]; }
  float logBelief(int c) const { return beliefs_[static_cast<std::size_t>(c)] / kLogBeliefScale; }
  const LogBeliefs& quantisedLogBeliefs() const { return beliefs_; }
  void setQuantisedLogBeliefs(const LogBeliefs& beliefs) { beliefs_ = beliefs; }
  void setQuantisedLogBelief(int c, std::int16_t q) { beliefs_[static_cast<std::size_t>(c)] = q; }

  /// Normalised probabilities of the first num_classes (≤ N) classes into
  /// `out`; returns the argmax (lowest index on ties).
  int probabilities(int num_classes, float* out) const {
    return beliefProbabilities(beliefs_.data(), num_classes, out);
  }
  /// Argmax over the first num_classes classes (lowest index on ties).
  int argmax(int num_classes) const { return beliefArgmax(beliefs_.data(), num_classes); }

  /// Inner-node summary from the existing children; see the class comment.
  void updateFromChildren();

 private:
  LogBeliefs beliefs_;
};

static_assert(sizeof(SemanticOcTreeNodeT<4>) == 24);
static_assert(sizeof(SemanticOcTreeNodeT<8>) == 32);
static_assert(sizeof(SemanticOcTreeNodeT<16>) == 48);
static_assert(sizeof(SemanticOcTreeNodeT<32>) == 80);

extern template class SemanticOcTreeNodeT<4>;
extern template class SemanticOcTreeNodeT<8>;
extern template class SemanticOcTreeNodeT<16>;
extern template class SemanticOcTreeNodeT<32>;

}  // namespace semmap
