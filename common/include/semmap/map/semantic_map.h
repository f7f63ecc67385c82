#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <variant>
#include <vector>

#include <octomap/AbstractOccupancyOcTree.h>
#include <Eigen/Geometry>

#include "semmap/camera/class_probability_image.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"
#include "semmap/map/map_frame_update.h"
#include "semmap/map/map_options.h"
#include "semmap/map/semantic_octree_node.h"

namespace semmap {

/// Which labeller produced the distributions fused into a map, stored in the
/// map file so a saved map says what its classes mean and where they came
/// from (SPEC §5).
struct ModelInfo {
  std::string name;     ///< e.g. the forest file's model name; may be empty
  std::string version;  ///< free text, e.g. "forest-v1 2026-12-13"
  /// The labeller stride the map's frames are labelled with (1 = every
  /// pixel), so an imported map is fused on as it was (map format ≥ 5).
  int label_stride = 1;
  friend bool operator==(const ModelInfo&, const ModelInfo&) = default;
};

/// What one integrate() call did. Counts are pixels unless named otherwise.
struct IntegrationStats {
  std::size_t pixels_with_distribution = 0;   ///< valid in the probability image
  std::size_t points_integrated = 0;          ///< landed in a voxel
  std::size_t points_out_of_depth_range = 0;  ///< depth invalid or outside [min,max]
  std::size_t points_outside_map = 0;         ///< beyond the octree's addressable cube
  std::size_t voxels_updated = 0;             ///< distinct voxels whose beliefs changed
  std::size_t voxels_created = 0;
  std::size_t free_space_rays = 0;
  std::size_t free_space_cells = 0;  ///< distinct free-space cells visited
  std::size_t voxels_freed = 0;      ///< voxels (leaves) that received a miss
  /// Free leaves created in unknown space (FreeSpaceMode::kFullRayCast).
  std::size_t free_voxels_created = 0;
  double elapsed_ms = 0.0;
  double keys_ms = 0.0;        ///< back-projection and per-voxel accumulation
  double tree_ms = 0.0;        ///< sorting and the tree update
  double free_space_ms = 0.0;  ///< ray marching and misses
};

/// Counts for limits and statistics; O(1) to read.
struct MapCounts {
  std::size_t leaf_voxels = 0;      ///< leaves (observed voxels, occupied or not)
  std::size_t occupied_voxels = 0;  ///< leaves above the occupancy threshold
  std::size_t inner_nodes = 0;      ///< nodes with children
};

/// What the map remembers of the views of one block of 8×8×8 leaf voxels
/// (issue 22: how many views support an object, from how many directions,
/// from what range, and when it was last seen). Kept per block, not per
/// voxel: 40 B per block is 0.08 B per voxel of a full block.
struct BlockViews {
  /// Frames that put at least one surface point into the block.
  std::uint32_t views = 0;
  /// Σ over those frames of the unit vector from the camera to the block
  /// centre (world frame): |Σ| / views near 1 means one direction.
  float direction_sum[3] = {0.0f, 0.0f, 0.0f};
  /// Σ of the camera-to-block-centre distances, metres.
  float range_sum_m = 0.0f;
  /// Sequence number of the last frame that saw the block: the map's
  /// framesFused() after that frame (1 = the first frame fused).
  std::uint64_t last_sequence = 0;
  /// That frame's timestamp (RgbdFrame::timestamp_s), seconds.
  double last_time_s = 0.0;
};

/// The semantic 3D map of SPEC §5: an OctoMap tree whose leaves hold class
/// beliefs fused from per-pixel distributions, plus occupancy with optional
/// free space, and the class table and model that give the classes meaning.
///
/// Node size: the map's tree is SemanticOcTreeT<N> with N =
/// beliefSlotsFor(class count), the smallest of 4, 8, 16 and 32 belief
/// slots that holds the classes (a 5-class map has 32-byte nodes, a
/// 32-class map 80-byte ones). The four tree types meet in one place, the
/// variant below; the map's methods dispatch on it once per call (std::visit
/// around a whole integration, file write or walk), so nothing outside
/// common/src/map depends on the size: views, queries and the service read
/// voxels as SemanticOcTreeNode and their beliefs through
/// quantisedLogBeliefs() / probabilities().
///
/// Ownership and threads: owns its tree. Move-only (copying a big map must
/// be explicit: clone()). Not safe for concurrent writes, and a write must
/// not overlap reads: the service holds one lock per session map. Const
/// methods may run concurrently with each other. integrate() is
/// deterministic: the same frames give bit-identical maps.
class SemanticMap {
 public:
  /// kInvalidArgument when options do not validate or the class table is
  /// empty or has more than kMaxMapClasses (32) classes.
  static Result<SemanticMap> create(const MapOptions& options, const ClassTable& classes,
                                    const ModelInfo& model = {});

