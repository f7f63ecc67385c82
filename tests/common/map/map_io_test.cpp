#include <cstring>
#include <fstream>
#include <memory>
#include <random>

#include <gtest/gtest.h>
#include <octomap/AbstractOcTree.h>
#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

#include "map_test_scene.h"
#include "map_test_util.h"
#include "semmap/map/map_file_name.h"
#include "semmap/map/semantic_map.h"
#include "semmap/map/semantic_octree.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

SemanticMap smallMap(double res = 0.1, bool free_space = true) {
  testing::MapScene scene;
  scene.boxes.push_back({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.3, 0.3, 0.3), 2});
  MapOptions options;
  options.voxel_size_m = res;
  options.free_space = free_space;
  options.map_prior = {0.5f, 0.3f, 0.2f};
  auto map = SemanticMap::create(options, testing::mapTestClasses(3), {"test-forest", "v1 seed 7"});
  SEMMAP_CHECK(map.isOk());
  for (const auto& T_W_C : testing::orbitPoses({0.15, 0.15, 0.1}, 1.0, 0.7, 3)) {
    const auto view = testing::renderScene(scene, testing::smallCamera(32, 24, 25.0), T_W_C);
    SEMMAP_CHECK(
        map->integrate(view.frame, testing::softFromLabels(view.frame.labels, 3, 0.7f)).isOk());
  }
  return std::move(map).value();
}

// The same voxels, classes, model and options (a map loaded from an older
// format has no frame count, so its bytes differ from a fresh map's).
void expectSameContent(const SemanticMap& a, const SemanticMap& b) {
  EXPECT_TRUE(a.sameTree(b));
  EXPECT_EQ(a.classTable(), b.classTable());
  EXPECT_EQ(a.model(), b.model());
  EXPECT_EQ(a.options().map_prior, b.options().map_prior);
  EXPECT_EQ(a.options().free_space_mode, b.options().free_space_mode);
  EXPECT_EQ(a.options().evidence_cap, b.options().evidence_cap);
  EXPECT_EQ(a.counts().leaf_voxels, b.counts().leaf_voxels);
}

void expectSameMap(const SemanticMap& a, const SemanticMap& b) {
  EXPECT_TRUE(a.sameTree(b));
  EXPECT_EQ(a.classTable(), b.classTable());
  EXPECT_EQ(a.model(), b.model());
  EXPECT_EQ(a.options().map_prior, b.options().map_prior);
  EXPECT_EQ(a.options().free_space, b.options().free_space);
  EXPECT_EQ(a.options().free_space_mode, b.options().free_space_mode);
  EXPECT_EQ(a.options().evidence_cap, b.options().evidence_cap);
  EXPECT_EQ(a.options().voxel_prior, b.options().voxel_prior);
  EXPECT_DOUBLE_EQ(a.options().voxel_size_m, b.options().voxel_size_m);
  EXPECT_EQ(a.counts().occupied_voxels, b.counts().occupied_voxels);
  EXPECT_EQ(a.counts().leaf_voxels, b.counts().leaf_voxels);
  EXPECT_EQ(a.serialize(), b.serialize());
}

TEST(MapIo, RoundTripIsExact) {
  for (const double res : {0.02, 0.1}) {
    const SemanticMap map = smallMap(res);
    ASSERT_GT(map.counts().occupied_voxels, 10u);
    auto back = SemanticMap::deserialize(map.serialize());
    ASSERT_TRUE(back.isOk()) << back.status();
    expectSameMap(map, *back);
  }
}

TEST(MapIo, EmptyMapRoundTrips) {
  auto map = SemanticMap::create({}, testing::mapTestClasses(2));
  ASSERT_TRUE(map.isOk());
  auto back = SemanticMap::deserialize(map->serialize());
  ASSERT_TRUE(back.isOk()) << back.status();
  EXPECT_EQ(back->tree().size(), 0u);
}

