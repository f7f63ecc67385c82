#include "semmap/map/semantic_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <type_traits>
#include <utility>

#include "key_table.h"
#include "map_keys.h"
#include "ray_cells.h"
#include "semmap/core/check.h"
#include "semmap/core/parallel.h"
#include "semmap/core/timer.h"
#include "semmap/map/map_frame_update.h"
#include "semmap/map/semantic_octree.h"

namespace semmap {

using internal::KeyTable;
using internal::mortonCode;
using internal::packKey;

namespace {

using internal::kTreeDepth;

float logOdds(float p) {
  return std::log(p / (1.0f - p));
}

using internal::kCodeNoDistribution;
using internal::kCodeOutOfRange;
using internal::kCodeOutsideMap;

}  // namespace

/// Buffers reused across frames so steady-state integration allocates
/// nothing.
struct SemanticMap::Scratch {
  // Unit-depth rays of the last camera seen (x, y per pixel; z = 1) and
  // their lengths, so distortion is undone once per camera, not per frame.
  PinholeCamera ray_camera;
  bool has_rays = false;
  std::vector<float> rays_x;
  std::vector<float> rays_y;
  std::vector<float> ray_norm;
  // Per thread: strided pixels gathered into contiguous rows (pixel_stride > 1).
  std::vector<std::vector<float>> stride_rows;
  // Per column of the previous row: its pixel's code and voxel (the
  // vertical neighbour skip).
  std::vector<std::uint64_t> above_key;
  std::vector<std::uint32_t> above_voxel;
  // Radix sort buffer.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order_tmp;

  // Per strided pixel: its voxel's packed key or a kCode… reason to skip it;
  // per row: the first pixel with an invalid distribution (−1 = none).
  std::vector<std::uint64_t> pixel_codes;
  // Per strided pixel: where its point lies inside its voxel (for the
  // voxel's mean point), 3 × 10-bit fractions of the voxel edge packed x |
  // y << 10 | z << 20: finer than the stored mean's 1/32 steps, one store.
  std::vector<std::uint32_t> pixel_offsets;
  std::vector<int> row_error;

  // One frame's distinct voxels: packed key, accumulated evidence, pixels.
  KeyTable voxel_index;
  std::vector<std::uint64_t> voxel_keys;
  std::vector<float> voxel_evidence;  // num_classes per voxel
  std::vector<std::uint32_t> voxel_pixels;
  // 3 per voxel, sums of the pixels' 10-bit fractions (no overflow below
  // 4 M pixels per voxel and frame).
  std::vector<std::uint32_t> voxel_offset_sums;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order;  // (morton, voxel)
  std::vector<float> log_voxel_prior;                          // per class, this frame's Bel0

  // Free space: distinct coarse cells crossed by the rays
  // (kClearSeenSurface), leaf cells crossed by the rays (kFullRayCast).
  KeyTable free_index;
  internal::RayCells ray_cells;
  // kFullRayCast with full_ray_pixel_stride > 1: per voxel, whether one of
  // the strided pixels fell into it (it gets a ray).
  std::vector<std::uint8_t> voxel_ray;

  // integrate()'s update, reused across frames.
  MapFrameUpdate update;

