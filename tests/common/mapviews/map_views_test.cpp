#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/map/map_query.h"
#include "semmap/map/map_view.h"
#include "semmap/synth/trajectory.h"
#include "testing/test_util.h"
#include "views_fixture.h"

namespace semmap {
namespace {

using testing::fusedScene;

TEST(MapIndexTest, HoldsEveryOccupiedVoxelOnceAndFindsItByKeyAndPoint) {
  const auto& scene = fusedScene();
  const MapIndex& index = *scene.index;
  ASSERT_GT(index.size(), 1000u);
  EXPECT_EQ(index.size(), scene.map.counts().occupied_voxels);
  std::size_t by_class = 0;
  for (int c = 0; c < index.numClasses(); ++c)
    by_class += index.voxelsOfClass(static_cast<ClassId>(c)).size();
  EXPECT_EQ(by_class, index.size());
  for (std::size_t i = 0; i < index.size(); i += 97) {
    const IndexedVoxel& v = index.voxels()[i];
    EXPECT_EQ(index.find(v.key[0], v.key[1], v.key[2]), static_cast<std::int32_t>(i));
    EXPECT_EQ(index.findPoint(v.center_W.cast<double>()), static_cast<std::int32_t>(i));
    EXPECT_EQ(scene.map.findVoxel(v.center_W.cast<double>()), v.node);
    EXPECT_EQ(v.label, index.map().argmax(*v.node));
  }
  EXPECT_EQ(index.findPoint(Eigen::Vector3d(50.0, 50.0, 50.0)), -1);
}

TEST(BackProjectionTest, FusedNoiseFreeMapReproducesGroundTruth) {
  const auto& scene = fusedScene();
  std::size_t labelled = 0, found = 0, agree = 0;
  for (std::size_t i = 0; i < scene.frames.size(); i += 3) {
    const RgbdFrame& frame = scene.frames[i];
    BackProjectionOptions options;
    options.with_distributions = true;
    auto bp = backProject(*scene.index, frame.camera, *frame.T_W_C, frame.depth_m, options);
    ASSERT_OK(bp.status());
    for (int y = 0; y < frame.labels.rows; ++y) {
      for (int x = 0; x < frame.labels.cols; ++x) {
        const ClassId truth = frame.labels.at<std::uint16_t>(y, x);
        if (truth == kIgnoreLabel || !(frame.depth_m.at<float>(y, x) > 0.0f)) continue;
        ++labelled;
        const ClassId fused = bp->labels.at<std::uint16_t>(y, x);
        if (fused == kIgnoreLabel) continue;
        ++found;
        agree += fused == truth ? 1 : 0;
        ASSERT_TRUE(bp->distributions.hasPrediction(x, y));
        const float* p = bp->distributions.pixel(x, y);
        EXPECT_FLOAT_EQ(p[fused], bp->confidence.at<float>(y, x));
      }
    }
  }
  ASSERT_GT(labelled, 10000u);
  // Every pixel of the fused frames landed in a voxel when it was fused.
  EXPECT_EQ(found, labelled);
  // Voxels straddling two surfaces (object on table, occluding edges) hold
  // one label for both; everything else must match.
  EXPECT_GT(static_cast<double>(agree) / static_cast<double>(found), 0.97);
}

TEST(BackProjectionTest, UnknownSpaceIsMarkedUnknownAndBadInputIsAnError) {
  const auto& scene = fusedScene();
  const RgbdFrame& frame = scene.frames.front();
  // Depth far beyond the room: no voxel there.
  cv::Mat far(frame.depth_m.size(), CV_32FC1, cv::Scalar(40.0f));
  auto bp = backProject(*scene.index, frame.camera, *frame.T_W_C, far);
  ASSERT_OK(bp.status());
  EXPECT_EQ(bp->pixels_found, 0u);
  EXPECT_EQ(bp->pixels_with_depth, static_cast<std::size_t>(far.total()));
  EXPECT_EQ(cv::countNonZero(bp->labels != kIgnoreLabel), 0);

  cv::Mat wrong_type(frame.depth_m.size(), CV_16UC1, cv::Scalar(1000));
  EXPECT_STATUS_CODE(backProject(*scene.index, frame.camera, *frame.T_W_C, wrong_type).status(),
                     StatusCode::kInvalidArgument);
  cv::Mat wrong_size(10, 10, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_STATUS_CODE(backProject(*scene.index, frame.camera, *frame.T_W_C, wrong_size).status(),
                     StatusCode::kInvalidArgument);
  Eigen::Isometry3d nan_pose = *frame.T_W_C;
  nan_pose.translation().x() = std::nan("");
  EXPECT_STATUS_CODE(backProject(*scene.index, frame.camera, nan_pose, frame.depth_m).status(),
                     StatusCode::kInvalidArgument);
}

// Rendering tests: map_render_test.cpp.

TEST(QueryTest, FindsEachGeneratedObjectWithinOneVoxelAndNothingElse) {
  const auto& scene = fusedScene();
  const double voxel = scene.map.voxelSizeM();
  const auto truths = scene.sequence.groundTruth();
  ASSERT_GE(truths.size(), 4u);
  for (int c = 1; c < synth::kNumClasses; ++c) {
    std::vector<synth::GroundTruthObject> of_class;
    for (const auto& t : truths) {
      if (t.class_id == c) of_class.push_back(t);
    }
    auto objects = findObjects(*scene.index, static_cast<ClassId>(c));
    ASSERT_OK(objects.status());
    ASSERT_EQ(objects->size(), of_class.size()) << "class " << c;
    for (std::size_t k = 1; k < objects->size(); ++k)
      EXPECT_GE((*objects)[k - 1].score, (*objects)[k].score);
    for (const auto& t : of_class) {
      // The matching object: the one whose box centre is nearest.
      double best = 1e9;
      const MapObject* match = nullptr;
      for (const MapObject& o : *objects) {
        const double d = (o.box_W.center() - t.centroid_W).norm();
        if (d < best) {
          best = d;
          match = &o;
        }
      }
      ASSERT_NE(match, nullptr);
      // The box of the observed voxels is the true box up to one voxel of
      // quantisation on each face, so its centre is within one voxel.
      EXPECT_LE((match->box_W.center() - t.centroid_W).cwiseAbs().maxCoeff(), voxel)
          << t.class_name << " instance " << t.instance_id;
      EXPECT_TRUE(match->box_W.contains(match->centroid_W));
      EXPECT_EQ(match->class_name, t.class_name);
      EXPECT_GT(match->mean_belief, 0.5f);
      EXPECT_GE(match->max_belief, match->mean_belief);
      EXPECT_NEAR(match->volume_m3, static_cast<double>(match->voxel_count) * voxel * voxel * voxel,
                  1e-12);
    }
  }
}

TEST(QueryTest, SizePriorMarginAndCoreHaloKeepEveryGeneratedObject) {
  // The product features of ObjectQueryOptions on real fused geometry (the
  // hand-made belief patterns are in map_query_test): with a size prior
  // that admits the largest generated object, a margin and core/halo
  // grouping, every object is still found once, within one voxel, and
  // nothing else; a size prior below the smallest object drops them all.
  const auto& scene = fusedScene();
  const double voxel = scene.map.voxelSizeM();
  const auto truths = scene.sequence.groundTruth();
  double largest = 0.0, smallest = 1e9;
  for (const auto& t : truths) {
    largest = std::max(largest, t.box_W.sizes().maxCoeff());
    smallest = std::min(smallest, t.box_W.sizes().maxCoeff());
  }
  ObjectQueryOptions o;
  o.min_margin = 0.3f;
  o.core_belief = 0.9f;
  o.halo_voxels = 1;
  o.max_extent_m = largest + 2 * voxel;
  for (int c = 1; c < synth::kNumClasses; ++c) {
    std::size_t expected = 0;
    for (const auto& t : truths) expected += t.class_id == c ? 1 : 0;
    auto objects = findObjects(*scene.index, static_cast<ClassId>(c), o);
    ASSERT_OK(objects.status());
    ASSERT_EQ(objects->size(), expected) << "class " << c;
    for (const MapObject& m : *objects) {
      EXPECT_LE(m.box_W.sizes().maxCoeff(), o.max_extent_m);
      EXPECT_GE(m.mean_margin, 0.3f);
      double best = 1e9;
      for (const auto& t : truths) {
        if (t.class_id == c)
          best = std::min(best, (m.box_W.center() - t.centroid_W).cwiseAbs().maxCoeff());
      }
      EXPECT_LE(best, voxel) << m.class_name << " at " << m.centroid_W.transpose();
    }
  }
  // Solid objects have volume: a thickness prior of one voxel keeps all of
  // them, and their principal extents are sorted and within the box.
  o.min_thickness_m = voxel;
  for (int c = 1; c < synth::kNumClasses; ++c) {
    std::size_t expected = 0;
    for (const auto& t : truths) expected += t.class_id == c ? 1 : 0;
    auto objects = findObjects(*scene.index, static_cast<ClassId>(c), o);
    ASSERT_OK(objects.status());
    EXPECT_EQ(objects->size(), expected) << "class " << c;
    for (const MapObject& m : *objects) {
      const Eigen::Vector3d& e = m.principal_extents_m;
      EXPECT_GE(e.x(), e.y());
      EXPECT_GE(e.y(), e.z());
      EXPECT_GE(e.z(), voxel);
      EXPECT_LE(e.x(), m.box_W.sizes().norm() + 1e-6);
    }
  }
  o.min_thickness_m = 0.0;
  o.max_extent_m = 0.5 * smallest;
  for (int c = 1; c < synth::kNumClasses; ++c) {
    auto objects = findObjects(*scene.index, static_cast<ClassId>(c), o);
    ASSERT_OK(objects.status());
    EXPECT_TRUE(objects->empty()) << "class " << c;
  }
}

TEST(QueryTest, DistributionNearestObjectAndHistogram) {
  const auto& scene = fusedScene();
  const auto truths = scene.sequence.groundTruth();
  const auto& t = truths.front();
  auto objects = findObjects(*scene.index, t.class_id);
  ASSERT_OK(objects.status());
  ASSERT_FALSE(objects->empty());

  // The distribution at an occupied voxel of the object says its class.
  const IndexedVoxel* voxel = nullptr;
  for (const std::uint32_t i : scene.index->voxelsOfClass(t.class_id)) {
    if (t.box_W.contains(scene.index->voxels()[i].center_W.cast<double>())) {
      voxel = &scene.index->voxels()[i];
      break;
    }
  }
  ASSERT_NE(voxel, nullptr);
  auto dist = classDistributionAt(*scene.index, voxel->center_W.cast<double>());
  ASSERT_OK(dist.status());
  ASSERT_EQ(dist->size(), static_cast<std::size_t>(synth::kNumClasses));
  EXPECT_EQ(std::max_element(dist->begin(), dist->end()) - dist->begin(), t.class_id);
  EXPECT_NEAR(std::accumulate(dist->begin(), dist->end(), 0.0), 1.0, 1e-3);
  EXPECT_STATUS_CODE(classDistributionAt(*scene.index, Eigen::Vector3d(0, 0, 2.0)).status(),
                     StatusCode::kNotFound);

  // Nearest object of that class to a point just above the object.
  double distance = 0.0;
  const Eigen::Vector3d above = t.centroid_W + Eigen::Vector3d(0, 0, 0.3);
  auto nearest = nearestObject(*scene.index, t.class_id, above, {}, &distance);
  ASSERT_OK(nearest.status());
  EXPECT_LE((nearest->box_W.center() - t.centroid_W).norm(), 2 * scene.map.voxelSizeM());
  EXPECT_GT(distance, 0.3 - (t.box_W.max().z() - t.centroid_W.z()) - 0.03);
  EXPECT_LT(distance, 0.3);

  // A histogram over the object's box holds its voxels; an empty region
  // (mid-air) holds none.
  // The box grown by half a voxel holds every voxel centre of the object.
  Eigen::AlignedBox3d grown(
      t.box_W.min() - Eigen::Vector3d::Constant(0.5 * scene.map.voxelSizeM()),
      t.box_W.max() + Eigen::Vector3d::Constant(0.5 * scene.map.voxelSizeM()));
  auto h = classHistogram(*scene.index, grown);
  ASSERT_OK(h.status());
  EXPECT_GE(h->voxels[t.class_id], nearest->voxel_count);
  std::size_t sum = 0;
  for (const std::size_t n : h->voxels) sum += n;
  EXPECT_EQ(sum, h->total);
  auto air = classHistogram(*scene.index, Eigen::AlignedBox3d(Eigen::Vector3d(-0.2, -0.2, 1.5),
                                                              Eigen::Vector3d(0.2, 0.2, 1.8)));
  ASSERT_OK(air.status());
  EXPECT_EQ(air->total, 0u);
  // The whole world: every voxel, counted once (the block-scan path).
  auto all = classHistogram(*scene.index, Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-100),
                                                              Eigen::Vector3d::Constant(100)));
  ASSERT_OK(all.status());
  EXPECT_EQ(all->total, scene.index->size());