  SemanticMap(SemanticMap&&) noexcept;
  SemanticMap& operator=(SemanticMap&&) noexcept;
  SemanticMap(const SemanticMap&) = delete;
  SemanticMap& operator=(const SemanticMap&) = delete;
  ~SemanticMap();

  SemanticMap clone() const;

  /// Fuses one frame. `frame` needs depth_m, camera and T_W_C (the class
  /// probability image must have the depth image's size and the map's class
  /// count). Pixels without a distribution, with depth outside the map's
  /// range, or landing outside the octree's addressable cube are skipped and
  /// counted in `stats`, not errors. kInvalidArgument for a missing pose,
  /// size or class-count mismatch, or a negative/non-finite probability (the
  /// map is unchanged then).
  /// Exactly prepareUpdate() followed by applyUpdate().
  Status integrate(const RgbdFrame& frame, const ClassProbabilityImage& distributions,
                   IntegrationStats* stats = nullptr);

  /// The first stage of integrate(): validates the frame and computes what
  /// it does to the map (distinct voxels in Morton order with their
  /// quantised evidence, pixel counts and mean points; free-space cells)
  /// without touching the tree. The result depends only on the frame, the
  /// distributions and the map's options, and it is what applyUpdate needs,
  /// so it can be journaled and replayed (MapFrameUpdate). `update` is
  /// overwritten and keeps its capacity. Same errors as integrate(); uses
  /// the map's scratch buffers, so not concurrent with other calls.
  /// `stats` gets the pixel counts, keys_ms, free-space rays and cells.
  Status prepareUpdate(const RgbdFrame& frame, const ClassProbabilityImage& distributions,
                       MapFrameUpdate& update, IntegrationStats* stats = nullptr);
  Result<MapFrameUpdate> prepareUpdate(const RgbdFrame& frame,
                                       const ClassProbabilityImage& distributions,
                                       IntegrationStats* stats = nullptr);
  /// The second stage: applies an update prepared for a map with these
  /// options (this one, or the same session's map restored from a
  /// snapshot). Deterministic: applying the same updates in the same order
  /// gives a bit-identical map. kInvalidArgument (map unchanged) when the
  /// update breaks an invariant of MapFrameUpdate. Adds the voxel counts and
  /// tree_ms / free_space_ms to `stats` (which it does not reset).
  Status applyUpdate(const MapFrameUpdate& update, IntegrationStats* stats = nullptr);

  const MapOptions& options() const { return options_; }
  const ClassTable& classTable() const { return classes_; }
  const ModelInfo& model() const { return model_; }
  int numClasses() const { return classes_.size(); }
  double voxelSizeM() const { return options_.voxel_size_m; }

  /// Belief slots per voxel: beliefSlotsFor(numClasses()), one of
  /// kBeliefSlotSizes.
  int beliefSlots() const { return belief_slots_; }
  /// The tree as OctoMap's abstract occupancy tree (size(), resolution,
  /// getTreeType(), write()). Its type is SemanticOcTreeT<beliefSlots()>;
  /// its inner nodes are up to date after every integrate().
  const octomap::AbstractOccupancyOcTree& tree() const { return *abstract_tree_; }
  /// The tree's root (nullptr for a map that never had a voxel). Walk it
  /// with SemanticOcTreeNode::hasChildren() / child(i).
  const SemanticOcTreeNode* root() const;
  /// The same nodes at the same places with equal payloads, the same
  /// resolution and class count (not the options or the class table).
  bool sameTree(const SemanticMap& other) const;
  /// Calls fn(key, depth, node) for every leaf in OctoMap's leaf order (a
  /// pruned leaf once, at its depth < 16, with its centre key).
  void forEachLeaf(const std::function<void(const octomap::OcTreeKey& key, unsigned depth,
                                            const SemanticOcTreeNode& node)>& fn) const;

  /// The leaf voxel containing p_W, or nullptr when unknown or outside.
  const SemanticOcTreeNode* findVoxel(const Eigen::Vector3d& p_W) const;
  /// The node holding key at `depth` (0 = leaf depth, as OctoMap's
  /// search(): the deepest existing node on the way, a pruned leaf
  /// included), nullptr when unknown.
  const SemanticOcTreeNode* findNode(const octomap::OcTreeKey& key, unsigned depth = 0) const;
  bool isOccupied(const SemanticOcTreeNode& node) const;
  /// The node's quantised log beliefs of the map's numClasses() classes
  /// (SemanticOcTreeNodeT::quantisedLogBelief). `node` must be a node of
  /// this map's tree.
  std::span<const std::int16_t> quantisedLogBeliefs(const SemanticOcTreeNode& node) const;
  /// Normalised class distribution into out[0..numClasses()); returns the
  /// argmax (lowest index on ties).
  int probabilities(const SemanticOcTreeNode& node, float* out) const;
  /// Argmax class of a voxel (lowest index on ties).
  int argmax(const SemanticOcTreeNode& node) const;
  /// Normalised class distribution of a voxel (numClasses() entries).
  std::vector<float> distribution(const SemanticOcTreeNode& node) const;