  std::size_t memoryBytes() const {
    return pixel_codes.capacity() * sizeof(std::uint64_t) +
           pixel_offsets.capacity() * sizeof(std::uint32_t) +
           voxel_offset_sums.capacity() * sizeof(std::uint32_t) +
           row_error.capacity() * sizeof(int) +
           (rays_x.capacity() + rays_y.capacity()) * sizeof(float) +
           ray_norm.capacity() * sizeof(float) + voxel_index.memoryBytes() +
           voxel_keys.capacity() * sizeof(std::uint64_t) +
           voxel_evidence.capacity() * sizeof(float) +
           voxel_pixels.capacity() * sizeof(std::uint32_t) + order.capacity() * sizeof(order[0]) +
           free_index.memoryBytes() + ray_cells.memoryBytes() + voxel_ray.capacity() +
           update.memoryBytes();
  }
};

namespace {

template <int N>
std::unique_ptr<SemanticOcTreeT<N>> makeTree(const MapOptions& options, int num_classes) {
  auto tree = std::make_unique<SemanticOcTreeT<N>>(options.voxel_size_m, num_classes);
  tree->setProbHit(options.prob_hit);
  tree->setProbMiss(options.prob_miss);
  tree->setClampingThresMin(options.clamp_min);
  tree->setClampingThresMax(options.clamp_max);
  tree->setOccupancyThres(options.occupancy_threshold);
  return tree;
}

}  // namespace

SemanticMap::SemanticMap(const MapOptions& options, const ClassTable& classes,
                         const ModelInfo& model)
    : options_(options),
      classes_(classes),
      model_(model),
      belief_slots_(beliefSlotsFor(classes.size())),
      scratch_(std::make_unique<Scratch>()) {
  switch (belief_slots_) {
    case 4:
      tree_ = makeTree<4>(options_, classes_.size());
      break;
    case 8:
      tree_ = makeTree<8>(options_, classes_.size());
      break;
    case 16:
      tree_ = makeTree<16>(options_, classes_.size());
      break;
    case 32:
      tree_ = makeTree<32>(options_, classes_.size());
      break;
    default:
      SEMMAP_CHECK(false && "create() checks the class count");
  }
  abstract_tree_ = std::visit(
      [](const auto& tree) -> const octomap::AbstractOccupancyOcTree* { return tree.get(); },
      tree_);

  const int n = classes_.size();
  log_map_prior_.assign(static_cast<std::size_t>(n), 0.0f);
  double total = 0.0;
  for (int c = 0; c < n; ++c) {
    total += options_.map_prior.empty() ? 1.0 : options_.map_prior[static_cast<std::size_t>(c)];
  }
  for (int c = 0; c < n; ++c) {
    const double p =
        options_.map_prior.empty() ? 1.0 : options_.map_prior[static_cast<std::size_t>(c)];
    log_map_prior_[static_cast<std::size_t>(c)] =
        std::max(static_cast<float>(std::log(p / total)), options_.log_belief_floor);
  }
}

SemanticMap::SemanticMap(SemanticMap&&) noexcept = default;
SemanticMap& SemanticMap::operator=(SemanticMap&&) noexcept = default;
SemanticMap::~SemanticMap() = default;

Result<SemanticMap> SemanticMap::create(const MapOptions& options, const ClassTable& classes,
                                        const ModelInfo& model) {
  if (classes.empty())
    return invalidArgumentError("the map needs a class table with at least one class");
  if (beliefSlotsFor(classes.size()) == 0) {
    return invalidArgumentError("the class table has " + std::to_string(classes.size()) +
                                " classes; a map holds at most " + std::to_string(kMaxMapClasses));
  }
  SEMMAP_RETURN_IF_ERROR(options.validate(classes.size()));
  return SemanticMap(options, classes, model);
}

SemanticMap SemanticMap::clone() const {
  SemanticMap copy(options_, classes_, model_);
  std::visit(
      [&](const auto& tree) {
        using T = typename std::decay_t<decltype(tree)>::element_type;
        auto deep = std::make_unique<T>(*tree);
        copy.abstract_tree_ = deep.get();
        copy.tree_ = std::move(deep);
      },
      tree_);
  copy.counts_ = counts_;
  copy.frames_fused_ = frames_fused_;
  copy.block_views_ = block_views_;
  return copy;
}

const SemanticOcTreeNode* SemanticMap::root() const {
  return std::visit([](const auto& tree) -> const SemanticOcTreeNode* { return tree->getRoot(); },
                    tree_);
}

bool SemanticMap::sameTree(const SemanticMap& other) const {
  return std::visit(
      [](const auto& a, const auto& b) {
        if constexpr (std::is_same_v<decltype(a), decltype(b)>) {
          return a->sameContent(*b);
        } else {
          return false;
        }
      },
      tree_, other.tree_);
}

namespace {

void forEachLeafRecurs(
    const SemanticOcTreeNode* node, unsigned depth, const octomap::OcTreeKey& key,
    const std::function<void(const octomap::OcTreeKey&, unsigned, const SemanticOcTreeNode&)>& fn) {
  if (!node->hasChildren()) {
    fn(key, depth, *node);
    return;
  }
  const octomap::key_type offset = static_cast<octomap::key_type>(32768 >> (depth + 1));
  for (unsigned i = 0; i < 8; ++i) {
    const SemanticOcTreeNode* child = node->child(i);
    if (child == nullptr) continue;
    octomap::OcTreeKey child_key;
    octomap::computeChildKey(i, offset, key, child_key);
    forEachLeafRecurs(child, depth + 1, child_key, fn);
  }
}

}  // namespace

void SemanticMap::forEachLeaf(const std::function<void(const octomap::OcTreeKey&, unsigned,
                                                       const SemanticOcTreeNode&)>& fn) const {
  const SemanticOcTreeNode* r = root();
  if (r == nullptr) return;
  forEachLeafRecurs(r, 0, octomap::OcTreeKey(32768, 32768, 32768), fn);
}

const SemanticOcTreeNode* SemanticMap::findVoxel(const Eigen::Vector3d& p_W) const {
  const octomap::point3d p(static_cast<float>(p_W.x()), static_cast<float>(p_W.y()),
                           static_cast<float>(p_W.z()));
  return std::visit(
      [&](const auto& tree) -> const SemanticOcTreeNode* {
        octomap::OcTreeKey key;
        if (!tree->coordToKeyChecked(p, key)) return nullptr;
        return tree->search(key);
      },
      tree_);
}

const SemanticOcTreeNode* SemanticMap::findNode(const octomap::OcTreeKey& key,
                                                unsigned depth) const {
  return std::visit(
      [&](const auto& tree) -> const SemanticOcTreeNode* { return tree->search(key, depth); },
      tree_);
}

bool SemanticMap::isOccupied(const SemanticOcTreeNode& node) const {
  return abstract_tree_->isNodeOccupied(node);
}

std::span<const std::int16_t> SemanticMap::quantisedLogBeliefs(
    const SemanticOcTreeNode& node) const {
  const std::size_t n = static_cast<std::size_t>(numClasses());
  switch (belief_slots_) {
    case 4:
      return {static_cast<const SemanticOcTreeNodeT<4>&>(node).quantisedLogBeliefs().data(), n};
    case 8:
      return {static_cast<const SemanticOcTreeNodeT<8>&>(node).quantisedLogBeliefs().data(), n};
    case 16:
      return {static_cast<const SemanticOcTreeNodeT<16>&>(node).quantisedLogBeliefs().data(), n};
    default:
      return {static_cast<const SemanticOcTreeNodeT<32>&>(node).quantisedLogBeliefs().data(), n};
  }
}

int SemanticMap::probabilities(const SemanticOcTreeNode& node, float* out) const {
  return beliefProbabilities(quantisedLogBeliefs(node).data(), numClasses(), out);
}

int SemanticMap::argmax(const SemanticOcTreeNode& node) const {
  return beliefArgmax(quantisedLogBeliefs(node).data(), numClasses());
}

std::vector<float> SemanticMap::distribution(const SemanticOcTreeNode& node) const {
  std::vector<float> p(static_cast<std::size_t>(numClasses()));
  probabilities(node, p.data());
  return p;
}

namespace {

/// glibc's chunk for a malloc of `bytes` on 64-bit: 8 bytes of header,
/// rounded up to 16, at least 32.
constexpr std::size_t mallocChunk(std::size_t bytes) {
  const std::size_t chunk = (bytes + 8 + 15) & ~std::size_t{15};
  return chunk < 32 ? 32 : chunk;
}
static_assert(mallocChunk(sizeof(SemanticOcTreeNodeT<8>)) == 48);
static_assert(mallocChunk(sizeof(SemanticOcTreeNodeT<16>)) == 64);
static_assert(mallocChunk(8 * sizeof(void*)) == 80);

}  // namespace

std::size_t SemanticMap::treeMemoryBytes() const {
  return std::visit(
      [&](const auto& tree) {
        using T = typename std::decay_t<decltype(tree)>::element_type;
        constexpr std::size_t kNodeChunk = mallocChunk(sizeof(typename T::NodeType));
        constexpr std::size_t kChildrenChunk = mallocChunk(8 * sizeof(void*));
        return sizeof(T) + tree->size() * kNodeChunk + counts_.inner_nodes * kChildrenChunk;
      },
      tree_);
}

std::size_t SemanticMap::memoryUsageBytes() const {
  // Block views: a hash node (key, record, next pointer, malloc overhead)
  // per block and one bucket pointer per bucket.
  const std::size_t views =
      block_views_.size() * (sizeof(BlockViews) + 32) + block_views_.bucket_count() * sizeof(void*);
  return sizeof(SemanticMap) + treeMemoryBytes() + scratch_->memoryBytes() + views;
}

std::uint64_t SemanticMap::blockKey(std::uint16_t x, std::uint16_t y, std::uint16_t z) {
  return mortonCode(x >> 3, y >> 3, z >> 3);
}

const BlockViews* SemanticMap::blockViewsAt(std::uint16_t x, std::uint16_t y,
                                            std::uint16_t z) const {
  const auto it = block_views_.find(blockKey(x, y, z));
  return it == block_views_.end() ? nullptr : &it->second;
}

double SemanticMap::bytesPerOccupiedVoxel() const {
  if (counts_.occupied_voxels == 0) return 0.0;
  return static_cast<double>(treeMemoryBytes()) / static_cast<double>(counts_.occupied_voxels);
}

namespace {

void countRecurs(const octomap::AbstractOccupancyOcTree& tree, const SemanticOcTreeNode* node,
                 MapCounts& counts) {
  if (!node->hasChildren()) {
    ++counts.leaf_voxels;
    if (tree.isNodeOccupied(node)) ++counts.occupied_voxels;
    return;
  }
  ++counts.inner_nodes;
  for (unsigned i = 0; i < 8; ++i) {
    if (const SemanticOcTreeNode* child = node->child(i)) countRecurs(tree, child, counts);
  }
}

}  // namespace

void SemanticMap::recomputeCounts() {
  counts_ = {};
  if (const SemanticOcTreeNode* r = root()) countRecurs(*abstract_tree_, r, counts_);
}

namespace {

/// The tree walks of one applyUpdate() call. Keys arrive sorted in Morton
/// order, so each node on the touched paths is visited once and its summary
/// recomputed once, after its children. One instance per node size: the
/// belief loops run over compile-time slot counts.
template <class Tree>
class FrameUpdater {
 public:
  using Node = typename Tree::NodeType;

