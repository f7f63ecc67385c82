// Persistence of SemanticMap: our own lossless container (options, class
// table, model, every node) and OctoMap exports.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

#include "key_table.h"
#include "semmap/core/file_system.h"
#include "semmap/core/internal/byte_io.h"
#include "semmap/map/map_file_name.h"
#include "semmap/map/semantic_map.h"
#include "semmap/map/semantic_octree.h"

namespace semmap {

namespace {

// File layout (little-endian):
//   magic "SEMMAPMP" | u32 format version | u64 payload bytes | payload |
//   u64 FNV-1a 64 of the payload.
// Payload: model name, model version, class table text, options, u64 node
// count, then the nodes in pre-order: u8 child mask, and for leaves (mask 0)
// f32 occupancy log-odds, u16 observation count, u16 packed mean point,
// num_classes × i16 beliefs. Inner summaries are not stored: they are a
// function of the leaves.
// Options end with u32 evidence cap and u8 voxel prior (0 uniform,
// 1 labeller) since version 3, which also counts observations (frames
// under the average model) instead of pixels.
// Version 4 adds, at the end of the options, u8 free-space mode (1 clear
// seen surface, 2 full ray cast; FreeSpaceMode) and i32
// full_ray_pixel_stride; and a leaf with observation count 0 (a voxel only
// crossed by rays, kFullRayCast) stores no beliefs (they are unused) and
// mean point 0. Versions 1 to 3 load with the clear-seen-surface mode.
// Version 5 adds, after the nodes, u64 frames fused (framesFused()) and
// i32 label stride (ModelInfo::label_stride); version 4 files load with 0
// frames and stride 1.
// Version 6 adds, after the label stride, the block views (issue 22):
// u64 block count, then per block (ascending key) u64 block key, u32 views,
// f32 × 3 direction sum, f32 range sum, u64 last sequence, f64 last time;
// version 5 files load without views.
// Version 7 (issue 15: the node size follows the class count) allows up to
// 32 classes (16 before) and adds, after the options, u8 belief slots: the
// node size the map was written with (4, 8, 16 or 32; beliefSlotsFor(class
// count), anything else is kDataLoss). The node records are unchanged (they
// store the class count's beliefs, not the slots), so version 6 files load
// into the node size their class count picks; the bump is there so that a
// reader that knows only 16 slots says "version 7 is not supported" about
// a 20-class map instead of calling it corrupt.
// Version 2 (still read): no evidence cap or voxel prior; it loads with
// cap 0 and a uniform prior, the rules it was fused under, so fusing on
// into it continues the same map.
// Version 1 (still read): leaves had a u32 observation count and no mean
// point; such voxels load with the count saturated to 16 bits and no mean
// point (renderers use the centre).
constexpr char kMagic[8] = {'S', 'E', 'M', 'M', 'A', 'P', 'M', 'P'};
constexpr std::uint32_t kFormatVersion = 7;
constexpr std::uint32_t kOldestReadableVersion = 1;
constexpr std::size_t kHeaderBytes = internal::kCheckedHeaderBytes;
constexpr std::size_t kMaxStringBytes = 1u << 20;
using internal::kTreeDepth;

// Map strings: a u32 length, at most kMaxStringBytes.
class Writer : public internal::ByteWriter {
 public:
  void putString(std::string_view s) { ByteWriter::putString<std::uint32_t>(s); }
};

class Reader : public internal::ByteReader {
 public:
  using ByteReader::ByteReader;
  Status getString(std::string& s, const char* what) {
    return ByteReader::getString<std::uint32_t>(s, what, kMaxStringBytes);
  }
};

void writeOptions(Writer& w, const MapOptions& o) {
  w.put(o.voxel_size_m);
  w.put(o.min_range_m);
  w.put(o.max_range_m);
  w.put(static_cast<std::int32_t>(o.pixel_stride));
  w.put(static_cast<std::uint8_t>(o.update_rule == UpdateRule::kThesis ? 1 : 0));
  w.put(static_cast<std::uint8_t>(o.observation_mode == ObservationMode::kIndependent ? 1 : 0));
  w.put(o.log_belief_floor);
  w.put(o.min_observation_probability);
  w.put(static_cast<std::uint32_t>(o.map_prior.size()));
  for (const float p : o.map_prior) w.put(p);
  w.put(o.prob_hit);
  w.put(o.prob_miss);
  w.put(o.clamp_min);
  w.put(o.clamp_max);
  w.put(o.occupancy_threshold);
  w.put(static_cast<std::uint8_t>(o.free_space ? 1 : 0));
  w.put(static_cast<std::int32_t>(o.free_space_pixel_stride));
  w.put(static_cast<std::int32_t>(o.free_space_level));
  w.put(o.free_space_margin_m);
  w.put(static_cast<std::uint32_t>(o.evidence_cap));
  w.put(static_cast<std::uint8_t>(o.voxel_prior == VoxelPrior::kLabeller ? 1 : 0));
  w.put(static_cast<std::uint8_t>(o.free_space_mode));
  w.put(static_cast<std::int32_t>(o.full_ray_pixel_stride));
}

Status readOptions(Reader& r, std::uint32_t version, MapOptions& o) {
  std::int32_t i32 = 0;
  std::uint8_t u8 = 0;
  SEMMAP_RETURN_IF_ERROR(r.get(o.voxel_size_m, "voxel_size_m"));
  SEMMAP_RETURN_IF_ERROR(r.get(o.min_range_m, "min_range_m"));
  SEMMAP_RETURN_IF_ERROR(r.get(o.max_range_m, "max_range_m"));
  SEMMAP_RETURN_IF_ERROR(r.get(i32, "pixel_stride"));
  o.pixel_stride = i32;
  SEMMAP_RETURN_IF_ERROR(r.get(u8, "update_rule"));
  if (u8 > 1) return r.error("update_rule " + std::to_string(u8) + " is unknown");
  o.update_rule = u8 == 1 ? UpdateRule::kThesis : UpdateRule::kProper;
  SEMMAP_RETURN_IF_ERROR(r.get(u8, "observation_mode"));
  if (u8 > 1) return r.error("observation_mode " + std::to_string(u8) + " is unknown");
  o.observation_mode = u8 == 1 ? ObservationMode::kIndependent : ObservationMode::kPerFrameAverage;
  SEMMAP_RETURN_IF_ERROR(r.get(o.log_belief_floor, "log_belief_floor"));
  SEMMAP_RETURN_IF_ERROR(r.get(o.min_observation_probability, "min_observation_probability"));
  std::uint32_t prior_size = 0;
  SEMMAP_RETURN_IF_ERROR(r.get(prior_size, "map_prior size"));
  if (prior_size > static_cast<std::uint32_t>(kMaxMapClasses)) {
    return r.error("map_prior has " + std::to_string(prior_size) + " entries (limit " +
                   std::to_string(kMaxMapClasses) + ")");
  }
  o.map_prior.assign(prior_size, 0.0f);
  for (float& p : o.map_prior) SEMMAP_RETURN_IF_ERROR(r.get(p, "map_prior"));
  SEMMAP_RETURN_IF_ERROR(r.get(o.prob_hit, "prob_hit"));
  SEMMAP_RETURN_IF_ERROR(r.get(o.prob_miss, "prob_miss"));
  SEMMAP_RETURN_IF_ERROR(r.get(o.clamp_min, "clamp_min"));
  SEMMAP_RETURN_IF_ERROR(r.get(o.clamp_max, "clamp_max"));
  SEMMAP_RETURN_IF_ERROR(r.get(o.occupancy_threshold, "occupancy_threshold"));
  SEMMAP_RETURN_IF_ERROR(r.get(u8, "free_space"));
  if (u8 > 1) return r.error("free_space flag " + std::to_string(u8) + " is not 0 or 1");
  o.free_space = u8 == 1;
  SEMMAP_RETURN_IF_ERROR(r.get(i32, "free_space_pixel_stride"));
  o.free_space_pixel_stride = i32;
  SEMMAP_RETURN_IF_ERROR(r.get(i32, "free_space_level"));
  o.free_space_level = i32;
  SEMMAP_RETURN_IF_ERROR(r.get(o.free_space_margin_m, "free_space_margin_m"));
  if (version < 3) {
    o.evidence_cap = 0;
    o.voxel_prior = VoxelPrior::kUniform;
    return okStatus();
  }
  std::uint32_t cap = 0;
  SEMMAP_RETURN_IF_ERROR(r.get(cap, "evidence_cap"));
  // Range-checked with the other options when the map is created.
  o.evidence_cap = static_cast<int>(std::min<std::uint32_t>(cap, std::numeric_limits<int>::max()));
  SEMMAP_RETURN_IF_ERROR(r.get(u8, "voxel_prior"));
  if (u8 > 1) return r.error("voxel_prior " + std::to_string(u8) + " is unknown");
  o.voxel_prior = u8 == 1 ? VoxelPrior::kLabeller : VoxelPrior::kUniform;
  if (version < 4) {
    o.free_space_mode = FreeSpaceMode::kClearSeenSurface;
    o.full_ray_pixel_stride = MapOptions::kDefaultFullRayPixelStride;
    return okStatus();
  }
  SEMMAP_RETURN_IF_ERROR(r.get(u8, "free_space_mode"));
  if (u8 != static_cast<std::uint8_t>(FreeSpaceMode::kClearSeenSurface) &&
      u8 != static_cast<std::uint8_t>(FreeSpaceMode::kFullRayCast))
    return r.error("free_space_mode " + std::to_string(u8) + " is unknown");
  o.free_space_mode = static_cast<FreeSpaceMode>(u8);
  SEMMAP_RETURN_IF_ERROR(r.get(i32, "full_ray_pixel_stride"));
  o.full_ray_pixel_stride = i32;  // range-checked when the map is created
  return okStatus();
}

template <class Tree>
void writeNodes(Writer& w, const Tree& tree, const typename Tree::NodeType* node, int num_classes) {
  std::uint8_t mask = 0;
  if (tree.nodeHasChildren(node)) {
    for (unsigned i = 0; i < 8; ++i) {
      if (tree.nodeChildExists(node, i)) mask = static_cast<std::uint8_t>(mask | (1u << i));
    }
  }
  w.put(mask);
  if (mask == 0) {
    w.put(node->getLogOdds());
    w.put(static_cast<std::uint16_t>(node->observationCount()));
    w.put(node->packedMeanPoint());
    // A voxel only crossed by rays has no beliefs to store.
    if (node->hasObservations()) {
      for (int c = 0; c < num_classes; ++c) w.put(node->quantisedLogBelief(c));
    }
    return;
  }
  for (unsigned i = 0; i < 8; ++i) {
    if (mask & (1u << i)) writeNodes(w, tree, tree.getNodeChild(node, i), num_classes);
  }
}

template <class Tree>
struct NodeParser {
  using Node = typename Tree::NodeType;
  Reader& r;
  Tree& tree;
  int num_classes;
  std::uint32_t version;
  std::uint64_t declared;
  std::uint64_t read = 0;
  float min_log_odds;
  float max_log_odds;