TEST(MapIo, SaveAndLoadFiles) {
  testing::TempDir dir;
  const SemanticMap map = smallMap();
  ASSERT_OK(map.save(dir.file("kitchen.smap")));
  auto back = SemanticMap::load(dir.file("kitchen.smap"));
  ASSERT_TRUE(back.isOk()) << back.status();
  expectSameMap(map, *back);
  EXPECT_STATUS_CODE(SemanticMap::load(dir.file("missing.smap")).status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(map.save(dir.file("no/such/dir/x.smap")), StatusCode::kInternal);
}

TEST(MapIo, ForeignAndFutureFilesAreRejectedClearly) {
  const Status foreign = SemanticMap::deserialize("# Octomap OcTree file\nid OcTree\n").status();
  EXPECT_EQ(foreign.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(foreign.message().find("not a semmap map file"), std::string::npos) << foreign;
  std::string bytes = smallMap().serialize();
  bytes[8] = 8;  // format version 8
  const Status future = SemanticMap::deserialize(bytes).status();
  EXPECT_EQ(future.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(future.message().find("version 8"), std::string::npos) << future;
  EXPECT_NE(future.message().find("versions 1 to 7"), std::string::npos) << future;
  bytes[8] = 0;
  EXPECT_STATUS_CODE(SemanticMap::deserialize(bytes).status(), StatusCode::kInvalidArgument);
}

TEST(MapIo, WrittenMapsCarryMeanPoints) {
  const SemanticMap map = smallMap();
  std::size_t leaves = 0, with_mean = 0;
  for (const testing::MapLeaf& leaf : testing::mapLeaves(map)) {
    ++leaves;
    with_mean += leaf.node->hasMeanPoint() ? 1 : 0;
    // Free-space-only leaves do not exist: every leaf was hit once.
    EXPECT_TRUE(leaf.node->hasObservations());
  }
  EXPECT_EQ(with_mean, leaves);
  EXPECT_EQ(SemanticMap::deserialize(map.serialize())->serialize(), map.serialize());
}

TEST(MapIo, EvidenceCapAndVoxelPriorRoundTrip) {
  MapOptions options;
  options.evidence_cap = 17;
  options.voxel_prior = VoxelPrior::kUniform;
  auto map = SemanticMap::create(options, testing::mapTestClasses(2));
  ASSERT_TRUE(map.isOk());
  auto back = SemanticMap::deserialize(map->serialize());
  ASSERT_TRUE(back.isOk()) << back.status();
  EXPECT_EQ(back->options().evidence_cap, 17);
  EXPECT_EQ(back->options().voxel_prior, VoxelPrior::kUniform);
  options.evidence_cap = 0;
  options.voxel_prior = VoxelPrior::kLabeller;
  map = SemanticMap::create(options, testing::mapTestClasses(2));
  back = SemanticMap::deserialize(map->serialize());
  ASSERT_TRUE(back.isOk()) << back.status();
  EXPECT_EQ(back->options().evidence_cap, 0);
  EXPECT_EQ(back->options().voxel_prior, VoxelPrior::kLabeller);
}

// testdata/small_map_v1.smap is smallMap() saved by the format-1 writer
// (before mean points). It must load with the same occupancy and beliefs as
// smallMap() builds today (three views: the evidence cap of 3 never bites,
// and the map prior is explicit), its pixel counts (format ≤ 2 counted
// pixels, not frames), no mean points, and the rules it was fused under
// (no cap, uniform voxel prior); saving it again writes the current
// version.
TEST(MapIo, FormatVersionOneStillLoads) {
  auto old = SemanticMap::load(std::string(SEMMAP_SOURCE_DIR) +
                               "/tests/common/map/testdata/small_map_v1.smap");
  ASSERT_TRUE(old.isOk()) << old.status();
  const SemanticMap fresh = smallMap();
  ASSERT_EQ(old->tree().size(), fresh.tree().size());
  EXPECT_EQ(old->counts().occupied_voxels, fresh.counts().occupied_voxels);
  EXPECT_EQ(old->classTable(), fresh.classTable());
  EXPECT_EQ(old->model(), fresh.model());
  std::size_t leaves = 0;
  for (const testing::MapLeaf& leaf : testing::mapLeaves(fresh)) {
    const SemanticOcTreeNode* node = old->findNode(leaf.key, leaf.depth);
    ASSERT_NE(node, nullptr);
    ++leaves;
    EXPECT_EQ(node->getLogOdds(), leaf.node->getLogOdds());
    EXPECT_GE(node->observationCount(), leaf.node->observationCount());
    // Within one 1/1024-nat step: today's integration quantises each
    // frame's evidence to 16 bits (MapFrameUpdate), which can move a
    // rounding by one step against the version-1 writer's float evidence.
    const auto old_beliefs = old->quantisedLogBeliefs(*node);
    const auto fresh_beliefs = fresh.quantisedLogBeliefs(*leaf.node);
    ASSERT_EQ(old_beliefs.size(), 3u);
    for (int c = 0; c < fresh.numClasses(); ++c) {
      EXPECT_NEAR(old_beliefs[c], fresh_beliefs[c], 1) << "class " << c;
    }
    // The 3-class map of the 16-slot days loads into 4-slot nodes.
    const auto& small = static_cast<const SemanticOcTreeNodeT<4>&>(*node);
    EXPECT_EQ(small.quantisedLogBelief(3), SemanticOcTreeNode::kUnusedBelief);
    EXPECT_FALSE(node->hasMeanPoint());
    EXPECT_EQ(node->meanOffset(0), 0.5f);
    EXPECT_TRUE(leaf.node->hasMeanPoint());
  }
  EXPECT_EQ(old->beliefSlots(), 4);
  EXPECT_GT(leaves, 10u);
  EXPECT_EQ(old->options().evidence_cap, 0);
  EXPECT_EQ(old->options().voxel_prior, VoxelPrior::kUniform);
  const std::string again = old->serialize();
  std::uint32_t version = 0;
  std::memcpy(&version, again.data() + 8, sizeof(version));
  EXPECT_EQ(version, 7u);
  auto back = SemanticMap::deserialize(again);
  ASSERT_TRUE(back.isOk()) << back.status();
  EXPECT_TRUE(back->sameTree(*old));
}

// testdata/small_map_v3.smap is smallMap() saved by the format-3 writer
// (before the free-space mode and voxels without observations). It loads
// as the same map smallMap() builds today, in the clear-seen-surface mode
// it was fused with, and saves as version 4.
TEST(MapIo, FormatVersionThreeStillLoads) {
  auto old = SemanticMap::load(std::string(SEMMAP_SOURCE_DIR) +
                               "/tests/common/map/testdata/small_map_v3.smap");
  ASSERT_TRUE(old.isOk()) << old.status();
  const SemanticMap fresh = smallMap();
  EXPECT_TRUE(old->sameTree(fresh));
  EXPECT_EQ(old->options().activeFreeSpaceMode(), FreeSpaceMode::kClearSeenSurface);
  EXPECT_EQ(old->options().full_ray_pixel_stride, MapOptions::kDefaultFullRayPixelStride);
  // Format 3 kept no frame count or label stride.
  EXPECT_EQ(old->framesFused(), 0u);
  EXPECT_EQ(old->model().label_stride, 1);
  EXPECT_EQ(fresh.framesFused(), 3u);
  std::uint32_t version = 0;
  std::memcpy(&version, old->serialize().data() + 8, sizeof(version));
  EXPECT_EQ(version, 7u);
  auto again = SemanticMap::deserialize(old->serialize());
  ASSERT_TRUE(again.isOk()) << again.status();
  expectSameContent(*again, fresh);
}

// testdata/small_map_v4.smap is smallMap() saved by the format-4 writer
// (before the frame count and the label stride). It loads as the same map
// with no frame count and stride 1, and saves as version 5.
TEST(MapIo, FormatVersionFourStillLoads) {
  auto old = SemanticMap::load(std::string(SEMMAP_SOURCE_DIR) +
                               "/tests/common/map/testdata/small_map_v4.smap");
  ASSERT_TRUE(old.isOk()) << old.status();
  const SemanticMap fresh = smallMap();
  expectSameContent(*old, fresh);
  EXPECT_EQ(old->framesFused(), 0u);
  EXPECT_EQ(old->model().label_stride, 1);
  const std::string again = old->serialize();
  std::uint32_t version = 0;
  std::memcpy(&version, again.data() + 8, sizeof(version));
  EXPECT_EQ(version, 7u);
}

// testdata/small_map_v5.smap is smallMap() saved by the format-5 writer
// (before the block views). It loads as the same map without views and
// saves as version 6.
TEST(MapIo, FormatVersionFiveStillLoads) {
  auto old = SemanticMap::load(std::string(SEMMAP_SOURCE_DIR) +
                               "/tests/common/map/testdata/small_map_v5.smap");
  ASSERT_TRUE(old.isOk()) << old.status();
  const SemanticMap fresh = smallMap();
  expectSameContent(*old, fresh);
  EXPECT_EQ(old->framesFused(), 3u);
  EXPECT_TRUE(old->blockViews().empty());
  EXPECT_FALSE(fresh.blockViews().empty());
  const std::string again = old->serialize();
  std::uint32_t version = 0;
  std::memcpy(&version, again.data() + 8, sizeof(version));
  EXPECT_EQ(version, 7u);
}

// testdata/small_map_v6.smap is smallMap() saved by the format-6 writer
// (before the node size followed the class count: every voxel had 16
// slots). It loads into 4-slot nodes (3 classes) as the map smallMap()
// builds today, views included: saved again, the two are the same bytes.
TEST(MapIo, FormatVersionSixStillLoads) {
  auto old = SemanticMap::load(std::string(SEMMAP_SOURCE_DIR) +
                               "/tests/common/map/testdata/small_map_v6.smap");
  ASSERT_TRUE(old.isOk()) << old.status();
  const SemanticMap fresh = smallMap();
  expectSameContent(*old, fresh);
  EXPECT_EQ(old->beliefSlots(), 4);
  EXPECT_EQ(old->framesFused(), 3u);
  EXPECT_EQ(old->blockViews().size(), fresh.blockViews().size());
  const std::string again = old->serialize();
  std::uint32_t version = 0;
  std::memcpy(&version, again.data() + 8, sizeof(version));
  EXPECT_EQ(version, 7u);
  EXPECT_EQ(again, fresh.serialize());
}

// Format 7 records the node size; a byte that does not match the class
// count is corruption, not a different map.
TEST(MapIo, EveryNodeSizeRoundTripsAndTheSizeByteIsChecked) {
  for (const int classes : {3, 8, 13, 32}) {
    SCOPED_TRACE(std::to_string(classes) + " classes");
    testing::MapScene scene;
    scene.boxes.push_back({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.3, 0.3, 0.3), 2});
    MapOptions options;
    options.voxel_size_m = 0.1;
    auto map = SemanticMap::create(options, testing::mapTestClasses(classes));
    ASSERT_TRUE(map.isOk());
    for (const auto& T_W_C : testing::orbitPoses({0.15, 0.15, 0.1}, 1.0, 0.7, 2)) {
      const auto view = testing::renderScene(scene, testing::smallCamera(32, 24, 25.0), T_W_C);
      ASSERT_OK(
          map->integrate(view.frame, testing::softFromLabels(view.frame.labels, classes, 0.7f)));
    }
    ASSERT_GT(map->counts().occupied_voxels, 10u);
    EXPECT_EQ(map->beliefSlots(), beliefSlotsFor(classes));
    const std::string bytes = map->serialize();
    auto back = SemanticMap::deserialize(bytes);
    ASSERT_TRUE(back.isOk()) << back.status();
    expectSameMap(*map, *back);
    EXPECT_EQ(back->beliefSlots(), map->beliefSlots());
  }
  // An empty map's payload ends with the slot byte, u64 node count, u64
  // frames, i32 label stride and u64 block count; then the u64 checksum.
  auto empty = SemanticMap::create({}, testing::mapTestClasses(3));
  ASSERT_TRUE(empty.isOk());
  std::string bytes = empty->serialize();
  const std::size_t slot_at = bytes.size() - 8 - 8 - 4 - 8 - 8 - 1;
  ASSERT_EQ(static_cast<int>(bytes[slot_at]), 4);
  bytes[slot_at] = 8;
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const char ch : std::string_view(bytes).substr(20, bytes.size() - 28)) {
    h ^= static_cast<unsigned char>(ch);
    h *= 0x100000001b3ull;
  }
  std::memcpy(bytes.data() + bytes.size() - 8, &h, 8);
  const Status wrong = SemanticMap::deserialize(bytes).status();
  EXPECT_EQ(wrong.code(), StatusCode::kDataLoss);
  EXPECT_NE(wrong.message().find("belief slots 8"), std::string::npos) << wrong;
}

// Format 6 keeps the per-block view records (views, directions, range,
// last seen), byte-identically.
TEST(MapIo, BlockViewsRoundTrip) {
  const SemanticMap map = smallMap();
  ASSERT_FALSE(map.blockViews().empty());
  for (const auto& [key, v] : map.blockViews()) {
    EXPECT_GE(v.views, 1u);
    EXPECT_LE(v.views, 3u);
    EXPECT_GE(v.last_sequence, 1u);
    EXPECT_LE(v.last_sequence, 3u);
    EXPECT_GT(v.range_sum_m, 0.0f);
  }
  auto back = SemanticMap::deserialize(map.serialize());
  ASSERT_TRUE(back.isOk()) << back.status();
  ASSERT_EQ(back->blockViews().size(), map.blockViews().size());
  for (const auto& [key, v] : map.blockViews()) {
    const BlockViews& w = back->blockViews().at(key);
    EXPECT_EQ(w.views, v.views);
    EXPECT_EQ(w.last_sequence, v.last_sequence);
    EXPECT_EQ(w.last_time_s, v.last_time_s);
    EXPECT_EQ(w.range_sum_m, v.range_sum_m);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(w.direction_sum[a], v.direction_sum[a]);
  }
  EXPECT_EQ(back->serialize(), map.serialize());
  EXPECT_EQ(map.clone().blockViews().size(), map.blockViews().size());
}

// Format 5 keeps the frame count and the label stride, so a session
// exported and imported again goes on as it was.
TEST(MapIo, FrameCountAndLabelStrideRoundTrip) {
  SemanticMap map = smallMap();
  EXPECT_EQ(map.framesFused(), 3u);
  MapOptions options;
  auto strided = SemanticMap::create(options, testing::mapTestClasses(2), {"m", "v1", 3});
  ASSERT_TRUE(strided.isOk());
  auto back = SemanticMap::deserialize(strided->serialize());
  ASSERT_TRUE(back.isOk()) << back.status();
  EXPECT_EQ(back->model().label_stride, 3);
  EXPECT_EQ(back->framesFused(), 0u);
  back = SemanticMap::deserialize(map.serialize());
  ASSERT_TRUE(back.isOk()) << back.status();
  EXPECT_EQ(back->framesFused(), 3u);
  EXPECT_EQ(map.clone().framesFused(), 3u);
}

// A full-ray-cast map holds free voxels without observations; they are
// stored without beliefs and come back exactly, with the mode.
TEST(MapIo, FullRayCastMapsRoundTrip) {
  testing::MapScene scene;
  scene.boxes.push_back({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.3, 0.3, 0.3), 2});
  MapOptions options;
  options.voxel_size_m = 0.05;
  options.free_space = true;
  options.free_space_mode = FreeSpaceMode::kFullRayCast;
  options.full_ray_pixel_stride = 2;
  auto map = SemanticMap::create(options, testing::mapTestClasses(3));
  ASSERT_TRUE(map.isOk());
  for (const auto& T_W_C : testing::orbitPoses({0.15, 0.15, 0.1}, 1.0, 0.7, 3)) {
    const auto view = testing::renderScene(scene, testing::smallCamera(32, 24, 25.0), T_W_C);
    ASSERT_OK(map->integrate(view.frame, testing::softFromLabels(view.frame.labels, 3, 0.7f)));
  }
  std::size_t unobserved = 0;
  for (const testing::MapLeaf& leaf : testing::mapLeaves(*map))
    unobserved += leaf.node->hasObservations() ? 0 : 1;
  ASSERT_GT(unobserved, 10u);
  auto back = SemanticMap::deserialize(map->serialize());
  ASSERT_TRUE(back.isOk()) << back.status();
  expectSameMap(*map, *back);
  EXPECT_EQ(back->options().activeFreeSpaceMode(), FreeSpaceMode::kFullRayCast);
  EXPECT_EQ(back->options().full_ray_pixel_stride, 2);
}