  FrameUpdater(Tree& tree, const MapOptions& options, const MapFrameUpdate& update,
               MapCounts& counts, IntegrationStats& stats)
      : tree_(tree),
        options_(options),
        update_(update),
        num_classes_(update.num_classes),
        counts_(counts),
        stats_(stats),
        hit_log_odds_(logOdds(options.prob_hit)),
        miss_log_odds_(logOdds(options.prob_miss)),
        clamp_min_log_(logOdds(options.clamp_min)),
        clamp_max_log_(logOdds(options.clamp_max)),
        occupied_log_(logOdds(options.occupancy_threshold)),
        evidence_step_(-update.evidence_log_floor / 65535.0f) {}

  void applySurface() {
    if (update_.voxel_morton.empty()) return;
    const bool fresh_root = tree_.getRoot() == nullptr;
    Node* root = tree_.ensureRoot();
    descend<false>(root, 0, 0, update_.voxel_morton.size(), fresh_root);
  }

  void applyFree() {
    const auto& cells = update_.free_cells;
    if (cells.empty() || tree_.getRoot() == nullptr) return;
    cell_depth_ = kTreeDepth - update_.free_level;
    freeRecurs(tree_.getRoot(), 0, 0, cells.size(), 0);
  }

  void applyFullRayCast() {
    const auto& cells = update_.free_cells;
    if (cells.empty()) return;
    const bool fresh_root = tree_.getRoot() == nullptr;
    descend<true>(tree_.ensureRoot(), 0, 0, cells.size(), fresh_root);
  }

 private:
  bool occupied(float log_odds) const { return log_odds >= occupied_log_; }

  // Walks the Morton-sorted codes[b, e) (voxel_morton for surface hits,
  // free_cells for kFullRayCast's misses) from `node` down to the leaves,
  // splitting pruned leaves and creating missing children on the way: one
  // descent for a run of keys that share a path, where OctoMap's
  // updateNode descends once per key. kMiss: the leaves get one miss,
  // pruned leaves at the lower clamp are left alone (OctoMap's early exit)
  // and equal siblings are merged on the way up.
  template <bool kMiss>
  void descend(Node* node, unsigned depth, std::size_t b, std::size_t e, bool fresh) {
    if (depth == kTreeDepth) {
      if constexpr (kMiss) {
        missLeaf(*node, fresh);
      } else {
        updateLeaf(*node, b, fresh);
      }
      return;
    }
    if (!fresh && !tree_.nodeHasChildren(node)) {
      // A pruned leaf standing for 8^k voxels, each with its payload: split
      // it so only the observed voxels change (unless a miss changes none).
      if (kMiss && node->getLogOdds() <= clamp_min_log_) return;
      const bool was_occupied = occupied(node->getLogOdds());
      tree_.expandNode(node);
      counts_.leaf_voxels += 7;
      counts_.inner_nodes += 1;
      if (was_occupied) counts_.occupied_voxels += 7;
    }
    const auto& codes = kMiss ? update_.free_cells : update_.voxel_morton;
    const unsigned shift = 3 * (kTreeDepth - 1 - depth);
    std::size_t i = b;
    while (i < e) {
      const unsigned child = static_cast<unsigned>((codes[i] >> shift) & 7u);
      std::size_t j = i + 1;
      while (j < e && static_cast<unsigned>((codes[j] >> shift) & 7u) == child) ++j;
      bool child_fresh = false;
      if (!tree_.nodeChildExists(node, child)) {
        if (!tree_.nodeHasChildren(node)) ++counts_.inner_nodes;
        tree_.createNodeChild(node, child);
        child_fresh = true;
        if (depth + 1 == kTreeDepth) ++counts_.leaf_voxels;
      }
      descend<kMiss>(tree_.getNodeChild(node, child), depth + 1, i, j, child_fresh);
      i = j;
    }
    if constexpr (kMiss) {
      // Free space fills whole octants with equal leaves (at the lower clamp
      // after a few frames): merge them, or the map would hold every free
      // voxel of the room at leaf size.
      const bool children_occupied =
          tree_.nodeChildExists(node, 0) && occupied(tree_.getNodeChild(node, 0)->getLogOdds());
      if (depth > 0 && tree_.pruneNode(node)) {
        counts_.leaf_voxels -= 7;
        counts_.inner_nodes -= 1;
        if (children_occupied) counts_.occupied_voxels -= 7;
        return;
      }
    }
    node->updateFromChildren();
  }

  void updateLeaf(Node& node, std::size_t voxel, bool fresh) {
    const std::size_t n = static_cast<std::size_t>(num_classes_);
    const std::uint16_t* evidence = update_.voxel_evidence.data() + voxel * n;
    const std::uint32_t pixels = update_.voxel_pixels[voxel];
    const std::vector<float>& log_voxel_prior = update_.log_voxel_prior;
    const std::vector<float>& log_offset = update_.log_offset;
    const bool was_occupied = !fresh && occupied(node.getLogOdds());
    // A voxel so far only crossed by rays (kFullRayCast) has occupancy but
    // no class beliefs: its first observation starts them from Bel0.
    if (fresh || !node.hasObservations()) {
      for (std::size_t c = 0; c < n; ++c) {
        node.setQuantisedLogBelief(static_cast<int>(c),
                                   SemanticOcTreeNode::quantise(log_voxel_prior[c]));
      }
      node.setObservationCount(0);
      node.clearMeanPoint();
    }
    if (fresh) {
      node.setLogOdds(0.0f);
      ++stats_.voxels_created;
    }

    float belief[Node::kSlots];
    float top = -std::numeric_limits<float>::max();
    const bool average = options_.observation_mode == ObservationMode::kPerFrameAverage;
    // Observations so far and in this frame: a frame is one observation of
    // the voxel under the average model, each pixel one under the
    // independent model.
    const std::uint32_t n_old = node.observationCount();
    const std::uint32_t n_add = average ? 1u : pixels;
    // Evidence cap K (MapOptions::evidence_cap): the voxel stores
    // E = log Bel − log Bel0 = Σx for n ≤ K and K·mean(x) beyond, so the
    // sum so far is E·max(1, n/K) and the new E is K/(n+add) of the new sum.
    // Normalisation only shifts E by a constant per voxel, which the next
    // normalisation removes again.
    const std::uint32_t cap = static_cast<std::uint32_t>(options_.evidence_cap);
    const bool capped = cap > 0 && n_old + n_add > cap;
    const float old_scale =
        capped ? std::max(1.0f, static_cast<float>(n_old) / static_cast<float>(cap)) : 1.0f;
    const float new_scale =
        capped ? static_cast<float>(cap) / static_cast<float>(n_old + n_add) : 1.0f;
    const float weight = static_cast<float>(n_add);
    for (std::size_t c = 0; c < n; ++c) {
      const float x = update_.evidence_log_floor + static_cast<float>(evidence[c]) * evidence_step_;
      const float observed = weight * (x + log_offset[c]);
      const float prior = log_voxel_prior[c];
      belief[c] = prior + ((node.logBelief(static_cast<int>(c)) - prior) * old_scale + observed) *
                              new_scale;
      top = std::max(top, belief[c]);
    }
    float sum = 0.0f;
    for (std::size_t c = 0; c < n; ++c) sum += std::exp(belief[c] - top);
    const float log_norm = top + std::log(sum);
    for (std::size_t c = 0; c < n; ++c) {
      const float normalised = std::max(belief[c] - log_norm, options_.log_belief_floor);
      node.setQuantisedLogBelief(static_cast<int>(c), SemanticOcTreeNode::quantise(normalised));
    }
    // Running mean of the points, weighted by observations: this frame's
    // mean against the stored one with the observations before (a voxel
    // loaded from a map without mean points starts from this frame).
    const std::uint16_t* frame_mean = update_.voxel_mean.data() + 3 * voxel;
    const float old_weight = node.hasMeanPoint() ? static_cast<float>(n_old) : 0.0f;
    const float inv_total = 1.0f / (old_weight + weight);
    float mean[3];
    for (int a = 0; a < 3; ++a) {
      const float m = (static_cast<float>(frame_mean[a]) + 0.5f) * (1.0f / 65536.0f);
      mean[a] = (node.meanOffset(a) * old_weight + m * weight) * inv_total;
    }
    node.setMeanOffsets(mean[0], mean[1], mean[2]);
    node.setObservationCount(n_old + n_add);  // saturates

    // One hit per voxel per frame, as OctoMap's insertPointCloud does with
    // its key set.
    const float log_odds =
        std::clamp(node.getLogOdds() + hit_log_odds_, clamp_min_log_, clamp_max_log_);
    node.setLogOdds(log_odds);
    const bool now_occupied = occupied(log_odds);
    if (now_occupied && !was_occupied) ++counts_.occupied_voxels;
    if (!now_occupied && was_occupied) --counts_.occupied_voxels;
    ++stats_.voxels_updated;
  }

