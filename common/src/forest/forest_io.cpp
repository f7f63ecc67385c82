#include "semmap/forest/forest_io.h"

#include <bit>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

#include "semmap/core/file_system.h"
#include "semmap/core/internal/byte_io.h"

namespace semmap {
namespace {

// Payload layout (all little-endian):
//   u32 C; C × { u8 r, g, b; u16 len; name }; i32 ignore_value; u16 len; ignore name
//   C × f32 prior
//   u8 depth_normalized, u8 families, i32 max_offset, i32 max_region
//   (version ≥ 3: i32 normal block_px, i32 normal step_px, f32 normal max_relative_jump)
//   i32 num_trees, pixels_per_image, candidates_per_family, thresholds_per_feature,
//       threshold_sample_pixels, min_support, max_depth; u8 sampling, class_weights, prior; u64
//       seed
//   u32 num_images; u64 num_samples; (version 1 only: f64 training_time_s)
//   u32 T; T × { u32 num_nodes; u32 num_leaves; nodes; num_leaves·C × f32 }
//   node: u8 kind, channel_u, channel_v, reserved; i16 ux, uy, vx, vy; u16 wu, hu, wv, hv; f32
//   threshold; u32 index
constexpr char kMagic[8] = {'S', 'M', 'F', 'O', 'R', 'E', 'S', 'T'};
constexpr std::size_t kHeaderSize = internal::kCheckedHeaderBytes;
constexpr std::size_t kNodeBytes = 28;
constexpr std::size_t kMaxNameBytes = 256;

// Model strings (class names): a u16 length, at most kMaxNameBytes; longer
// names are cut when written.
class Writer : public internal::ByteWriter {
 public:
  void putString(const std::string& s) {
    ByteWriter::putString<std::uint16_t>(std::string_view(s).substr(0, kMaxNameBytes));
  }
};

class Reader : public internal::ByteReader {
 public:
  using ByteReader::ByteReader;
  Status getString(std::string& s, const char* what) {
    return ByteReader::getString<std::uint16_t>(s, what, kMaxNameBytes);
  }
};

Result<RandomForest> decodePayload(Reader& r, std::uint32_t version) {
  const std::string& src = r.source();
  std::uint32_t num_classes = 0;
  SEMMAP_RETURN_IF_ERROR(r.get(num_classes, "class count"));
  if (num_classes == 0 || num_classes > static_cast<std::uint32_t>(kMaxClasses)) {
    return dataLossError(src + ": class count " + std::to_string(num_classes) + " outside [1, " +
                         std::to_string(kMaxClasses) + "]");
  }
  std::vector<ClassInfo> infos(num_classes);
  for (std::uint32_t c = 0; c < num_classes; ++c) {
    infos[c].index = static_cast<ClassId>(c);
    for (auto& channel : infos[c].rgb) SEMMAP_RETURN_IF_ERROR(r.get(channel, "class colour"));
    SEMMAP_RETURN_IF_ERROR(r.getString(infos[c].name, "class name"));
  }
  std::int32_t ignore_value = 0;
  std::string ignore_name;
  SEMMAP_RETURN_IF_ERROR(r.get(ignore_value, "ignore value"));
  SEMMAP_RETURN_IF_ERROR(r.getString(ignore_name, "ignore name"));
  auto table = ClassTable::create(std::move(infos), ignore_value, ignore_name);
  if (!table.isOk()) return dataLossError(src + ": bad class table: " + table.status().message());

  std::vector<float> prior(num_classes);
  for (float& p : prior) SEMMAP_RETURN_IF_ERROR(r.get(p, "prior"));

  FeatureParams fp;
  std::uint8_t normalized = 0, families = 0;
  SEMMAP_RETURN_IF_ERROR(r.get(normalized, "feature parameters"));
  SEMMAP_RETURN_IF_ERROR(r.get(families, "feature parameters"));
  std::int32_t max_offset = 0, max_region = 0;
  SEMMAP_RETURN_IF_ERROR(r.get(max_offset, "feature parameters"));
  SEMMAP_RETURN_IF_ERROR(r.get(max_region, "feature parameters"));
  if (normalized > 1)
    return dataLossError(src + ": bad depth_normalized flag " + std::to_string(normalized));
  fp.depth_normalized = normalized != 0;
  fp.families = static_cast<FeatureFamilies>(families);
  fp.max_offset = max_offset;
  fp.max_region = max_region;
  if (version >= 3) {
    std::int32_t block = 0, step = 0;
    SEMMAP_RETURN_IF_ERROR(r.get(block, "feature parameters"));
    SEMMAP_RETURN_IF_ERROR(r.get(step, "feature parameters"));
    SEMMAP_RETURN_IF_ERROR(r.get(fp.normals.max_relative_jump, "feature parameters"));
    fp.normals.block_px = block;
    fp.normals.step_px = step;
  } else if (families > static_cast<std::uint8_t>(FeatureFamilies::kColorAndDepth)) {
    return dataLossError(src + ": feature families " + std::to_string(families) + " in a version " +
                         std::to_string(version) + " file");
  }
  const int kinds = version >= 3 ? kNumFeatureKinds : kNumThesisFeatureKinds;

  TreeTrainingParams tp;
  std::int32_t ints[7] = {};
  for (auto& v : ints) SEMMAP_RETURN_IF_ERROR(r.get(v, "training parameters"));
  tp.num_trees = ints[0];
  tp.pixels_per_image = ints[1];
  tp.candidates_per_family = ints[2];
  tp.thresholds_per_feature = ints[3];
  tp.threshold_sample_pixels = ints[4];
  tp.min_support = ints[5];
  tp.max_depth = ints[6];
  std::uint8_t sampling = 0, class_weights = 0, prior_mode = 0;
  SEMMAP_RETURN_IF_ERROR(r.get(sampling, "training parameters"));
  SEMMAP_RETURN_IF_ERROR(r.get(class_weights, "training parameters"));
  SEMMAP_RETURN_IF_ERROR(r.get(prior_mode, "training parameters"));
  SEMMAP_RETURN_IF_ERROR(r.get(tp.seed, "training parameters"));
  if (class_weights > 1) return dataLossError(src + ": bad class_weights flag");
  tp.sampling = static_cast<SamplingMode>(sampling);
  tp.class_weights = class_weights != 0;
  tp.prior = static_cast<PriorMode>(prior_mode);

  TrainingStats stats;
  SEMMAP_RETURN_IF_ERROR(r.get(stats.num_images, "training statistics"));
  SEMMAP_RETURN_IF_ERROR(r.get(stats.num_samples, "training statistics"));
  if (version == 1) {
    SEMMAP_RETURN_IF_ERROR(r.get(stats.training_time_s, "training statistics"));
  } else {
    stats.training_time_s = std::numeric_limits<double>::quiet_NaN();
  }

  std::uint32_t num_trees = 0;
  SEMMAP_RETURN_IF_ERROR(r.get(num_trees, "tree count"));
  if (num_trees == 0 || num_trees > static_cast<std::uint32_t>(TreeTrainingParams::kMaxTrees)) {
    return dataLossError(src + ": tree count " + std::to_string(num_trees) + " outside [1, " +
                         std::to_string(TreeTrainingParams::kMaxTrees) + "]");
  }
  std::vector<DecisionTree> trees(num_trees);
  for (std::uint32_t t = 0; t < num_trees; ++t) {
    std::uint32_t num_nodes = 0, num_leaves = 0;
    SEMMAP_RETURN_IF_ERROR(r.get(num_nodes, "node count"));
    SEMMAP_RETURN_IF_ERROR(r.get(num_leaves, "leaf count"));
    // Bound by the bytes actually present before allocating anything.
    if (num_nodes == 0 || num_nodes > static_cast<std::uint32_t>(RandomForest::kMaxNodesPerTree) ||
        num_nodes > r.remaining() / kNodeBytes) {
      return dataLossError(src + ": tree " + std::to_string(t) + " claims " +
                           std::to_string(num_nodes) + " nodes");
    }
    if (num_leaves == 0 || num_leaves > num_nodes ||
        static_cast<std::uint64_t>(num_leaves) * num_classes * 4 > r.remaining()) {
      return dataLossError(src + ": tree " + std::to_string(t) + " claims " +
                           std::to_string(num_leaves) + " leaves");
    }
    DecisionTree& tree = trees[t];
    tree.nodes.resize(num_nodes);
    for (ForestNode& n : tree.nodes) {
      std::uint8_t kind = 0;
      SEMMAP_RETURN_IF_ERROR(r.get(kind, "node"));
      n.feature.kind = static_cast<FeatureKind>(kind);
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.channel_u, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.channel_v, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.reserved, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.ux, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.uy, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.vx, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.vy, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.wu, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.hu, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.wv, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.feature.hv, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.threshold, "node"));
      SEMMAP_RETURN_IF_ERROR(r.get(n.index, "node"));
      if (kind >= kinds)
        return dataLossError(src + ": tree " + std::to_string(t) + ": unknown feature kind " +
                             std::to_string(kind));
      if (n.feature.reserved > ForestNode::kLeafMarker)
        return dataLossError(src + ": tree " + std::to_string(t) + ": bad node marker");
    }
    tree.leaf_distributions.resize(static_cast<std::size_t>(num_leaves) * num_classes);
    for (float& p : tree.leaf_distributions) SEMMAP_RETURN_IF_ERROR(r.get(p, "leaf distribution"));
  }
  if (r.remaining() != 0)
    return dataLossError(src + ": " + std::to_string(r.remaining()) +
                         " unexpected bytes after the trees");
  auto forest = RandomForest::create(std::move(table).value(), std::move(prior), fp, tp, stats,
                                     std::move(trees));
  if (!forest.isOk())
    return invalidArgumentError(src + ": not a valid forest: " + forest.status().message());
  return forest;
}

}  // namespace

