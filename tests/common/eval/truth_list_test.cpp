// Ground-truth object lists for `semmap query --truth / --truth-data`.
#include "semmap/eval/truth_list.h"

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "semmap/synth/sequence.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

std::string writeFile(const testing::TempDir& dir, const std::string& text) {
  const std::string path = dir.file("objects.csv");
  std::ofstream(path) << text;
  return path;
}

TEST(TruthList, ReadsTheColumnsTheHeaderNamesInAnyOrder) {
  const testing::TempDir dir;
  const std::string path =
      writeFile(dir, "cz,class,instance,cy,cx\n0.8, mug ,7,0.2,0.1\n\n1.0,bowl,9,-0.5,0.25\n");
  auto t = readTruthObjectsCsv(path);
  ASSERT_TRUE(t.isOk()) << t.status();
  ASSERT_EQ(t->size(), 2u);
  EXPECT_EQ((*t)[0].id, "7");
  EXPECT_EQ((*t)[0].class_name, "mug");
  EXPECT_TRUE((*t)[0].centroid_W.isApprox(Eigen::Vector3d(0.1, 0.2, 0.8)));
  EXPECT_EQ((*t)[1].id, "9");
  EXPECT_TRUE((*t)[1].centroid_W.isApprox(Eigen::Vector3d(0.25, -0.5, 1.0)));
}

TEST(TruthList, IdsAreRowNumbersWithoutAnInstanceColumn) {
  const testing::TempDir dir;
  auto t = readTruthObjectsCsv(writeFile(dir, "class,cx,cy,cz\nmug,0,0,0\ncan,1,1,1\n"));
  ASSERT_TRUE(t.isOk()) << t.status();
  ASSERT_EQ(t->size(), 2u);
  EXPECT_EQ((*t)[0].id, "1");
  EXPECT_EQ((*t)[1].id, "2");
}

TEST(TruthList, ErrorsNameTheFileAndLine) {
  const testing::TempDir dir;
  auto missing = readTruthObjectsCsv(dir.file("none.csv"));
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  auto header = readTruthObjectsCsv(writeFile(dir, "class,x,y,z\nmug,0,0,0\n"));
  EXPECT_EQ(header.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(header.status().message().find("header must name class, cx, cy, cz"),
            std::string::npos);
  auto cells = readTruthObjectsCsv(writeFile(dir, "class,cx,cy,cz\nmug,0,0,0\nmug,1,2\n"));
  EXPECT_EQ(cells.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(cells.status().message().find(":3: too few cells"), std::string::npos)
      << cells.status();
  auto number = readTruthObjectsCsv(writeFile(dir, "class,cx,cy,cz\nmug,0,zero,0\n"));
  EXPECT_EQ(number.status().code(), StatusCode::kInvalidArgument);
  auto empty = readTruthObjectsCsv(writeFile(dir, ""));
  EXPECT_EQ(empty.status().code(), StatusCode::kInvalidArgument);
}

TEST(TruthList, NearestIsOfTheSameClassIgnoringCase) {
  const std::vector<ListedTruthObject> truth = {{"1", "Mug", Eigen::Vector3d(0, 0, 0)},
                                                {"2", "bowl", Eigen::Vector3d(1, 0, 0)},
                                                {"3", "mug", Eigen::Vector3d(2, 0, 0)}};
  const auto [t, d] = nearestListedTruth(truth, "MUG", Eigen::Vector3d(1.2, 0, 0));
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->id, "3");
  EXPECT_NEAR(d, 0.8, 1e-12);
  const auto [none, inf] = nearestListedTruth(truth, "can", Eigen::Vector3d::Zero());
  EXPECT_EQ(none, nullptr);
  EXPECT_TRUE(std::isinf(inf));
}

std::vector<std::unique_ptr<FrameSource>> smallScene(synth::SyntheticSequence* copy) {
  synth::SequenceOptions o;
  o.width_px = 160;
  o.height_px = 120;
  o.trajectory.num_frames = 6;
  auto seq = synth::makeSequence(o, 3);
  EXPECT_TRUE(seq.isOk()) << seq.status();
  *copy = *seq;
  std::vector<std::unique_ptr<FrameSource>> sources;
  sources.push_back(synth::makeFrameSource(std::move(*seq)));
  return sources;
}

TEST(TruthList, FromLabelsFindsTheLargestClustersOfTheClass) {
  synth::SyntheticSequence seq;
  const auto sources = smallScene(&seq);
  LabelTruthOptions options;
  options.cell_m = 0.02;
  options.stride = 2;
  options.count = 1;
  auto t = truthObjectsFromLabels(sources, "mug", options);
  ASSERT_TRUE(t.isOk()) << t.status();
  ASSERT_EQ(t->size(), 1u);
  EXPECT_EQ((*t)[0].id, "L1");
  EXPECT_EQ((*t)[0].class_name, "mug");
  // The cluster is one of the scene's mugs, seen from one side: its centre
  // lies within a mug's size of the true box centre.
  double nearest = 1e9;
  for (const auto& g : seq.groundTruth()) {
    if (g.class_name == "mug")
      nearest = std::min(nearest, (g.centroid_W - (*t)[0].centroid_W).norm());
  }
  EXPECT_LT(nearest, 0.1);
}

TEST(TruthList, FromLabelsNeedsTheClassAndACount) {
  synth::SyntheticSequence seq;
  const auto sources = smallScene(&seq);
  auto unknown = truthObjectsFromLabels(sources, "sofa", LabelTruthOptions{});
  EXPECT_EQ(unknown.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.status().message().find("no class 'sofa'"), std::string::npos);
  LabelTruthOptions none;
  none.count = 0;
  EXPECT_FALSE(truthObjectsFromLabels(sources, "mug", none).isOk());
}

}  // namespace
}  // namespace semmap