  // `code`: Morton code of the node's first leaf.
  void freeRecurs(Node* node, unsigned depth, std::size_t b, std::size_t e, std::uint64_t code) {
    if (depth == cell_depth_) {
      freeSubtree(node, depth, code);
      return;
    }
    // A pruned leaf coarser than a free-space cell also covers space the
    // rays did not see: leave it.
    if (!tree_.nodeHasChildren(node)) return;
    const auto& cells = update_.free_cells;
    const unsigned shift = 3 * (kTreeDepth - 1 - depth);
    std::size_t i = b;
    while (i < e) {
      const unsigned child = static_cast<unsigned>((cells[i] >> shift) & 7u);
      std::size_t j = i + 1;
      while (j < e && static_cast<unsigned>((cells[j] >> shift) & 7u) == child) ++j;
      if (tree_.nodeChildExists(node, child)) {
        freeRecurs(tree_.getNodeChild(node, child), depth + 1, i, j,
                   code | (static_cast<std::uint64_t>(child) << shift));
      }
      i = j;
    }
    node->updateFromChildren();
  }

  void freeSubtree(Node* node, unsigned depth, std::uint64_t code) {
    if (!tree_.nodeHasChildren(node)) {
      // Surface hits of this frame win over its free space (OctoMap's rule).
      if (depth == kTreeDepth &&
          std::binary_search(update_.voxel_morton.begin(), update_.voxel_morton.end(), code))
        return;
      const bool was_occupied = occupied(node->getLogOdds());
      const float log_odds =
          std::clamp(node->getLogOdds() + miss_log_odds_, clamp_min_log_, clamp_max_log_);
      node->setLogOdds(log_odds);
      const bool now_occupied = occupied(log_odds);
      if (was_occupied && !now_occupied) --counts_.occupied_voxels;
      ++stats_.voxels_freed;
      return;
    }
    if (depth >= kTreeDepth) return;
    const unsigned shift = 3 * (kTreeDepth - 1 - depth);
    for (unsigned child = 0; child < 8; ++child) {
      if (!tree_.nodeChildExists(node, child)) continue;
      freeSubtree(tree_.getNodeChild(node, child), depth + 1,
                  code | (static_cast<std::uint64_t>(child) << shift));
    }
    node->updateFromChildren();
  }

  void missLeaf(Node& node, bool fresh) {
    // A fresh node is unknown space: log-odds 0, no observations, unused
    // beliefs (the node's constructor).
    const bool was_occupied = !fresh && occupied(node.getLogOdds());
    const float log_odds =
        std::clamp(node.getLogOdds() + miss_log_odds_, clamp_min_log_, clamp_max_log_);
    node.setLogOdds(log_odds);
    const bool now_occupied = occupied(log_odds);
    if (now_occupied && !was_occupied) ++counts_.occupied_voxels;
    if (!now_occupied && was_occupied) --counts_.occupied_voxels;
    ++stats_.voxels_freed;
    if (fresh) ++stats_.free_voxels_created;
  }