std::vector<std::uint8_t> serializeForest(const RandomForest& forest) {
  Writer w;
  const ClassTable& table = forest.classes();
  w.put<std::uint32_t>(static_cast<std::uint32_t>(table.size()));
  for (const ClassInfo& c : table.classes()) {
    for (std::uint8_t v : c.rgb) w.put(v);
    w.putString(c.name);
  }
  w.put<std::int32_t>(table.fileIgnoreValue());
  w.putString(table.ignoreName());
  for (float p : forest.prior()) w.put(p);
  const FeatureParams& fp = forest.featureParams();
  w.put<std::uint8_t>(fp.depth_normalized ? 1 : 0);
  w.put<std::uint8_t>(static_cast<std::uint8_t>(fp.families));
  w.put<std::int32_t>(fp.max_offset);
  w.put<std::int32_t>(fp.max_region);
  w.put<std::int32_t>(fp.normals.block_px);
  w.put<std::int32_t>(fp.normals.step_px);
  w.put(fp.normals.max_relative_jump);
  const TreeTrainingParams& tp = forest.trainingParams();
  for (int v :
       {tp.num_trees, tp.pixels_per_image, tp.candidates_per_family, tp.thresholds_per_feature,
        tp.threshold_sample_pixels, tp.min_support, tp.max_depth}) {
    w.put<std::int32_t>(v);
  }
  w.put<std::uint8_t>(static_cast<std::uint8_t>(tp.sampling));
  w.put<std::uint8_t>(tp.class_weights ? 1 : 0);
  w.put<std::uint8_t>(static_cast<std::uint8_t>(tp.prior));
  w.put<std::uint64_t>(tp.seed);
  const TrainingStats& st = forest.trainingStats();
  w.put(st.num_images);
  w.put(st.num_samples);
  // No training time (format 2): the file depends on the data, options and
  // seed only.
  w.put<std::uint32_t>(static_cast<std::uint32_t>(forest.numTrees()));
  for (const DecisionTree& tree : forest.trees()) {
    w.put<std::uint32_t>(static_cast<std::uint32_t>(tree.nodes.size()));
    w.put<std::uint32_t>(static_cast<std::uint32_t>(tree.numLeaves(forest.numClasses())));
    for (const ForestNode& n : tree.nodes) {
      w.put(static_cast<std::uint8_t>(n.feature.kind));
      w.put(n.feature.channel_u);
      w.put(n.feature.channel_v);
      w.put(n.feature.reserved);
      w.put(n.feature.ux);
      w.put(n.feature.uy);
      w.put(n.feature.vx);
      w.put(n.feature.vy);
      w.put(n.feature.wu);
      w.put(n.feature.hu);
      w.put(n.feature.wv);
      w.put(n.feature.hv);
      w.put(n.threshold);
      w.put(n.index);
    }
    for (float p : tree.leaf_distributions) w.put(p);
  }
  const std::string file = internal::frameWithChecksum(kMagic, kForestFormatVersion, w.bytes());
  return std::vector<std::uint8_t>(file.begin(), file.end());
}

