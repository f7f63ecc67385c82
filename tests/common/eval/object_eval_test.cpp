// Object-level evaluation (issue 22): truth instances from labelled frames,
// matching of predicted objects and the precision/recall/reliability report.
#include "semmap/eval/object_eval.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/camera/pinhole_camera.h"

namespace semmap {
namespace {

constexpr ClassId kMug = 3;
constexpr double kCell = 0.02;

/// A camera at the origin looking along +z at a wall 1 m away; pixels in
/// the given column ranges carry class kMug (and the given instance ids).
RgbdFrame wallFrame(const std::vector<std::array<int, 3>>& columns_instance) {
  RgbdFrame f;
  f.camera = *PinholeCamera::create(160, 120, 100.0, 100.0, 79.5, 59.5);
  f.depth_m = cv::Mat(120, 160, CV_32FC1, cv::Scalar(1.01f));
  f.labels = cv::Mat(120, 160, CV_16UC1, cv::Scalar(0));
  f.instances = cv::Mat(120, 160, CV_16UC1, cv::Scalar(0));
  for (const auto& [u0, u1, instance] : columns_instance) {
    for (int v = 40; v < 80; ++v) {
      for (int u = u0; u < u1; ++u) {
        f.labels.at<std::uint16_t>(v, u) = kMug;
        f.instances.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(instance);
      }
    }
  }
  f.T_W_C = Eigen::Isometry3d::Identity();
  return f;
}

TEST(TruthObjects, ConnectivityWithoutInstancesAndSplitByInstances) {
  // Two separate patches (columns 20-40 and 100-120) and, in a second
  // scene, one patch whose halves are two touching instances.
  const RgbdFrame apart = wallFrame({{20, 40, 0}, {100, 120, 0}});
  TruthObjectOptions o;
  o.cell_m = kCell;
  o.stride = 1;
  TruthObjectAccumulator acc(o);
  for (int i = 0; i < 3; ++i) acc.add(apart);
  const std::vector<TruthObject> objs = acc.objects(kMug);
  ASSERT_EQ(objs.size(), 2u);
  // 20 px at f = 100 and 1 m are 0.2 m wide, 40 px 0.4 m tall.
  for (const TruthObject& t : objs) {
    EXPECT_EQ(t.instance_id, 0);
    EXPECT_NEAR(t.centroid_W.z(), 1.01, 1e-9);
    EXPECT_NEAR(t.principal_extents_m.x(), 0.4, 0.021);
    EXPECT_NEAR(t.principal_extents_m.y(), 0.2, 0.021);
  }
  EXPECT_EQ(acc.classes(), std::vector<ClassId>{kMug});

  const RgbdFrame touching = wallFrame({{40, 60, 1}, {60, 80, 2}});
  TruthObjectAccumulator inst(o);
  for (int i = 0; i < 3; ++i) inst.add(touching);
  EXPECT_EQ(inst.objects(kMug).size(), 2u);
  o.use_instances = false;
  TruthObjectAccumulator blob(o);
  for (int i = 0; i < 3; ++i) blob.add(touching);
  EXPECT_EQ(blob.objects(kMug).size(), 1u) << "without instance ids, touching patches are one";
}

TEST(TruthObjects, CellsSeenInTooFewFramesAreDropped) {
  TruthObjectOptions o;
  o.cell_m = kCell;
  o.min_frames = 3;
  o.stride = 1;  // at stride 2 the 2-px steps (2 cm at 1 m) can skip a cell
  TruthObjectAccumulator acc(o);
  const RgbdFrame f = wallFrame({{20, 40, 0}});
  acc.add(f);
  acc.add(f);
  EXPECT_TRUE(acc.objects(kMug).empty());
  acc.add(f);
  EXPECT_EQ(acc.objects(kMug).size(), 1u);
  EXPECT_TRUE(acc.objects(2).empty());
}

PredictedObject predictedFrom(const TruthObject& t, const TruthObjectAccumulator& grid,
                              const Eigen::Vector3d& shift, double confidence) {
  PredictedObject p;
  p.class_id = t.class_id;
  for (const std::uint64_t k : t.cells) p.voxel_centres_W.push_back(grid.cellCenter(k) + shift);
  p.centroid_W = t.centroid_W + shift;
  p.confidence = confidence;
  return p;
}

TEST(MatchObjects, DistanceOverlapClassAndDuplicates) {
  TruthObjectOptions o;
  o.cell_m = kCell;
  o.stride = 1;
  TruthObjectAccumulator acc(o);
  for (int i = 0; i < 3; ++i) acc.add(wallFrame({{20, 40, 0}, {100, 120, 0}}));
  const std::vector<TruthObject> truth = acc.objects(kMug);
  ASSERT_EQ(truth.size(), 2u);
  std::vector<PredictedObject> pred;
  pred.push_back(predictedFrom(truth[0], acc, Eigen::Vector3d(0.01, 0, 0), 0.9));  // match
  pred.push_back(predictedFrom(truth[0], acc, Eigen::Vector3d::Zero(), 0.5));      // duplicate
  pred.push_back(predictedFrom(truth[1], acc, Eigen::Vector3d(0.2, 0, 0), 0.8));   // too far
  PredictedObject wrong = predictedFrom(truth[1], acc, Eigen::Vector3d::Zero(), 0.7);
  wrong.class_id = 2;
  pred.push_back(wrong);
  // Centroid on truth[1] but its voxels elsewhere: no overlap.
  PredictedObject ghost = predictedFrom(truth[1], acc, Eigen::Vector3d(0, 0, 0.5), 0.6);
  ghost.centroid_W = truth[1].centroid_W;
  pred.push_back(ghost);
  const std::vector<int> m = matchObjects(pred, truth, acc);
  EXPECT_EQ(m, (std::vector<int>{0, -1, -1, -1, -1}));
  // The more confident of two candidates takes the truth object.
  pred[1].confidence = 0.95;
  EXPECT_EQ(matchObjects(pred, truth, acc)[1], 0);
  EXPECT_EQ(matchObjects(pred, truth, acc)[0], -1);
}

TEST(ObjectEvaluation, PrecisionRecallAndReliability) {
  ClassTable classes = *ClassTable::create({{0, "background", {0, 0, 0}},
                                            {1, "a", {1, 1, 1}},
                                            {2, "b", {2, 2, 2}},
                                            {3, "mug", {3, 3, 3}}});
  ObjectEvaluation e(classes, 0.5);
  auto obj = [](double c) {
    PredictedObject p;
    p.class_id = kMug;
    p.confidence = c;
    return p;
  };
  // 4 truth objects; predictions: 0.95 true, 0.85 true, 0.75 false, 0.3 true, 0.1 false.
  e.add(kMug, {obj(0.95), obj(0.85), obj(0.75), obj(0.3), obj(0.1)}, {0, 1, -1, 2, -1}, 4);
  const ObjectClassReport r = e.classReport(kMug);
  EXPECT_EQ(r.tp, 2u);
  EXPECT_EQ(r.fp, 1u);
  EXPECT_EQ(r.fn, 2u);  // truth 2 (matched only below the threshold) and truth 3
  EXPECT_NEAR(r.precision, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(r.recall, 0.5, 1e-12);
  const std::vector<ReliabilityBin> bins = e.reliability();
  ASSERT_EQ(bins.size(), 10u);
  EXPECT_EQ(bins[9].count, 1u);
  EXPECT_NEAR(bins[9].observed_frequency, 1.0, 1e-12);
  EXPECT_EQ(bins[7].count, 1u);
  EXPECT_NEAR(bins[7].observed_frequency, 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(bins[5].mean_confidence));
  // ECE = (|1-.95| + |1-.85| + |0-.75| + |1-.3| + |0-.1|) / 5.
  EXPECT_NEAR(e.expectedCalibrationError(), (0.05 + 0.15 + 0.75 + 0.7 + 0.1) / 5.0, 1e-12);
  EXPECT_EQ(e.total().tp, 2u);
  EXPECT_NE(e.toText().find("mug"), std::string::npos);
}

}  // namespace
}  // namespace semmap