  Tree& tree_;
  const MapOptions& options_;
  const MapFrameUpdate& update_;
  int num_classes_;
  MapCounts& counts_;
  IntegrationStats& stats_;
  float hit_log_odds_;
  float miss_log_odds_;
  float clamp_min_log_;
  float clamp_max_log_;
  float occupied_log_;
  float evidence_step_;
  unsigned cell_depth_ = kTreeDepth;
};

/// OctoMap's coordToKey (floor(coordinate / resolution) + 2^15, in double)
/// without a libm call; false outside the addressable 2^16 voxels.
inline bool toKey(float coordinate, double inv_res, std::uint32_t& key) {
  const double a = static_cast<double>(coordinate) * inv_res;
  if (!(a > -32768.0 && a < 32768.0)) return false;
  int i = static_cast<int>(a);
  if (a < static_cast<double>(i)) --i;
  key = static_cast<std::uint32_t>(i + 32768);
  return true;
}

/// Sorts (Morton code, index) pairs by code (48 bits), stable: LSD radix
/// sort over bytes, skipping the bytes in which all codes agree. Codes are
/// distinct here, so the result equals std::sort's.
void radixSortByMorton(std::vector<std::pair<std::uint64_t, std::uint32_t>>& items,
                       std::vector<std::pair<std::uint64_t, std::uint32_t>>& tmp) {
  if (items.size() < 2) return;
  std::uint64_t differ = 0;
  for (const auto& item : items) differ |= item.first ^ items[0].first;
  tmp.resize(items.size());
  for (unsigned shift = 0; shift < 48; shift += 8) {
    if (((differ >> shift) & 0xFF) == 0) continue;
    std::size_t count[257] = {};
    for (const auto& item : items) ++count[((item.first >> shift) & 0xFF) + 1];
    for (int b = 0; b < 256; ++b) count[b + 1] += count[b];
    for (const auto& item : items) tmp[count[(item.first >> shift) & 0xFF]++] = item;
    items.swap(tmp);
  }
}

std::string pixelName(int u, int v) {
  char buffer[48];
  std::snprintf(buffer, sizeof(buffer), "(%d, %d)", u, v);
  return buffer;
}

}  // namespace

Status SemanticMap::prepareUpdate(const RgbdFrame& frame,
                                  const ClassProbabilityImage& distributions,
                                  MapFrameUpdate& update, IntegrationStats* stats_out) {
  Stopwatch stopwatch;
  IntegrationStats stats;
  update.clear();
  const std::string frame_name = frame.name.empty() ? std::string("frame") : frame.name;
  if (frame.depth_m.empty() || frame.depth_m.type() != CV_32FC1) {
    return invalidArgumentError(frame_name + ": depth_m must be a non-empty CV_32FC1 image");
  }
  if (!frame.T_W_C)
    return invalidArgumentError(frame_name + ": the map needs the camera pose T_W_C");
  if (!frame.T_W_C->matrix().allFinite())
    return invalidArgumentError(frame_name + ": T_W_C is not finite");
  const int width = frame.depth_m.cols;
  const int height = frame.depth_m.rows;
  if (frame.camera.width() != width || frame.camera.height() != height) {
    return invalidArgumentError(frame_name + ": depth image is " + std::to_string(width) + "x" +
                                std::to_string(height) + " but the camera is " +
                                std::to_string(frame.camera.width()) + "x" +
                                std::to_string(frame.camera.height()));
  }
  SEMMAP_RETURN_IF_ERROR(distributions.validate().withContext(frame_name));
  if (distributions.width != width || distributions.height != height) {
    return invalidArgumentError(frame_name + ": class probability image is " +
                                std::to_string(distributions.width) + "x" +
                                std::to_string(distributions.height) + " but depth is " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  const int n = numClasses();
  if (distributions.num_classes != n) {
    return invalidArgumentError(frame_name + ": class probability image has " +
                                std::to_string(distributions.num_classes) + " classes, the map " +
                                std::to_string(n));
  }
  const std::size_t nc = static_cast<std::size_t>(n);

  // What each observation adds besides log p(c|q): −log π(c) under the
  // proper rule (π normalised; uniform when the image states none).
  std::vector<float> log_offset(nc, 0.0f);
  if (options_.update_rule == UpdateRule::kProper) {
    double total = 0.0;
    for (std::size_t c = 0; c < nc; ++c)
      total += distributions.prior.empty() ? 1.0 : distributions.prior[c];
    for (std::size_t c = 0; c < nc; ++c) {
      const double p = distributions.prior.empty() ? 1.0 : distributions.prior[c];
      log_offset[c] = static_cast<float>(-std::log(p / total));
    }
  }

  Scratch& s = *scratch_;
  if (!s.has_rays || !(s.ray_camera == frame.camera)) {
    s.rays_x.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
    s.rays_y.resize(s.rays_x.size());
    s.ray_norm.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const Eigen::Vector3d ray = frame.camera.rayAtUnitDepth(u, v);
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) +
                              static_cast<std::size_t>(u);
        s.rays_x[i] = static_cast<float>(ray.x() / ray.z());
        s.rays_y[i] = static_cast<float>(ray.y() / ray.z());
        s.ray_norm[i] = static_cast<float>(ray.norm() / ray.z());
      }
    }
    s.ray_camera = frame.camera;
    s.has_rays = true;
  }

  const Eigen::Matrix3f R = frame.T_W_C->rotation().cast<float>();
  const Eigen::Vector3f t = frame.T_W_C->translation().cast<float>();
  const double inv_res_d = 1.0 / options_.voxel_size_m;
  const bool average = options_.observation_mode == ObservationMode::kPerFrameAverage;
  const float min_p = options_.min_observation_probability;

  s.voxel_index.clear();
  s.voxel_keys.clear();
  s.voxel_evidence.clear();
  s.voxel_pixels.clear();
  s.voxel_offset_sums.clear();
  s.voxel_ray.clear();
  const FreeSpaceMode free_mode = options_.activeFreeSpaceMode();
  const int ray_stride = options_.full_ray_pixel_stride;
  // Only kFullRayCast with a stride marks the voxels that get rays.
  const bool mark_rays = free_mode == FreeSpaceMode::kFullRayCast && ray_stride > 1;