Status saveForest(const RandomForest& forest, const std::string& path) {
  const std::vector<std::uint8_t> bytes = serializeForest(forest);
  // A crash never leaves a half-written model where a service would load it.
  const Status s =
      writeFileAtomic(*posixFileSystem(), path,
                      std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  if (!s.isOk()) return internalError("cannot write model file " + path + ": " + s.message());
  return okStatus();
}

Result<RandomForest> deserializeForest(const std::vector<std::uint8_t>& bytes,
                                       const std::string& source) {
  const std::string_view file(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (bytes.size() < kHeaderSize + 8) {
    return dataLossError(source + ": " + std::to_string(bytes.size()) +
                         " bytes is too short for a model file");
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    return dataLossError(source + ": not a semmap forest (bad magic)");
  }
  const auto version = internal::loadRaw<std::uint32_t>(file, 8);
  if (version < kOldestForestFormatVersion || version > kForestFormatVersion) {
    return invalidArgumentError(source + ": model format version " + std::to_string(version) +
                                " is not supported (this build reads versions " +
                                std::to_string(kOldestForestFormatVersion) + " to " +
                                std::to_string(kForestFormatVersion) + ")");
  }
  const auto payload_size = internal::loadRaw<std::uint64_t>(file, 12);
  if (payload_size != bytes.size() - kHeaderSize - 8) {
    return dataLossError(
        source + ": header says " + std::to_string(payload_size) + " payload bytes, file has " +
        std::to_string(bytes.size() - kHeaderSize - 8) + " (truncated or corrupted)");
  }
  const std::string_view payload = file.substr(kHeaderSize, payload_size);
  if (internal::loadRaw<std::uint64_t>(file, kHeaderSize + payload_size) !=
      internal::fnv1a64(payload))
    return dataLossError(source + ": checksum mismatch (corrupted file)");
  Reader reader(payload, source);
  return decodePayload(reader, version);
}

Result<std::shared_ptr<const RandomForest>> loadForest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return notFoundError("cannot open model file " + path);
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) return dataLossError("cannot read model file " + path);
  // Models are megabytes; refuse absurd sizes instead of allocating them.
  constexpr std::streamoff kMaxModelBytes = std::streamoff{4} << 30;
  if (size > kMaxModelBytes)
    return dataLossError(path + ": " + std::to_string(size) + " bytes is larger than any model");
  in.seekg(0, std::ios::beg);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), size);
  if (!in) return dataLossError("cannot read model file " + path);
  SEMMAP_ASSIGN_OR_RETURN(RandomForest forest, deserializeForest(bytes, path));
  return std::make_shared<const RandomForest>(std::move(forest));
}

}  // namespace semmap