  MapCounts counts() const { return counts_; }
  /// Frames applied (integrate() or applyUpdate()) since the map was
  /// created, carried in the file (format ≥ 5; 0 for older files), so an
  /// exported and re-imported session keeps its frame count.
  std::uint64_t framesFused() const { return frames_fused_; }
  /// Estimated heap bytes of the map: the tree plus the integration buffers
  /// kept between frames (a few MB for 640×480 frames). O(1).
  std::size_t memoryUsageBytes() const;
  /// Estimated heap bytes of the tree alone, counting glibc's allocation
  /// overhead (nodes of 24 / 32 / 48 / 80 B are 32 / 48 / 64 / 96 B chunks,
  /// children arrays 80 B). O(1).
  std::size_t treeMemoryBytes() const;
  /// treeMemoryBytes() / occupied voxels (0 for an empty map): inner nodes
  /// and free leaves included, so this is what one more occupied voxel costs
  /// on average.
  double bytesPerOccupiedVoxel() const;

  // --- persistence -------------------------------------------------------
  /// The whole map, losslessly: options, class table, model info, every
  /// node's payload; with a magic, a format version and a checksum.
  std::string serialize() const;
  /// kInvalidArgument for a foreign file (wrong magic) or an unsupported
  /// format version, kDataLoss for truncated or corrupted content; never
  /// crashes, never allocates more than the input justifies.
  static Result<SemanticMap> deserialize(std::string_view bytes, std::string_view source = "map");
  Status save(const std::string& path) const;
  static Result<SemanticMap> load(const std::string& path);

  /// Writes the tree in OctoMap's own .ot format (type
  /// semanticTreeTypeName(beliefSlots()), e.g. SemanticOcTree8_v2):
  /// `octomap::AbstractOcTree::read` restores it in any binary linking the
  /// engine. Lossy in one way: the class table and model are not included.
  Status writeOctomapTree(const std::string& path) const;
  /// The same .ot bytes to any stream (no temporary file).
  Status writeOctomapTree(std::ostream& out) const;
  /// A ColorOcTree .ot of the occupied voxels (their log-odds) coloured by
  /// their argmax class's table colour, for octovis and any program linking
  /// stock liboctomap (no custom tree type to register).
  Status writeOctovisColorTree(const std::string& path) const;
  Status writeOctovisColorTree(std::ostream& out) const;
  /// A plain occupancy OcTree .bt (binary: occupied or not) of the occupied
  /// voxels, for octovis and any OctoMap tool (OcTree::readBinary).
  Status writeOccupancyBinaryTree(const std::string& path) const;
  Status writeOccupancyBinaryTree(std::ostream& out) const;

  /// The view record of every block a frame has put a surface point into,
  /// keyed by blockKey(). Frames whose update carries no view (an update
  /// decoded from a version-1 journal, a map file before format 6) leave it
  /// unchanged.
  const std::unordered_map<std::uint64_t, BlockViews>& blockViews() const { return block_views_; }
  /// The block key of the leaf with OctoMap key (x, y, z): the Morton code
  /// of (x >> 3, y >> 3, z >> 3).
  static std::uint64_t blockKey(std::uint16_t x, std::uint16_t y, std::uint16_t z);
  /// The view record of the block holding leaf key (x, y, z); nullptr when
  /// no view was recorded there.
  const BlockViews* blockViewsAt(std::uint16_t x, std::uint16_t y, std::uint16_t z) const;

  /// Recomputes counts (after structural changes outside integrate()).
  void recomputeCounts();

  /// Internal state reused across integrate() calls (hash tables, buffers).
  struct Scratch;

 private:
  SemanticMap(const MapOptions& options, const ClassTable& classes, const ModelInfo& model);
  /// Adds the update's view to the block records of its surface voxels.
  void recordViews(const MapFrameUpdate& update);

  MapOptions options_;
  ClassTable classes_;
  ModelInfo model_;
  /// One of the four sizes, never empty; abstract_tree_ points at it.
  using Tree =
      std::variant<std::unique_ptr<SemanticOcTreeT<4>>, std::unique_ptr<SemanticOcTreeT<8>>,
                   std::unique_ptr<SemanticOcTreeT<16>>, std::unique_ptr<SemanticOcTreeT<32>>>;
  Tree tree_;
  const octomap::AbstractOccupancyOcTree* abstract_tree_ = nullptr;
  int belief_slots_ = 0;
  std::vector<float> log_map_prior_;  ///< normalised log Bel0 per class
  MapCounts counts_;
  std::uint64_t frames_fused_ = 0;
  std::unordered_map<std::uint64_t, BlockViews> block_views_;
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace semmap