  Status parse(Node* node, unsigned depth) {
    if (++read > declared)
      return r.error("more nodes than the declared " + std::to_string(declared));
    std::uint8_t mask = 0;
    SEMMAP_RETURN_IF_ERROR(r.get(mask, "node child mask"));
    if (mask == 0) {
      float log_odds = 0.0f;
      std::uint32_t count = 0;
      std::uint16_t mean = 0;
      SEMMAP_RETURN_IF_ERROR(r.get(log_odds, "node occupancy"));
      if (version == 1) {
        SEMMAP_RETURN_IF_ERROR(r.get(count, "node observation count"));
      } else {
        std::uint16_t count16 = 0;
        SEMMAP_RETURN_IF_ERROR(r.get(count16, "node observation count"));
        SEMMAP_RETURN_IF_ERROR(r.get(mean, "node mean point"));
        count = count16;
        // Unset mean points are stored as 0, so every payload has one encoding.
        if ((mean & SemanticOcTreeNode::kMeanValidBit) == 0 && mean != 0) {
          return r.error("node mean point " + std::to_string(mean) +
                         " has offsets but no valid bit");
        }
      }
      if (!std::isfinite(log_odds) || log_odds < min_log_odds || log_odds > max_log_odds) {
        return r.error("node occupancy log-odds " + std::to_string(log_odds) +
                       " is outside the clamping range");
      }
      node->setLogOdds(log_odds);
      node->setObservationCount(count);
      node->setPackedMeanPoint(mean);
      if (version >= 4 && count == 0) {
        // Only crossed by rays: no beliefs stored, no mean point.
        if (mean != 0) return r.error("a voxel without observations has a mean point");
        return okStatus();
      }
      for (int c = 0; c < num_classes; ++c) {
        std::int16_t q = 0;
        SEMMAP_RETURN_IF_ERROR(r.get(q, "node belief"));
        if (q > 0 || q == SemanticOcTreeNode::kUnusedBelief) {
          return r.error("node log belief " + std::to_string(q) +
                         " is not a normalised log belief");
        }
        node->setQuantisedLogBelief(c, q);
      }
      return okStatus();
    }
    if (depth >= kTreeDepth) return r.error("a voxel at the finest depth claims children");
    for (unsigned i = 0; i < 8; ++i) {
      if ((mask & (1u << i)) == 0) continue;
      Node* child = tree.createNodeChild(node, i);
      SEMMAP_RETURN_IF_ERROR(parse(child, depth + 1));
    }
    node->updateFromChildren();
    return okStatus();
  }
};

float logOddsOf(float p) {
  return std::log(p / (1.0f - p));
}

}  // namespace

std::string SemanticMap::serialize() const {
  Writer w;
  w.putString(model_.name);
  w.putString(model_.version);
  w.putString(classes_.toText());
  writeOptions(w, options_);
  w.put(static_cast<std::uint8_t>(belief_slots_));
  std::visit(
      [&](const auto& tree) {
        const auto* root = tree->getRoot();
        w.put(static_cast<std::uint64_t>(root == nullptr ? 0 : tree->size()));
        if (root != nullptr) writeNodes(w, *tree, root, numClasses());
      },
      tree_);
  w.put(frames_fused_);
  w.put(static_cast<std::int32_t>(model_.label_stride));
  // Sorted, so equal maps serialise to equal bytes.
  std::vector<std::uint64_t> blocks;
  blocks.reserve(block_views_.size());
  for (const auto& [key, views] : block_views_) blocks.push_back(key);
  std::sort(blocks.begin(), blocks.end());
  w.put(static_cast<std::uint64_t>(blocks.size()));
  for (const std::uint64_t key : blocks) {
    const BlockViews& v = block_views_.at(key);
    w.put(key);
    w.put(v.views);
    for (const float d : v.direction_sum) w.put(d);
    w.put(v.range_sum_m);
    w.put(v.last_sequence);
    w.put(v.last_time_s);
  }

  return internal::frameWithChecksum(kMagic, kFormatVersion, w.bytes());
}

Result<SemanticMap> SemanticMap::deserialize(std::string_view bytes, std::string_view source_view) {
  const std::string source(source_view);
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    return invalidArgumentError(source + ": not a semmap map file (no SEMMAPMP magic)");
  }
  if (bytes.size() < kHeaderBytes) {
    return dataLossError(source + ": truncated header (" + std::to_string(bytes.size()) +
                         " bytes)");
  }
  const auto version = internal::loadRaw<std::uint32_t>(bytes, 8);
  if (version < kOldestReadableVersion || version > kFormatVersion) {
    return invalidArgumentError(source + ": map format version " + std::to_string(version) +
                                " is not supported (this build reads versions " +
                                std::to_string(kOldestReadableVersion) + " to " +
                                std::to_string(kFormatVersion) + ")");
  }
  const auto payload_size = internal::loadRaw<std::uint64_t>(bytes, 12);
  const std::size_t available = bytes.size() - kHeaderBytes;
  if (available < 8 || payload_size > available - 8) {
    return dataLossError(source + ": truncated: the header announces " +
                         std::to_string(payload_size) +
                         " payload bytes plus an 8-byte checksum, the file has " +
                         std::to_string(available) + " bytes after the header");
  }
  if (payload_size != available - 8) {
    return dataLossError(source + ": " + std::to_string(available - 8 - payload_size) +
                         " unexpected bytes after the map");
  }
  const std::string_view payload = bytes.substr(kHeaderBytes, payload_size);
  const auto stored_checksum = internal::loadRaw<std::uint64_t>(bytes, kHeaderBytes + payload_size);
  if (internal::fnv1a64(payload) != stored_checksum) {
    return dataLossError(source + ": checksum mismatch: the file is corrupted");
  }

