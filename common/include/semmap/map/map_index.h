#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/class_table.h"
#include "semmap/map/semantic_map.h"

namespace semmap {

/// One occupied, labelled leaf voxel of a map snapshot.
struct IndexedVoxel {
  std::array<std::uint16_t, 3> key{0, 0, 0};           ///< OctoMap key at leaf depth
  ClassId label = 0;                                   ///< argmax class
  float confidence = 0.0f;                             ///< probability of the argmax class
  Eigen::Vector3f center_W = Eigen::Vector3f::Zero();  ///< voxel centre, metres
  const SemanticOcTreeNode* node = nullptr;  ///< the map's leaf (pruned leaves: the big leaf)
  /// Bel(label) − the runner-up class's belief, in [0, 1]. Copied here (as
  /// is the count) so object queries over a million voxels do not chase
  /// every node pointer into the tree.
  float margin = 0.0f;
  std::uint16_t observations = 0;  ///< the leaf's observation count
};

/// Where the surface lies inside an indexed voxel, for rendering: the
/// voxel's mean measured point, a normal fitted to the mean points of its
/// 3×3×3 neighbourhood (least squares plane, the smallest principal axis),
/// and the part of the cube the surface is believed to fill.
struct VoxelSurfel {
  /// Mean of the points fused into the voxel; the centre when the map has
  /// no mean point for it (maps of format version 1).
  Eigen::Vector3f point_W = Eigen::Vector3f::Zero();
  /// Unit normal (sign arbitrary); zero when fewer than 3 of the 27 voxels
  /// are indexed, or their points do not span a plane.
  Eigen::Vector3f normal_W = Eigen::Vector3f::Zero();
  /// The surface's extent inside the cube per world axis, in 1/255 of the
  /// voxel edge from its minimum corner: [0, 255] except at the rim of a
  /// surface. There (no neighbour on one side along an axis that lies in
  /// the surface's plane) the surface ends inside the voxel, and since
  /// points spread evenly over the part the surface fills, that part reaches
  /// about twice the mean point's offset from the filled side.
  std::array<std::uint8_t, 3> extent_lo{0, 0, 0};
  std::array<std::uint8_t, 3> extent_hi{255, 255, 255};
};

/// A read-only snapshot of a SemanticMap's occupied voxels laid out for
/// views and queries, which OctoMap's pointer tree serves badly:
///  - the voxels (occupied and observed at least once) in one array, grouped
///    by blocks of 8×8×8 voxels, each block with its world box, so a
///    renderer culls whole blocks against a frustum and a box query visits
///    only the blocks it overlaps;
///  - a dense 512-slot table per block, so key → voxel is one hash probe per
///    block plus an array read (back-projection and 3D neighbourhoods);
///  - per class, the voxels whose argmax is that class (object queries);
///  - per voxel, a VoxelSurfel (renderer).
/// Leaves that pruning made coarser than the leaf size are expanded into
/// leaf-size voxels sharing the same node.
///
/// Memory: 40 B per voxel, 32 B per surfel (counted by memoryBytes()
/// whether or not surfels() ran yet), plus 2 KiB per non-empty block
/// (surface maps fill about 60–120 of a block's 512 slots, i.e. 17–35 B
/// more per voxel).
///
/// Lifetime and threads: holds pointers into the map's tree, so it is valid
/// only while the map is neither modified nor destroyed; rebuild it after
/// integrate(). Immutable after build(); const methods are thread safe.
class MapIndex {
 public:
  static constexpr int kBlockShift = 3;
  static constexpr int kBlockSide = 1 << kBlockShift;
  static constexpr int kBlockVoxels = kBlockSide * kBlockSide * kBlockSide;

  struct Block {
    std::array<std::uint16_t, 3> block_key{0, 0, 0};  ///< voxel key >> kBlockShift
    std::uint32_t first = 0;                          ///< into voxels()
    std::uint32_t count = 0;
    Eigen::Vector3f min_W = Eigen::Vector3f::Zero();  ///< box of the whole block
    Eigen::Vector3f max_W = Eigen::Vector3f::Zero();
  };

  /// Snapshot of `map` (which must outlive the index). O(leaves).
  static MapIndex build(const SemanticMap& map);

