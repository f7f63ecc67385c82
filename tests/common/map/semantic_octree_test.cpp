#include "semmap/map/semantic_octree.h"

#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>

#include <gtest/gtest.h>
#include <octomap/AbstractOcTree.h>

#include "testing/test_util.h"

namespace semmap {
namespace {

// Every node size runs every test (issue 15: the sizes must behave alike).
template <class T>
class SemanticOcTreeSize : public ::testing::Test {};
using TreeSizes =
    ::testing::Types<SemanticOcTree4, SemanticOcTree8, SemanticOcTree16, SemanticOcTree32>;
TYPED_TEST_SUITE(SemanticOcTreeSize, TreeSizes);

// A leaf under `tree` at key with given occupancy and beliefs.
template <class Tree>
typename Tree::NodeType* setLeaf(Tree& tree, const octomap::OcTreeKey& key, float log_odds,
                                 std::int16_t b0, std::int16_t b1) {
  auto* node = tree.setNodeValue(key, log_odds, /*lazy_eval=*/true);
  node->setQuantisedLogBelief(0, b0);
  node->setQuantisedLogBelief(1, b1);
  node->setObservationCount(3);
  return node;
}

TEST(SemanticOcTreeNode, SizesFollowTheSlotCount) {
  // 16 B of OctoMap node (count and mean point in its tail padding) plus
  // 2 B a slot, rounded to the pointer's alignment.
  EXPECT_EQ(sizeof(SemanticOcTreeNodeT<4>), 24u);
  EXPECT_EQ(sizeof(SemanticOcTreeNodeT<8>), 32u);
  EXPECT_EQ(sizeof(SemanticOcTreeNodeT<16>), 48u);
  EXPECT_EQ(sizeof(SemanticOcTreeNodeT<32>), 80u);
  EXPECT_EQ(beliefSlotsFor(0), 0);
  EXPECT_EQ(beliefSlotsFor(1), 4);
  EXPECT_EQ(beliefSlotsFor(4), 4);
  EXPECT_EQ(beliefSlotsFor(5), 8);
  EXPECT_EQ(beliefSlotsFor(8), 8);
  EXPECT_EQ(beliefSlotsFor(9), 16);
  EXPECT_EQ(beliefSlotsFor(17), 32);
  EXPECT_EQ(beliefSlotsFor(32), 32);
  EXPECT_EQ(beliefSlotsFor(33), 0);
  EXPECT_EQ(kMaxMapClasses, 32);
}

TYPED_TEST(SemanticOcTreeSize, NodeComparesBeliefs) {
  using Node = typename TypeParam::NodeType;
  Node a;
  Node b;
  EXPECT_TRUE(a == b);
  a.setQuantisedLogBelief(TypeParam::kSlots - 1, -100);  // the last slot counts too
  EXPECT_FALSE(a == b);
  b.copyData(a);
  EXPECT_TRUE(a == b);
  b.setObservationCount(1);
  EXPECT_FALSE(a == b);
  for (int c = 0; c < TypeParam::kSlots - 1; ++c)
    EXPECT_EQ(a.quantisedLogBelief(c), SemanticOcTreeNode::kUnusedBelief);
}

TYPED_TEST(SemanticOcTreeSize, MeanPointAndCountPackIntoTheSameSize) {
  using Node = typename TypeParam::NodeType;
  Node node;
  EXPECT_FALSE(node.hasMeanPoint());
  EXPECT_EQ(node.meanOffset(0), 0.5f);  // the centre when unset
  node.setMeanOffsets(0.0f, 0.51f, 0.999f);
  ASSERT_TRUE(node.hasMeanPoint());
  EXPECT_FLOAT_EQ(node.meanOffset(0), 0.5f / 32);
  EXPECT_FLOAT_EQ(node.meanOffset(1), 16.5f / 32);
  EXPECT_FLOAT_EQ(node.meanOffset(2), 31.5f / 32);
  // Out of range and NaN clamp to the cube.
  node.setMeanOffsets(-3.0f, 7.0f, std::nanf(""));
  EXPECT_FLOAT_EQ(node.meanOffset(0), 0.5f / 32);
  EXPECT_FLOAT_EQ(node.meanOffset(1), 31.5f / 32);
  EXPECT_FLOAT_EQ(node.meanOffset(2), 0.5f / 32);
  Node other;
  other.copyData(node);
  EXPECT_TRUE(other == node);
  other.setMeanOffsets(0.5f, 0.5f, 0.5f);
  EXPECT_FALSE(other == node);  // pruning keeps distinct mean points apart
  node.setObservationCount(100000);
  EXPECT_EQ(node.observationCount(), SemanticOcTreeNode::kMaxObservationCount);
  node.clearMeanPoint();
  EXPECT_FALSE(node.hasMeanPoint());
}

TYPED_TEST(SemanticOcTreeSize, ProbabilitiesAreNormalisedWithArgmax) {
  typename TypeParam::NodeType node;
  node.setQuantisedLogBelief(0, SemanticOcTreeNode::quantise(std::log(0.2f)));
  node.setQuantisedLogBelief(1, SemanticOcTreeNode::quantise(std::log(0.5f)));
  node.setQuantisedLogBelief(2, SemanticOcTreeNode::quantise(std::log(0.3f)));
  float p[3];
  EXPECT_EQ(node.probabilities(3, p), 1);
  EXPECT_NEAR(p[0], 0.2f, 1e-3f);
  EXPECT_NEAR(p[1], 0.5f, 1e-3f);
  EXPECT_NEAR(p[2], 0.3f, 1e-3f);
  EXPECT_EQ(node.argmax(3), 1);
  EXPECT_EQ(SemanticOcTreeNode::quantise(0.5f), 0);  // beliefs are ≤ 0
  EXPECT_GT(SemanticOcTreeNode::quantise(-1000.0f), SemanticOcTreeNode::kUnusedBelief);
}

TYPED_TEST(SemanticOcTreeSize, PruningNeverMergesUnlikeBeliefs) {
  TypeParam tree(0.1, 2);
  const octomap::OcTreeKey base(32768, 32768, 32768);  // an aligned block of 8
  for (unsigned i = 0; i < 8; ++i) {
    const octomap::OcTreeKey key(base[0] + (i & 1), base[1] + ((i >> 1) & 1),
                                 base[2] + ((i >> 2) & 1));
    setLeaf(tree, key, 2.0f, -10, -2000);
  }
  // One child differs only in its class beliefs.
  setLeaf(tree, base, 2.0f, -2000, -10);
  tree.updateInnerOccupancy();
  const std::size_t before = tree.size();
  tree.prune();
  EXPECT_EQ(tree.size(), before) << "children with different beliefs were merged";
  EXPECT_EQ(tree.search(base)->quantisedLogBelief(0), -2000);

  // Identical children do collapse, and the parent keeps their payload.
  setLeaf(tree, base, 2.0f, -10, -2000);
  tree.prune();
  EXPECT_EQ(tree.size(), before - 8);
  const auto* merged = tree.search(base);
  ASSERT_NE(merged, nullptr);
  EXPECT_EQ(merged->quantisedLogBelief(1), -2000);
  EXPECT_EQ(merged->observationCount(), 3u);
}

TYPED_TEST(SemanticOcTreeSize, InnerNodesSummariseChildren) {
  TypeParam tree(0.1, 2);
  const octomap::OcTreeKey a(32768, 32768, 32768);
  const octomap::OcTreeKey b(32769, 32768, 32768);
  setLeaf(tree, a, 1.0f, -5, -3000);
  setLeaf(tree, b, -1.0f, -4000, -7);
  tree.search(b)->setQuantisedLogBelief(TypeParam::kSlots - 1, -9);
  tree.updateInnerOccupancy();
  const auto* parent = tree.search(a, 15);
  ASSERT_NE(parent, nullptr);
  EXPECT_FLOAT_EQ(parent->getLogOdds(), 1.0f);   // max, as OctoMap
  EXPECT_EQ(parent->quantisedLogBelief(0), -5);  // per-class max
  EXPECT_EQ(parent->quantisedLogBelief(1), -7);
  EXPECT_EQ(parent->quantisedLogBelief(TypeParam::kSlots - 1), -9);
  EXPECT_EQ(parent->observationCount(), 6u);  // sum
  // The size-independent walk sees the same structure.
  const SemanticOcTreeNode* root = tree.getRoot();
  ASSERT_TRUE(root->hasChildren());
  EXPECT_EQ(root->child(0),
            static_cast<const SemanticOcTreeNode*>(tree.getNodeChild(tree.getRoot(), 0)));
}

TYPED_TEST(SemanticOcTreeSize, CopyIsDeepAndKeepsTheNodeType) {
  TypeParam tree(0.05, 2);
  for (int i = 0; i < 50; ++i) {
    setLeaf(tree, octomap::OcTreeKey(32768 + i, 32768 - i, 32768 + 2 * i), 0.5f * i / 50,
            static_cast<std::int16_t>(-i), -3);
  }
  tree.updateInnerOccupancy();
  TypeParam copy(tree);
  EXPECT_TRUE(copy.sameContent(tree));
  copy.search(octomap::OcTreeKey(32768 + 7, 32768 - 7, 32768 + 14))->setQuantisedLogBelief(0, -999);
  EXPECT_FALSE(copy.sameContent(tree));
  EXPECT_EQ(
      tree.search(octomap::OcTreeKey(32768 + 7, 32768 - 7, 32768 + 14))->quantisedLogBelief(0), -7);
}

TYPED_TEST(SemanticOcTreeSize, OctomapFactoryReadsOurFiles) {
  testing::TempDir dir;
  TypeParam tree(0.02, 2);
  for (int i = 0; i < 20; ++i)
    setLeaf(tree, octomap::OcTreeKey(32768 + i, 32768, 32768), 1.5f, -1,
            static_cast<std::int16_t>(-100 * i));
  tree.updateInnerOccupancy();
  ASSERT_TRUE(tree.write(dir.file("tree.ot")));
  std::unique_ptr<octomap::AbstractOcTree> read(octomap::AbstractOcTree::read(dir.file("tree.ot")));
  ASSERT_NE(read, nullptr);
  EXPECT_EQ(read->getTreeType(), std::string(semanticTreeTypeName(TypeParam::kSlots)));
  EXPECT_EQ(read->getTreeType(), "SemanticOcTree" + std::to_string(TypeParam::kSlots) + "_v2");
  auto* semantic = dynamic_cast<TypeParam*>(read.get());
  ASSERT_NE(semantic, nullptr);
  EXPECT_EQ(semantic->size(), tree.size());
  // .ot keeps no class count: the tree reads back with all N slots.
  EXPECT_EQ(semantic->numClasses(), TypeParam::kSlots);
  EXPECT_EQ(semantic->search(octomap::OcTreeKey(32768 + 5, 32768, 32768))->quantisedLogBelief(1),
            -500);
}

// testdata/small_map_v1.ot is the map of map_io_test's smallMap() written by
// writeOctomapTree before issue 15, as the one tree type of then
// ("SemanticOcTree_v1", 16 slots, 3 classes). OctoMap's factory still reads
// it, as a 16-slot tree.
TEST(SemanticOcTree, TreesOfTheSingleOldTypeStillRead) {
  const std::string path =
      std::string(SEMMAP_SOURCE_DIR) + "/tests/common/map/testdata/small_map_v1.ot";
  std::ifstream in(path, std::ios::binary);
  ASSERT_TRUE(in) << path;
  std::stringstream bytes;
  bytes << in.rdbuf();
  ASSERT_NE(bytes.str().find("\nid SemanticOcTree_v1\n"), std::string::npos);
  std::unique_ptr<octomap::AbstractOcTree> read(octomap::AbstractOcTree::read(path));
  ASSERT_NE(read, nullptr);
  auto* tree = dynamic_cast<SemanticOcTree16*>(read.get());
  ASSERT_NE(tree, nullptr) << read->getTreeType();
  EXPECT_EQ(read->getTreeType(), "SemanticOcTree16_v2");
  EXPECT_DOUBLE_EQ(tree->getResolution(), 0.1);
  std::size_t leaves = 0;
  for (auto it = tree->begin_leafs(), end = tree->end_leafs(); it != end; ++it) {
    ++leaves;
    EXPECT_TRUE(it->hasObservations());
    EXPECT_TRUE(it->hasMeanPoint());
    int used = 0;
    for (int c = 0; c < 16; ++c)
      used += it->quantisedLogBelief(c) != SemanticOcTreeNode::kUnusedBelief;
    EXPECT_EQ(used, 3);  // the map's three classes
  }
  EXPECT_GT(leaves, 10u);
}

}  // namespace
}  // namespace semmap