  ObjectQueryOptions bad;
  bad.connectivity = 7;
  EXPECT_STATUS_CODE(findObjects(*scene.index, 1, bad).status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(findObjects(*scene.index, 99).status(), StatusCode::kInvalidArgument);
}

TEST(QueryTest, ThresholdsAndMinimumSizeFilterObjects) {
  const auto& scene = fusedScene();
  ObjectQueryOptions strict;
  strict.min_belief = 1.0f;  // no fused voxel is certain
  auto none = findObjects(*scene.index, synth::kBoxClass, strict);
  ASSERT_OK(none.status());
  EXPECT_TRUE(none->empty());
  ObjectQueryOptions huge;
  huge.min_voxels = 1000000;
  auto also_none = findObjects(*scene.index, synth::kBoxClass, huge);
  ASSERT_OK(also_none.status());
  EXPECT_TRUE(also_none->empty());
  ObjectQueryOptions one;
  one.max_objects = 1;
  auto best = findObjects(*scene.index, synth::kBackgroundClass, one);
  ASSERT_OK(best.status());
  ASSERT_EQ(best->size(), 1u);
  // The background (room and table) is one big connected component.
  EXPECT_GT(best->front().voxel_count, scene.index->size() / 2);
}

}  // namespace
}  // namespace semmap