  Reader r(payload, source);
  ModelInfo model;
  std::string class_text;
  SEMMAP_RETURN_IF_ERROR(r.getString(model.name, "model name"));
  SEMMAP_RETURN_IF_ERROR(r.getString(model.version, "model version"));
  SEMMAP_RETURN_IF_ERROR(r.getString(class_text, "class table"));
  Result<ClassTable> classes = ClassTable::parse(class_text, source + " class table");
  if (!classes.isOk()) return dataLossError(classes.status().message());
  MapOptions options;
  SEMMAP_RETURN_IF_ERROR(readOptions(r, version, options));
  Result<SemanticMap> created = create(options, *classes, model);
  if (!created.isOk()) return dataLossError(source + ": " + created.status().message());
  SemanticMap map = std::move(created).value();
  if (version >= 7) {
    std::uint8_t slots = 0;
    SEMMAP_RETURN_IF_ERROR(r.get(slots, "belief slots"));
    if (slots != map.beliefSlots()) {
      return r.error("belief slots " + std::to_string(slots) + " do not fit " +
                     std::to_string(map.numClasses()) + " classes (the node size for them is " +
                     std::to_string(map.beliefSlots()) + ")");
    }
  }

  std::uint64_t node_count = 0;
  SEMMAP_RETURN_IF_ERROR(r.get(node_count, "node count"));
  if (node_count > r.remaining()) {
    return r.error("node count " + std::to_string(node_count) + " exceeds the remaining " +
                   std::to_string(r.remaining()) + " bytes");
  }
  if (node_count > 0) {
    SEMMAP_RETURN_IF_ERROR(std::visit(
        [&](auto& tree) -> Status {
          NodeParser<std::decay_t<decltype(*tree)>> parser{r,
                                                           *tree,
                                                           map.numClasses(),
                                                           version,
                                                           node_count,
                                                           0,
                                                           logOddsOf(options.clamp_min) - 1e-4f,
                                                           logOddsOf(options.clamp_max) + 1e-4f};
          SEMMAP_RETURN_IF_ERROR(parser.parse(tree->ensureRoot(), 0));
          if (parser.read != node_count) {
            return r.error("read " + std::to_string(parser.read) + " nodes, the file declares " +
                           std::to_string(node_count));
          }
          return okStatus();
        },
        map.tree_));
  }
  if (version >= 5) {
    std::int32_t label_stride = 1;
    SEMMAP_RETURN_IF_ERROR(r.get(map.frames_fused_, "frames fused"));
    SEMMAP_RETURN_IF_ERROR(r.get(label_stride, "label stride"));
    if (label_stride < 1 || label_stride > 64) {
      return r.error("label stride " + std::to_string(label_stride) + " is not in 1..64");
    }
    map.model_.label_stride = label_stride;
  }
  if (version >= 6) {
    std::uint64_t blocks = 0;
    SEMMAP_RETURN_IF_ERROR(r.get(blocks, "block view count"));
    constexpr std::size_t kBlockBytes = 8 + 4 + 12 + 4 + 8 + 8;
    if (blocks > r.remaining() / kBlockBytes)
      return r.error("block view count " + std::to_string(blocks) + " exceeds the file");
    std::uint64_t previous = 0;
    for (std::uint64_t i = 0; i < blocks; ++i) {
      std::uint64_t key = 0;
      BlockViews v;
      SEMMAP_RETURN_IF_ERROR(r.get(key, "block key"));
      if (key >= (1ull << 39) || (i > 0 && key <= previous))
        return r.error("block keys are malformed or not ascending");
      previous = key;
      SEMMAP_RETURN_IF_ERROR(r.get(v.views, "block views"));
      for (float& d : v.direction_sum) SEMMAP_RETURN_IF_ERROR(r.get(d, "block direction"));
      SEMMAP_RETURN_IF_ERROR(r.get(v.range_sum_m, "block range"));
      SEMMAP_RETURN_IF_ERROR(r.get(v.last_sequence, "block last sequence"));
      SEMMAP_RETURN_IF_ERROR(r.get(v.last_time_s, "block last time"));
      if (!std::isfinite(v.direction_sum[0]) || !std::isfinite(v.direction_sum[1]) ||
          !std::isfinite(v.direction_sum[2]) || !std::isfinite(v.range_sum_m) ||
          !std::isfinite(v.last_time_s))
        return r.error("a block view is not finite");
      map.block_views_.emplace(key, v);
    }
  }
  if (r.remaining() != 0)
    return r.error(std::to_string(r.remaining()) + " bytes left after the nodes");
  std::visit([](auto& tree) { tree->markSizeChanged(); }, map.tree_);
  map.recomputeCounts();
  return map;
}