TEST(MapIo, EveryTruncationIsRejected) {
  const std::string bytes = smallMap().serialize();
  ASSERT_LT(bytes.size(), 24000u) << "keep the fixture small so this test stays fast";
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const auto r = SemanticMap::deserialize(std::string_view(bytes).substr(0, n));
    ASSERT_FALSE(r.isOk()) << "prefix of " << n << " bytes accepted";
    ASSERT_TRUE(r.status().code() == StatusCode::kDataLoss ||
                r.status().code() == StatusCode::kInvalidArgument)
        << r.status();
  }
}

TEST(MapIo, FlippedHeaderBytesAreRejected) {
  const std::string bytes = smallMap().serialize();
  for (std::size_t i = 0; i < 20; ++i) {
    for (const unsigned char mask : {0x01, 0x80, 0xFF}) {
      std::string mutated = bytes;
      mutated[i] = static_cast<char>(mutated[i] ^ mask);
      EXPECT_FALSE(SemanticMap::deserialize(mutated).isOk())
          << "byte " << i << " mask " << int(mask);
    }
  }
}

TEST(MapIo, RandomMutationsAreRejected) {
  const std::string bytes = smallMap().serialize();
  std::mt19937 rng(12345);
  for (int trial = 0; trial < 2000; ++trial) {
    std::string mutated = bytes;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % mutated.size();
      mutated[at] = static_cast<char>(mutated[at] ^ static_cast<char>(1 + rng() % 255));
    }
    EXPECT_FALSE(SemanticMap::deserialize(mutated).isOk()) << "trial " << trial;
  }
}