  const int stride = options_.pixel_stride;
  const int rows = (height + stride - 1) / stride;
  const int cols = (width + stride - 1) / stride;
  const int threads = resolveThreadCount(options_.num_threads);
  internal::KeyFrame key_frame{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) key_frame.R[3 * i + j] = R(i, j);
    key_frame.t[i] = t(i);
  }
  key_frame.min_depth_m = options_.min_range_m;
  key_frame.max_depth_m = options_.max_range_m;
  key_frame.inv_res = inv_res_d;
  if (stride > 1) s.stride_rows.resize(static_cast<std::size_t>(threads));
  s.pixel_codes.resize(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
  s.pixel_offsets.resize(s.pixel_codes.size());
  s.row_error.assign(static_cast<std::size_t>(rows), -1);

  // Two stages so threads never change the result: (A) per pixel, in
  // parallel over rows, compute the voxel key with the Highway kernel (a
  // pure function of the pixel); (B) serially, in pixel order, validate the
  // distribution, deduplicate the keys and accumulate the evidence. Both are compiled once per
  // class count (kN > 0) so the class loops unroll; kN = 0 is the generic fallback.
  const auto run = [&]<int kN>(std::integral_constant<int, kN>) {
    const std::size_t nk = kN > 0 ? static_cast<std::size_t>(kN) : nc;
    parallelFor(
        0, static_cast<std::size_t>(rows), threads,
        [&](std::size_t r, int thread) {
          const int v = static_cast<int>(r) * stride;
          const float* depth_row = frame.depth_m.ptr<float>(v);
          const auto* label_row = distributions.labels.ptr<std::uint16_t>(v);
          std::uint64_t* codes = s.pixel_codes.data() + r * static_cast<std::size_t>(cols);
          const std::size_t row0 = static_cast<std::size_t>(v) * static_cast<std::size_t>(width);
          internal::KeyRow key_row{depth_row, s.rays_x.data() + row0, s.rays_y.data() + row0,
                                   static_cast<std::size_t>(cols)};
          if (stride > 1) {
            // Gather the strided pixels so the kernel sees contiguous rows.
            std::vector<float>& buffer = s.stride_rows[static_cast<std::size_t>(thread)];
            buffer.resize(3 * static_cast<std::size_t>(cols));
            for (int j = 0; j < cols; ++j) {
              const std::size_t u = static_cast<std::size_t>(j * stride);
              buffer[static_cast<std::size_t>(j)] = depth_row[u];
              buffer[static_cast<std::size_t>(cols + j)] = s.rays_x[row0 + u];
              buffer[static_cast<std::size_t>(2 * cols + j)] = s.rays_y[row0 + u];
            }
            key_row = {buffer.data(), buffer.data() + cols, buffer.data() + 2 * cols,
                       static_cast<std::size_t>(cols)};
          }
          internal::computeRowKeys(key_frame, key_row, codes,
                                   s.pixel_offsets.data() + r * static_cast<std::size_t>(cols));
          for (int j = 0; j < cols; ++j) {
            if (label_row[j * stride] == kIgnoreLabel) codes[j] = kCodeNoDistribution;
          }
        },
        /*grain=*/8);
    // (B) validates the distributions as it reads them: one pass over the
    // probability image. The tree is untouched until applyUpdate, so a bad
    // pixel found here leaves the map unchanged.
    std::uint64_t last_key = ~0ull;
    std::uint32_t last_voxel = 0;
    s.above_key.assign(static_cast<std::size_t>(cols), kCodeNoDistribution);
    s.above_voxel.assign(static_cast<std::size_t>(cols), 0);
    for (int r = 0; r < rows; ++r) {
      const int v = r * stride;
      const std::uint64_t* codes =
          s.pixel_codes.data() + static_cast<std::size_t>(r) * static_cast<std::size_t>(cols);
      for (int j = 0; j < cols; ++j) {
        const std::uint64_t key = codes[j];
        const std::uint64_t above = s.above_key[static_cast<std::size_t>(j)];
        s.above_key[static_cast<std::size_t>(j)] = key;
        if (key == kCodeNoDistribution) continue;
        ++stats.pixels_with_distribution;
        if (key == kCodeOutOfRange) {
          ++stats.points_out_of_depth_range;
          continue;
        }
        const float* p = distributions.pixel(j * stride, v);
        float sum = 0.0f;
        bool bad = false;
        for (std::size_t c = 0; c < nk; ++c) {
          bad |= !(p[c] >= 0.0f);  // also NaN
          sum += p[c];
        }
        if (bad || !(sum > 0.0f) || !(sum < std::numeric_limits<float>::infinity())) [[unlikely]] {
          s.row_error[static_cast<std::size_t>(r)] = j * stride;
          return false;
        }
        if (key == kCodeOutsideMap) {
          ++stats.points_outside_map;
          continue;
        }
        // Neighbouring pixels mostly share a voxel: skip the hash when the
        // pixel repeats its left or upper neighbour's voxel, so it runs about
        // once per voxel and row band instead of once per run.
        std::uint32_t voxel = last_voxel;
        if (key != last_key && key == above) {
          voxel = s.above_voxel[static_cast<std::size_t>(j)];
          last_key = key;
          last_voxel = voxel;
        } else if (key != last_key) {
          bool inserted = false;
          voxel = s.voxel_index.findOrInsert(key, static_cast<std::uint32_t>(s.voxel_keys.size()),
                                             inserted);
          if (inserted) {
            s.voxel_keys.push_back(key);
            s.voxel_evidence.resize(s.voxel_evidence.size() + nk, 0.0f);
            s.voxel_pixels.push_back(0);
            s.voxel_offset_sums.resize(s.voxel_offset_sums.size() + 3, 0);
            if (mark_rays) s.voxel_ray.push_back(0);
          }
          last_key = key;
          last_voxel = voxel;
        }
        s.above_voxel[static_cast<std::size_t>(j)] = voxel;
        if (mark_rays && v % ray_stride == ray_stride / 2 &&
            (j * stride) % ray_stride == ray_stride / 2)
          s.voxel_ray[voxel] = 1;
        float* evidence = s.voxel_evidence.data() + static_cast<std::size_t>(voxel) * nk;
        const float inv_sum = 1.0f / sum;
        if (average) {
          for (std::size_t c = 0; c < nk; ++c) evidence[c] += p[c] * inv_sum;
        } else {
          for (std::size_t c = 0; c < nk; ++c)
            evidence[c] += std::log(std::max(p[c] * inv_sum, min_p));
        }
        ++s.voxel_pixels[voxel];
        const std::uint32_t packed =
            s.pixel_offsets[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) +
                            static_cast<std::size_t>(j)];
        std::uint32_t* sums = s.voxel_offset_sums.data() + 3 * static_cast<std::size_t>(voxel);
        sums[0] += packed & 1023u;
        sums[1] += (packed >> 10) & 1023u;
        sums[2] += packed >> 20;
        ++stats.points_integrated;
      }
    }
    return true;
  };
  bool valid = true;
  switch (n) {
    case 2:
      valid = run(std::integral_constant<int, 2>{});
      break;
    case 3:
      valid = run(std::integral_constant<int, 3>{});
      break;
    case 4:
      valid = run(std::integral_constant<int, 4>{});
      break;
    case 5:
      valid = run(std::integral_constant<int, 5>{});
      break;
    case 6:
      valid = run(std::integral_constant<int, 6>{});
      break;
    case 8:
      valid = run(std::integral_constant<int, 8>{});
      break;
    default:
      valid = run(std::integral_constant<int, 0>{});
      break;
  }
  if (!valid) {
    // Report the first offending pixel in row-major order.
    for (int r = 0; r < rows; ++r) {
      const int u = s.row_error[static_cast<std::size_t>(r)];
      if (u < 0) continue;
      const int v = r * stride;
      const float* p = distributions.pixel(u, v);
      float sum = 0.0f;
      for (std::size_t c = 0; c < nc; ++c) {
        if (!(p[c] >= 0.0f) || !std::isfinite(p[c])) {
          return invalidArgumentError(frame_name + ": class probability at pixel " +
                                      pixelName(u, v) + " class " + std::to_string(c) + " is " +
                                      std::to_string(p[c]) +
                                      "; probabilities must be finite and non-negative");
        }
        sum += p[c];
      }
      return invalidArgumentError(frame_name + ": class probabilities at pixel " + pixelName(u, v) +
                                  " sum to " + std::to_string(sum));
    }
  }

  stats.keys_ms = stopwatch.elapsedMs();
  s.order.resize(s.voxel_keys.size());
  for (std::size_t i = 0; i < s.voxel_keys.size(); ++i) {
    const std::uint64_t k = s.voxel_keys[i];
    s.order[i] = {mortonCode(internal::keyX(k), internal::keyY(k), internal::keyZ(k)),
                  static_cast<std::uint32_t>(i)};
  }
  radixSortByMorton(s.order, s.order_tmp);

  update.num_classes = n;
  update.log_offset = log_offset;
  // Bel0 of the voxels this frame creates (and the reference the evidence
  // cap measures evidence from): the map's fixed prior, or the labeller's.
  update.log_voxel_prior = log_map_prior_;
  if (options_.map_prior.empty() && options_.voxel_prior == VoxelPrior::kLabeller &&
      options_.update_rule == UpdateRule::kProper) {
    for (std::size_t c = 0; c < nc; ++c)
      update.log_voxel_prior[c] = std::max(-log_offset[c], options_.log_belief_floor);
  }
  const float log_floor = std::log(min_p);
  update.evidence_log_floor = log_floor;
  const float inv_step = 65535.0f / -log_floor;
  const std::size_t voxels = s.order.size();
  update.voxel_morton.resize(voxels);
  update.voxel_pixels.resize(voxels);
  update.voxel_evidence.resize(voxels * nc);
  update.voxel_mean.resize(voxels * 3);
  for (std::size_t i = 0; i < voxels; ++i) {
    const std::uint32_t voxel = s.order[i].second;
    const std::uint32_t pixels = s.voxel_pixels[voxel];
    update.voxel_morton[i] = s.order[i].first;
    update.voxel_pixels[i] = pixels;
    const float* evidence = s.voxel_evidence.data() + static_cast<std::size_t>(voxel) * nc;
    const float inv_pixels = 1.0f / static_cast<float>(pixels);
    std::uint16_t* q = update.voxel_evidence.data() + i * nc;
    for (std::size_t c = 0; c < nc; ++c) {
      // average: log of the mean distribution; independent: mean of the logs.
      const float x =
          average ? std::log(std::max(evidence[c] * inv_pixels, min_p)) : evidence[c] * inv_pixels;
      const float steps = std::round((x - log_floor) * inv_step);
      q[c] = static_cast<std::uint16_t>(std::clamp(steps, 0.0f, 65535.0f));
    }
    const std::uint32_t* sums = s.voxel_offset_sums.data() + 3 * static_cast<std::size_t>(voxel);
    for (int a = 0; a < 3; ++a) {
      // The pixel fractions are 1/1024 steps, truncated: + half a step.
      const double mean = (static_cast<double>(sums[a]) + 0.5 * pixels) / (1024.0 * pixels);
      update.voxel_mean[3 * i + static_cast<std::size_t>(a)] =
          static_cast<std::uint16_t>(std::min(65535.0, std::floor(mean * 65536.0)));
    }
  }
  stats.tree_ms = stopwatch.elapsedMs() - stats.keys_ms;

  if (free_mode == FreeSpaceMode::kFullRayCast) {
    // OctoMap's discretised insertPointCloud: one ray from the camera centre
    // to the centre of each distinct endpoint voxel; the cells it crosses
    // are free unless they are endpoints of this frame (occupied wins).
    update.free_space = MapFrameUpdate::FreeSpace::kFullRayCast;
    update.free_level = 0;
    std::uint32_t ox = 0;
    std::uint32_t oy = 0;
    std::uint32_t oz = 0;
    if (!s.order.empty() && toKey(t.x(), inv_res_d, ox) && toKey(t.y(), inv_res_d, oy) &&
        toKey(t.z(), inv_res_d, oz)) {
      const std::array<double, 3> origin{static_cast<double>(t.x()), static_cast<double>(t.y()),
                                         static_cast<double>(t.z())};
      const std::array<std::uint32_t, 3> origin_key{ox, oy, oz};
      s.ray_cells.clear();
      for (const auto& entry : s.order) {
        const std::uint32_t voxel = entry.second;
        if (mark_rays && s.voxel_ray[voxel] == 0) continue;
        const std::uint64_t k = s.voxel_keys[voxel];
        s.ray_cells.addRay(origin, origin_key,
                           {internal::keyX(k), internal::keyY(k), internal::keyZ(k)},
                           options_.voxel_size_m);
        ++stats.free_space_rays;
      }
      s.ray_cells.extract(update.voxel_morton, update.free_cells);
    }
    stats.free_space_cells = update.free_cells.size();
    stats.free_space_ms = stopwatch.elapsedMs() - stats.keys_ms - stats.tree_ms;
  } else if (free_mode == FreeSpaceMode::kClearSeenSurface) {
    // March each subsampled ray from the camera to just before its surface
    // in steps of one free-space cell, collecting distinct cells. Stopping
    // margin + half a cell diagonal short keeps the surface's own cell.
    const int level = options_.free_space_level;
    update.free_space = MapFrameUpdate::FreeSpace::kClearSeenSurface;
    update.free_level = static_cast<std::uint8_t>(level);
    const float cell_m = static_cast<float>(options_.voxel_size_m) * static_cast<float>(1 << level);
    const float stop_m = options_.free_space_margin_m + 0.5f * std::sqrt(3.0f) * cell_m;
    const float step_m = cell_m;
    s.free_index.clear();
    std::vector<std::uint64_t>& cells = update.free_cells;
    const int fs = options_.free_space_pixel_stride;
    for (int v = fs / 2; v < height; v += fs) {
      const float* depth_row = frame.depth_m.ptr<float>(v);
      for (int u = fs / 2; u < width; u += fs) {
        const float d = depth_row[u];
        if (!(d >= options_.min_range_m && d <= options_.max_range_m) || !isValidDepth(d)) continue;
        const std::size_t pi = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) +
                               static_cast<std::size_t>(u);
        const float length_m = d * s.ray_norm[pi];
        const float end_m = length_m - stop_m;
        const float start_m = options_.min_range_m * s.ray_norm[pi];
        if (end_m <= start_m) continue;
        ++stats.free_space_rays;
        const Eigen::Vector3f dir_W =
            R * Eigen::Vector3f(s.rays_x[pi], s.rays_y[pi], 1.0f) / s.ray_norm[pi];
        std::uint64_t last = ~0ull;
        for (float r = start_m; r <= end_m; r += step_m) {
          const Eigen::Vector3f q = t + r * dir_W;
          std::uint32_t kx = 0;
          std::uint32_t ky = 0;
          std::uint32_t kz = 0;
          if (!toKey(q.x(), inv_res_d, kx) || !toKey(q.y(), inv_res_d, ky) ||
              !toKey(q.z(), inv_res_d, kz))
            break;
          kx >>= level;
          ky >>= level;
          kz >>= level;
          const std::uint64_t cell = packKey(kx, ky, kz);
          if (cell == last) continue;
          last = cell;
          bool inserted = false;
          s.free_index.findOrInsert(cell, 0, inserted);
          if (inserted) cells.push_back(mortonCode(kx << level, ky << level, kz << level));
        }
      }
    }
    std::sort(cells.begin(), cells.end());
    stats.free_space_cells = cells.size();
    stats.free_space_ms = stopwatch.elapsedMs() - stats.keys_ms - stats.tree_ms;
  }
  update.has_view = std::isfinite(frame.timestamp_s);
  const Eigen::Vector3d origin = frame.T_W_C->translation();
  for (int a = 0; a < 3; ++a) update.sensor_origin_W[a] = static_cast<float>(origin[a]);
  update.timestamp_s = update.has_view ? frame.timestamp_s : 0.0;
  stats.elapsed_ms = stopwatch.elapsedMs();
  if (stats_out != nullptr) *stats_out = stats;
  return okStatus();
}