Status SemanticMap::save(const std::string& path) const {
  const Status s = writeFileAtomic(*posixFileSystem(), path, serialize());
  // kInternal, as before writeFileAtomic: a failed save is the tool's to report.
  if (!s.isOk()) return internalError("cannot save the map to " + path + ": " + s.message());
  return okStatus();
}

Result<SemanticMap> SemanticMap::load(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return notFoundError("map file " + path + " does not exist");
  std::ifstream in(path, std::ios::binary);
  if (!in) return notFoundError("cannot open map file " + path);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return dataLossError("reading map file " + path + " failed");
  return deserialize(buffer.str(), path);
}

Status SemanticMap::writeOctomapTree(const std::string& path) const {
  try {
    if (!abstract_tree_->write(path)) return internalError("cannot write OctoMap file " + path);
  } catch (const std::exception& e) {
    return internalError("writing OctoMap file " + path + ": " + e.what());
  }
  return okStatus();
}

Status SemanticMap::writeOctomapTree(std::ostream& out) const {
  try {
    if (!abstract_tree_->write(out))
      return internalError("cannot write the OctoMap tree to the stream");
  } catch (const std::exception& e) {
    return internalError(std::string("writing the OctoMap tree: ") + e.what());
  }
  return okStatus();
}

namespace {

/// Calls fn(key) for every leaf-depth key an occupied leaf of `tree` covers
/// (a pruned leaf at depth d with centre key k covers [k - half, k + half - 1]
/// per axis, half = 2^(15 - d)), so stock trees get leaf-size voxels whatever
/// our pruning merged; they prune again on their own.
template <typename Fn>
void forEachOccupiedLeafKey(const SemanticMap& map, Fn&& fn) {
  constexpr unsigned kMaxDepth = kTreeDepth;
  map.forEachLeaf(
      [&](const octomap::OcTreeKey& key, unsigned depth, const SemanticOcTreeNode& node) {
        if (!map.isOccupied(node)) return;
        if (depth == kMaxDepth) {
          fn(key, node);
          return;
        }
        const std::uint32_t half = 1u << (kMaxDepth - 1 - depth);
        for (std::uint32_t x = key[0] - half; x < key[0] + half; ++x)
          for (std::uint32_t y = key[1] - half; y < key[1] + half; ++y)
            for (std::uint32_t z = key[2] - half; z < key[2] + half; ++z)
              fn(octomap::OcTreeKey(static_cast<octomap::key_type>(x),
                                    static_cast<octomap::key_type>(y),
                                    static_cast<octomap::key_type>(z)),
                 node);
      });
}

}  // namespace