// With the checksum patched to match, corrupted content reaches the parser
// itself: it must still never crash and never accept nonsense silently.
TEST(MapIo, CorruptedContentWithValidChecksumNeverCrashes) {
  const std::string bytes = smallMap().serialize();
  const auto fnv = [](std::string_view s) {
    std::uint64_t h = 0xcbf29ce484222325ull;
    for (const char ch : s) {
      h ^= static_cast<unsigned char>(ch);
      h *= 0x100000001b3ull;
    }
    return h;
  };
  std::mt19937 rng(99);
  int accepted = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string mutated = bytes;
    const std::size_t at = 20 + rng() % (mutated.size() - 28);
    mutated[at] = static_cast<char>(rng());
    const std::uint64_t h = fnv(std::string_view(mutated).substr(20, mutated.size() - 28));
    std::memcpy(mutated.data() + mutated.size() - 8, &h, 8);
    auto r = SemanticMap::deserialize(mutated);
    if (r.isOk()) {
      ++accepted;  // e.g. a belief or count changed to another legal value
      EXPECT_EQ(r->counts().leaf_voxels + r->counts().inner_nodes, r->tree().size());
    }
  }
  EXPECT_LT(accepted, 3000);
}

TEST(MapIo, OctomapFilesOpenWithOctomapReaders) {
  testing::TempDir dir;
  const SemanticMap map = smallMap(0.05, false);

  ASSERT_OK(map.writeOctomapTree(dir.file("semantic.ot")));
  std::unique_ptr<octomap::AbstractOcTree> semantic(
      octomap::AbstractOcTree::read(dir.file("semantic.ot")));
  ASSERT_NE(semantic, nullptr);
  // Three classes: the 4-slot tree, under its own type name.
  EXPECT_EQ(semantic->getTreeType(), "SemanticOcTree4_v2");
  auto* semantic_tree = dynamic_cast<SemanticOcTree4*>(semantic.get());
  ASSERT_NE(semantic_tree, nullptr);
  EXPECT_EQ(semantic_tree->size(), map.tree().size());
  // The node payload survives OctoMap's format, mean point included.
  for (const testing::MapLeaf& leaf : testing::mapLeaves(map)) {
    const SemanticOcTreeNodeT<4>* node = semantic_tree->search(leaf.key, leaf.depth);
    ASSERT_NE(node, nullptr);
    EXPECT_EQ(node->getLogOdds(), leaf.node->getLogOdds());
    EXPECT_EQ(node->observationCount(), leaf.node->observationCount());
    EXPECT_EQ(node->packedMeanPoint(), leaf.node->packedMeanPoint());
    const auto beliefs = map.quantisedLogBeliefs(*leaf.node);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(node->quantisedLogBelief(c), beliefs[c]);
    EXPECT_EQ(node->quantisedLogBelief(3), SemanticOcTreeNode::kUnusedBelief);
  }

  ASSERT_OK(map.writeOctovisColorTree(dir.file("color.ot")));
  std::unique_ptr<octomap::AbstractOcTree> color(
      octomap::AbstractOcTree::read(dir.file("color.ot")));
  ASSERT_NE(color, nullptr);
  auto* color_tree = dynamic_cast<octomap::ColorOcTree*>(color.get());
  ASSERT_NE(color_tree, nullptr);
  std::size_t leaves = 0;
  for (auto it = color_tree->begin_leafs(), end = color_tree->end_leafs(); it != end; ++it) {
    ++leaves;
    const SemanticOcTreeNode* node = map.findNode(it.getKey());
    ASSERT_NE(node, nullptr);
    const auto rgb = map.classTable().color(static_cast<ClassId>(map.argmax(*node)));
    EXPECT_EQ(it->getColor(), octomap::ColorOcTreeNode::Color(rgb[0], rgb[1], rgb[2]));
  }
  EXPECT_EQ(leaves, map.counts().occupied_voxels);

  ASSERT_OK(map.writeOccupancyBinaryTree(dir.file("occupancy.bt")));
  octomap::OcTree occupancy(0.1);
  ASSERT_TRUE(occupancy.readBinary(dir.file("occupancy.bt")));
  EXPECT_DOUBLE_EQ(occupancy.getResolution(), 0.05);
  std::size_t occupied = 0;
  for (auto it = occupancy.begin_leafs(), end = occupancy.end_leafs(); it != end; ++it) {
    if (occupancy.isNodeOccupied(*it))
      occupied += static_cast<std::size_t>(1) << (3 * (16 - it.getDepth()));
  }
  EXPECT_EQ(occupied, map.counts().occupied_voxels);
}

TEST(MapFileName, OnlySafeSmapNamesAreAccepted) {
  for (const char* ok : {"kitchen.smap", "a.smap", "Run_2-b.v2.smap", "0.smap"}) {
    EXPECT_OK(validateMapFileName(ok));
  }
  // Built with append: GCC 12 reports a false -Warray-bounds on operator+
  // when std::string's members are inlined from a precompiled header.
  std::string longest(kMaxMapFileNameLength - 5, 'x');
  longest.append(".smap");
  EXPECT_OK(validateMapFileName(longest));
  for (const std::string& bad :
       {std::string(""), std::string(".smap"), std::string("map"), std::string("map.ot"),
        std::string("../x.smap"), std::string("a/b.smap"), std::string("a\\b.smap"),
        std::string(".hidden.smap"), std::string("-rf.smap"), std::string("a..b.smap"),
        std::string("sp ace.smap"), std::string("tab\t.smap"), std::string("nul\0x.smap", 10),
        std::string("caf\xC3\xA9.smap"), std::string("x.smap.tmp"), longest + "x"}) {
    EXPECT_EQ(validateMapFileName(bad).code(), StatusCode::kInvalidArgument) << bad;
  }
}

}  // namespace
}  // namespace semmap