Result<MapFrameUpdate> SemanticMap::prepareUpdate(const RgbdFrame& frame,
                                                  const ClassProbabilityImage& distributions,
                                                  IntegrationStats* stats) {
  MapFrameUpdate update;
  SEMMAP_RETURN_IF_ERROR(prepareUpdate(frame, distributions, update, stats));
  return update;
}

namespace {

Status checkUpdate(const MapFrameUpdate& u, int num_classes) {
  const auto bad = [](const std::string& what) {
    return invalidArgumentError("map frame update: " + what);
  };
  if (u.num_classes != num_classes) {
    return bad("has " + std::to_string(u.num_classes) + " classes, the map " +
               std::to_string(num_classes));
  }
  const std::size_t nc = static_cast<std::size_t>(num_classes);
  if (u.log_offset.size() != nc || u.log_voxel_prior.size() != nc)
    return bad("log_offset and log_voxel_prior need one entry per class");
  for (std::size_t c = 0; c < nc; ++c) {
    if (!std::isfinite(u.log_offset[c])) return bad("log_offset is not finite");
    if (!std::isfinite(u.log_voxel_prior[c]) || u.log_voxel_prior[c] > 0.0f)
      return bad("log_voxel_prior must be finite and <= 0");
  }
  if (!std::isfinite(u.evidence_log_floor) || !(u.evidence_log_floor < 0.0f))
    return bad("evidence_log_floor must be finite and negative");
  const std::size_t voxels = u.voxel_morton.size();
  if (u.voxel_pixels.size() != voxels || u.voxel_evidence.size() != voxels * nc ||
      u.voxel_mean.size() != voxels * 3) {
    return bad("per-voxel columns disagree in length with voxel_morton (" + std::to_string(voxels) +
               " voxels)");
  }
  constexpr std::uint64_t kMortonLimit = 1ull << (3 * kTreeDepth);
  for (std::size_t i = 0; i < voxels; ++i) {
    if (u.voxel_morton[i] >= kMortonLimit) return bad("voxel key beyond 48 bits");
    if (i > 0 && u.voxel_morton[i] <= u.voxel_morton[i - 1])
      return bad("voxel keys are not strictly ascending at " + std::to_string(i));
    if (u.voxel_pixels[i] == 0) return bad("a voxel with 0 pixels");
  }
  if (u.free_space != MapFrameUpdate::FreeSpace::kNone &&
      u.free_space != MapFrameUpdate::FreeSpace::kClearSeenSurface &&
      u.free_space != MapFrameUpdate::FreeSpace::kFullRayCast)
    return bad("unknown free-space mode");
  if (u.free_space == MapFrameUpdate::FreeSpace::kFullRayCast && u.free_level != 0)
    return bad("full ray casting needs leaf-size cells (free_level 0)");
  if (u.free_space == MapFrameUpdate::FreeSpace::kNone && !u.free_cells.empty())
    return bad("free cells without a free-space mode");
  if (u.free_level >= kTreeDepth) return bad("free_level beyond the tree depth");
  const std::uint64_t low_mask = (1ull << (3 * u.free_level)) - 1;
  for (std::size_t i = 0; i < u.free_cells.size(); ++i) {
    const std::uint64_t c = u.free_cells[i];
    if (c >= kMortonLimit || (c & low_mask) != 0) return bad("free cell key malformed");
    if (i > 0 && c <= u.free_cells[i - 1])
      return bad("free cells are not strictly ascending at " + std::to_string(i));
  }
  if (u.has_view && (!std::isfinite(u.sensor_origin_W[0]) || !std::isfinite(u.sensor_origin_W[1]) ||
                     !std::isfinite(u.sensor_origin_W[2]) || !std::isfinite(u.timestamp_s)))
    return bad("the view's sensor origin and timestamp must be finite");
  if (u.free_space == MapFrameUpdate::FreeSpace::kFullRayCast) {
    // Both lists ascend: one merge finds a cell that is also a surface voxel.
    std::size_t v = 0;
    for (const std::uint64_t c : u.free_cells) {
      while (v < voxels && u.voxel_morton[v] < c) ++v;
      if (v < voxels && u.voxel_morton[v] == c)
        return bad("a free cell is also a surface voxel of the update");
    }
  }
  return okStatus();
}

}  // namespace