  MapIndex(MapIndex&&) noexcept = default;
  MapIndex& operator=(MapIndex&&) noexcept = default;
  MapIndex(const MapIndex&) = delete;
  MapIndex& operator=(const MapIndex&) = delete;

  const SemanticMap& map() const { return *map_; }
  double voxelSizeM() const { return resolution_; }
  int numClasses() const { return num_classes_; }

  std::size_t size() const { return voxels_.size(); }
  bool empty() const { return voxels_.empty(); }
  const std::vector<IndexedVoxel>& voxels() const { return voxels_; }
  /// One per voxel, in voxels() order. Computed on the first call (a pass
  /// over every voxel's 27-neighbourhood, about as long as build() itself),
  /// once, thread safe: queries that never render never pay for it.
  const std::vector<VoxelSurfel>& surfels() const;
  const std::vector<Block>& blocks() const { return blocks_; }
  /// Indices into voxels() of the voxels whose argmax is `c` (empty for an
  /// unknown class).
  const std::vector<std::uint32_t>& voxelsOfClass(ClassId c) const;

  /// Voxel index for a leaf key, or -1 when that voxel is not in the index.
  std::int32_t find(std::uint32_t kx, std::uint32_t ky, std::uint32_t kz) const;
  /// The kBlockVoxels slots (voxel index or −1; local index
  /// x | y << 3 | z << 6 of the key's low 3 bits) of the block holding block
  /// key (bx, by, bz) = voxel key >> kBlockShift, or nullptr when that block
  /// is empty. Lets a caller that walks neighbouring voxels skip the hash.
  const std::int32_t* blockSlots(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) const;
  /// Key → voxel lookups around one voxel for walks over neighbourhoods
  /// (plane fits, connected components): the slot tables of the 3×3×3
  /// blocks around the current voxel's block are fetched on first use and
  /// kept while the walk stays in that block, so a walk in voxel order
  /// (block-major) pays an array read per neighbour instead of a hash probe.
  /// One per walking thread; the index must outlive it.
  class Neighbourhood {
   public:
    explicit Neighbourhood(const MapIndex& index) : index_(index) {}
    /// Voxel index of the voxel at key + (dx, dy, dz), each in −1..1, or −1.
    std::int32_t find(const std::array<std::uint16_t, 3>& key, int dx, int dy, int dz);

   private:
    const MapIndex& index_;
    bool has_block_ = false;
    std::uint32_t bx_ = 0, by_ = 0, bz_ = 0;
    std::uint32_t fetched_ = 0;  // bit b: slots_[b] is valid
    std::array<const std::int32_t*, 27> slots_{};
  };
  /// Voxel index of the voxel containing p_W, or -1.
  std::int32_t findPoint(const Eigen::Vector3d& p_W) const;
  /// Leaf key of a world point; false outside the addressable cube.
  bool pointToKey(const Eigen::Vector3d& p_W, std::array<std::uint32_t, 3>& key) const;
  /// World centre of a leaf key.
  Eigen::Vector3d keyToCenter(std::uint32_t kx, std::uint32_t ky, std::uint32_t kz) const;

  /// Heap bytes held by the index.
  std::size_t memoryBytes() const;

 private:
  MapIndex() = default;
  std::int32_t findBlock(std::uint64_t packed_block_key) const;
  void computeSurfels(std::vector<VoxelSurfel>& surfels) const;

  const SemanticMap* map_ = nullptr;
  double resolution_ = 0.0;
  double inv_resolution_ = 0.0;
  int num_classes_ = 0;
  std::vector<IndexedVoxel> voxels_;
  struct LazySurfels {
    std::once_flag once;
    std::vector<VoxelSurfel> surfels;
  };
  /// Behind a pointer so the index stays movable.
  std::unique_ptr<LazySurfels> surfels_ = std::make_unique<LazySurfels>();
  std::vector<Block> blocks_;
  /// kBlockVoxels voxel indices (−1 = none) per block, in blocks_ order.
  std::vector<std::int32_t> block_slots_;
  /// Open addressing: packed block key → block index, capacity a power of 2.
  std::vector<std::uint64_t> hash_keys_;
  std::vector<std::int32_t> hash_values_;
  int hash_shift_ = 64;
  std::vector<std::vector<std::uint32_t>> by_class_;
};

}  // namespace semmap
