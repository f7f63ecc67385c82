#include "semmap/map/semantic_octree.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>
#include <octomap/AbstractOcTree.h>

#include "testing/test_util.h"

namespace semmap {
namespace {

// A leaf under `tree` at key with given occupancy and beliefs.
SemanticOcTreeNode* setLeaf(SemanticOcTree& tree, const octomap::OcTreeKey& key, float log_odds,
                            std::int16_t b0, std::int16_t b1) {
  SemanticOcTreeNode* node = tree.setNodeValue(key, log_odds, /*lazy_eval=*/true);
  node->setQuantisedLogBelief(0, b0);
  node->setQuantisedLogBelief(1, b1);
  node->setObservationCount(3);
  return node;
}

TEST(SemanticOcTreeNode, IsSmallAndComparesBeliefs) {
  EXPECT_LE(sizeof(SemanticOcTreeNode), 48u);
  SemanticOcTreeNode a;
  SemanticOcTreeNode b;
  EXPECT_TRUE(a == b);
  a.setQuantisedLogBelief(3, -100);
  EXPECT_FALSE(a == b);
  b.copyData(a);
  EXPECT_TRUE(a == b);
  b.setObservationCount(1);
  EXPECT_FALSE(a == b);
}

TEST(SemanticOcTreeNode, MeanPointAndCountPackIntoTheSameSize) {
  SemanticOcTreeNode node;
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
  SemanticOcTreeNode other;
  other.copyData(node);
  EXPECT_TRUE(other == node);
  other.setMeanOffsets(0.5f, 0.5f, 0.5f);
  EXPECT_FALSE(other == node);  // pruning keeps distinct mean points apart
  node.setObservationCount(100000);
  EXPECT_EQ(node.observationCount(), SemanticOcTreeNode::kMaxObservationCount);
  node.clearMeanPoint();
  EXPECT_FALSE(node.hasMeanPoint());
}

TEST(SemanticOcTreeNode, ProbabilitiesAreNormalisedWithArgmax) {
  SemanticOcTreeNode node;
  node.setQuantisedLogBelief(0, SemanticOcTreeNode::quantise(std::log(0.2f)));
  node.setQuantisedLogBelief(1, SemanticOcTreeNode::quantise(std::log(0.5f)));
  node.setQuantisedLogBelief(2, SemanticOcTreeNode::quantise(std::log(0.3f)));
  float p[3];
  EXPECT_EQ(node.probabilities(3, p), 1);
  EXPECT_NEAR(p[0], 0.2f, 1e-3f);
  EXPECT_NEAR(p[1], 0.5f, 1e-3f);
  EXPECT_NEAR(p[2], 0.3f, 1e-3f);
  EXPECT_EQ(SemanticOcTreeNode::quantise(0.5f), 0);  // beliefs are ≤ 0
  EXPECT_GT(SemanticOcTreeNode::quantise(-1000.0f), SemanticOcTreeNode::kUnusedBelief);
}

TEST(SemanticOcTree, PruningNeverMergesUnlikeBeliefs) {
  SemanticOcTree tree(0.1, 2);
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
  const SemanticOcTreeNode* merged = tree.search(base);
  ASSERT_NE(merged, nullptr);
  EXPECT_EQ(merged->quantisedLogBelief(1), -2000);
  EXPECT_EQ(merged->observationCount(), 3u);
}

TEST(SemanticOcTree, InnerNodesSummariseChildren) {
  SemanticOcTree tree(0.1, 2);
  const octomap::OcTreeKey a(32768, 32768, 32768);
  const octomap::OcTreeKey b(32769, 32768, 32768);
  setLeaf(tree, a, 1.0f, -5, -3000);
  setLeaf(tree, b, -1.0f, -4000, -7);
  tree.updateInnerOccupancy();
  const SemanticOcTreeNode* parent = tree.search(a, 15);
  ASSERT_NE(parent, nullptr);
  EXPECT_FLOAT_EQ(parent->getLogOdds(), 1.0f);   // max, as OctoMap
  EXPECT_EQ(parent->quantisedLogBelief(0), -5);  // per-class max
  EXPECT_EQ(parent->quantisedLogBelief(1), -7);
  EXPECT_EQ(parent->observationCount(), 6u);  // sum
}

TEST(SemanticOcTree, CopyIsDeepAndKeepsTheNodeType) {
  SemanticOcTree tree(0.05, 2);
  for (int i = 0; i < 50; ++i) {
    setLeaf(tree, octomap::OcTreeKey(32768 + i, 32768 - i, 32768 + 2 * i), 0.5f * i / 50,
            static_cast<std::int16_t>(-i), -3);
  }
  tree.updateInnerOccupancy();
  SemanticOcTree copy(tree);
  EXPECT_TRUE(copy.sameContent(tree));
  copy.search(octomap::OcTreeKey(32768 + 7, 32768 - 7, 32768 + 14))->setQuantisedLogBelief(0, -999);
  EXPECT_FALSE(copy.sameContent(tree));
  EXPECT_EQ(
      tree.search(octomap::OcTreeKey(32768 + 7, 32768 - 7, 32768 + 14))->quantisedLogBelief(0), -7);
}

TEST(SemanticOcTree, OctomapFactoryReadsOurFiles) {
  testing::TempDir dir;
  SemanticOcTree tree(0.02, 2);
  for (int i = 0; i < 20; ++i)
    setLeaf(tree, octomap::OcTreeKey(32768 + i, 32768, 32768), 1.5f, -1,
            static_cast<std::int16_t>(-100 * i));
  tree.updateInnerOccupancy();
  ASSERT_TRUE(tree.write(dir.file("tree.ot")));
  std::unique_ptr<octomap::AbstractOcTree> read(octomap::AbstractOcTree::read(dir.file("tree.ot")));
  ASSERT_NE(read, nullptr);
  EXPECT_EQ(read->getTreeType(), "SemanticOcTree_v1");
  auto* semantic = dynamic_cast<SemanticOcTree*>(read.get());
  ASSERT_NE(semantic, nullptr);
  EXPECT_EQ(semantic->size(), tree.size());
  EXPECT_EQ(semantic->search(octomap::OcTreeKey(32768 + 5, 32768, 32768))->quantisedLogBelief(1),
            -500);
}

}  // namespace
}  // namespace semmap