Status SemanticMap::writeOctovisColorTree(const std::string& path) const {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return internalError("cannot open ColorOcTree file " + path + " for writing");
  SEMMAP_RETURN_IF_ERROR(writeOctovisColorTree(out));
  out.close();
  if (!out) return internalError("cannot write ColorOcTree file " + path);
  return okStatus();
}

Status SemanticMap::writeOctovisColorTree(std::ostream& out) const {
  try {
    octomap::ColorOcTree color_tree(abstract_tree_->getResolution());
    forEachOccupiedLeafKey(
        *this, [&](const octomap::OcTreeKey& key, const SemanticOcTreeNode& node) {
          octomap::ColorOcTreeNode* leaf = color_tree.setNodeValue(key, node.getLogOdds(), true);
          const auto rgb = classes_.color(static_cast<ClassId>(argmax(node)));
          leaf->setColor(rgb[0], rgb[1], rgb[2]);
        });
    // Inner nodes get their occupancy and the mean colour of their children.
    color_tree.updateInnerOccupancy();
    if (!color_tree.write(out)) return internalError("cannot write the ColorOcTree");
  } catch (const std::exception& e) {
    return internalError(std::string("writing the ColorOcTree: ") + e.what());
  }
  return okStatus();
}

Status SemanticMap::writeOccupancyBinaryTree(const std::string& path) const {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return internalError("cannot open OctoMap file " + path + " for writing");
  SEMMAP_RETURN_IF_ERROR(writeOccupancyBinaryTree(out));
  out.close();
  if (!out) return internalError("cannot write OctoMap file " + path);
  return okStatus();
}