Status SemanticMap::applyUpdate(const MapFrameUpdate& update, IntegrationStats* stats) {
  SEMMAP_RETURN_IF_ERROR(checkUpdate(update, numClasses()));
  Stopwatch stopwatch;
  IntegrationStats local;
  IntegrationStats& st = stats != nullptr ? *stats : local;
  std::visit(
      [&](auto& tree) {
        FrameUpdater<std::decay_t<decltype(*tree)>> updater(*tree, options_, update, counts_, st);
        updater.applySurface();
        const double surface_ms = stopwatch.elapsedMs();
        st.tree_ms += surface_ms;
        if (update.free_space == MapFrameUpdate::FreeSpace::kClearSeenSurface) {
          updater.applyFree();
        } else if (update.free_space == MapFrameUpdate::FreeSpace::kFullRayCast) {
          updater.applyFullRayCast();
        }
        st.free_space_ms += stopwatch.elapsedMs() - surface_ms;
        tree->markSizeChanged();
      },
      tree_);
  ++frames_fused_;
  if (update.has_view) recordViews(update);
  st.elapsed_ms += stopwatch.elapsedMs();
  return okStatus();
}

namespace {

std::uint32_t compactBits3(std::uint64_t a) {
  std::uint32_t out = 0;
  for (int i = 0; i < 21; ++i) out |= static_cast<std::uint32_t>((a >> (3 * i)) & 1u) << i;
  return out;
}

}  // namespace

void SemanticMap::recordViews(const MapFrameUpdate& update) {
  // Keys ascend in Morton order, so each 8×8×8 block's voxels are one run.
  const double res = options_.voxel_size_m;
  const Eigen::Vector3d origin(update.sensor_origin_W[0], update.sensor_origin_W[1],
                               update.sensor_origin_W[2]);
  constexpr double kHalfRange = 32768.0;  // OctoMap's key of the origin (16 levels)
  std::uint64_t last = ~std::uint64_t{0};
  for (const std::uint64_t morton : update.voxel_morton) {
    const std::uint64_t block = morton >> 9;
    if (block == last) continue;
    last = block;
    const Eigen::Vector3d centre((compactBits3(block) * 8.0 + 4.0 - kHalfRange) * res,
                                 (compactBits3(block >> 1) * 8.0 + 4.0 - kHalfRange) * res,
                                 (compactBits3(block >> 2) * 8.0 + 4.0 - kHalfRange) * res);
    const Eigen::Vector3d ray = centre - origin;
    const double range = ray.norm();
    BlockViews& v = block_views_[block];
    ++v.views;
    if (range > 0.0) {
      for (int a = 0; a < 3; ++a) v.direction_sum[a] += static_cast<float>(ray[a] / range);
    }
    v.range_sum_m += static_cast<float>(range);
    v.last_sequence = frames_fused_;
    v.last_time_s = update.timestamp_s;
  }
}

Status SemanticMap::integrate(const RgbdFrame& frame, const ClassProbabilityImage& distributions,
                              IntegrationStats* stats_out) {
  IntegrationStats stats;
  MapFrameUpdate& update = scratch_->update;
  SEMMAP_RETURN_IF_ERROR(prepareUpdate(frame, distributions, update, &stats));
  SEMMAP_RETURN_IF_ERROR(applyUpdate(update, &stats));
  if (stats_out != nullptr) *stats_out = stats;
  return okStatus();
}

void MapFrameUpdate::clear() {
  num_classes = 0;
  log_offset.clear();
  log_voxel_prior.clear();
  evidence_log_floor = 0.0f;
  voxel_morton.clear();
  voxel_pixels.clear();
  voxel_evidence.clear();
  voxel_mean.clear();
  free_space = FreeSpace::kNone;
  free_level = 0;
  free_cells.clear();
  has_view = false;
  sensor_origin_W[0] = sensor_origin_W[1] = sensor_origin_W[2] = 0.0f;
  timestamp_s = 0.0;
}

std::size_t MapFrameUpdate::memoryBytes() const {
  return (log_offset.capacity() + log_voxel_prior.capacity()) * sizeof(float) +
         (voxel_morton.capacity() + free_cells.capacity()) * sizeof(std::uint64_t) +
         voxel_pixels.capacity() * sizeof(std::uint32_t) +
         (voxel_evidence.capacity() + voxel_mean.capacity()) * sizeof(std::uint16_t);
}

}  // namespace semmap