Status SemanticMap::writeOccupancyBinaryTree(std::ostream& out) const {
  try {
    octomap::OcTree occupancy(abstract_tree_->getResolution());
    forEachOccupiedLeafKey(*this,
                           [&](const octomap::OcTreeKey& key, const SemanticOcTreeNode& node) {
                             occupancy.setNodeValue(key, node.getLogOdds(), true);
                           });
    occupancy.updateInnerOccupancy();
    if (!occupancy.writeBinary(out)) return internalError("cannot write the OctoMap .bt tree");
  } catch (const std::exception& e) {
    return internalError(std::string("writing the OctoMap .bt tree: ") + e.what());
  }
  return okStatus();
}

Status validateMapFileName(std::string_view name) {
  const std::string shown(name.substr(0, kMaxMapFileNameLength));
  auto bad = [&](const std::string& why) {
    return invalidArgumentError("file_name '" + shown + "' " + why);
  };
  if (name.size() > kMaxMapFileNameLength) {
    return bad("is longer than " + std::to_string(kMaxMapFileNameLength) + " characters");
  }
  if (name.size() <= kMapFileExtension.size() || !name.ends_with(kMapFileExtension)) {
    return bad("must be a name ending in " + std::string(kMapFileExtension));
  }
  for (const char c : name) {
    const bool safe = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '.' || c == '_' || c == '-';
    if (!safe) return bad("may only hold letters, digits, '.', '_' and '-' (no directories)");
  }
  const char first = name.front();
  if (first == '.' || first == '_' || first == '-') {
    return bad("must start with a letter or a digit");
  }
  if (name.find("..") != std::string_view::npos) return bad("must not contain '..'");
  return okStatus();
}

}  // namespace semmap
