// Where a map object's pixels came from (semmap eval3d --where) and the
// first-N check of a query's answers against the true objects.
#include "semmap/eval/object_provenance.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "common/mapviews/table_top_scene.h"

namespace semmap {
namespace {

constexpr int kSizePx = 100;
constexpr ClassId kMug = testing::kTableTopMug;
constexpr ClassId kTable = testing::kTableTopTable;
constexpr std::array<float, testing::kTableTopClasses> kStrongMug{0.05f, 0.05f, 0.90f};

const testing::TableTopRegion kMugRegion{"mug", 0.10, 0.20, -0.10, 0.00, kStrongMug, true};

/// The frame the scene was fused from, with truth labels: mug inside the
/// region, unlabelled in one column of it, table elsewhere.
RgbdFrame topFrame(std::size_t* mug_pixels, std::size_t* unlabelled_pixels) {
  RgbdFrame f;
  f.camera =
      *PinholeCamera::create(kSizePx, kSizePx, kSizePx, kSizePx, 0.5 * kSizePx, 0.5 * kSizePx);
  f.depth_m =
      cv::Mat(kSizePx, kSizePx, CV_32F, cv::Scalar(static_cast<float>(testing::kTableTopPlaneZ)));
  f.labels = cv::Mat(kSizePx, kSizePx, CV_16UC1, cv::Scalar(kTable));
  *mug_pixels = 0;
  *unlabelled_pixels = 0;
  int first_u = -1;
  for (int v = 0; v < kSizePx; ++v) {
    for (int u = 0; u < kSizePx; ++u) {
      const Eigen::Vector3d x = f.camera.backProject(u, v, testing::kTableTopPlaneZ);
      if (x.x() >= kMugRegion.x0 && x.x() < kMugRegion.x1 && x.y() >= kMugRegion.y0 &&
          x.y() < kMugRegion.y1) {
        if (first_u < 0) first_u = u;
        if (u == first_u) {
          f.labels.at<std::uint16_t>(v, u) = kIgnoreLabel;
          ++*unlabelled_pixels;
        } else {
          f.labels.at<std::uint16_t>(v, u) = kMug;
          ++*mug_pixels;
        }
      }
    }
  }
  return f;
}

TEST(ObjectProvenance, CountsThePixelsThatLandInTheObjectsVoxels) {
  const auto scene = testing::buildTableTopScene({kMugRegion}, kSizePx);
  const MapIndex& index = *scene->index;
  ASSERT_FALSE(index.voxelsOfClass(kMug).empty());
  std::size_t mug = 0, unlabelled = 0;
  const RgbdFrame frame = topFrame(&mug, &unlabelled);
  ASSERT_GT(mug, 0u);
  ASSERT_GT(unlabelled, 0u);
  // The forest called every pixel table.
  const cv::Mat forest(kSizePx, kSizePx, CV_16UC1, cv::Scalar(kTable));

  ObjectProvenance provenance(index, {index.voxelsOfClass(kMug)}, testing::kTableTopClasses);
  ASSERT_EQ(provenance.size(), 1u);
  const Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  provenance.add(frame, forest, T, 0);
  provenance.add(frame, forest, T, 0);  // the same frame again: still one frame
  provenance.add(frame, forest, T, 1);

  const ObjectPixelStats& s = provenance.stats(0);
  ASSERT_EQ(s.truth.size(), static_cast<std::size_t>(testing::kTableTopClasses) + 1);
  EXPECT_EQ(s.frames, 2u);
  EXPECT_EQ(s.pixels, 3 * (mug + unlabelled));
  EXPECT_EQ(s.truth[kMug], 3 * mug);
  EXPECT_EQ(s.truth[testing::kTableTopClasses], 3 * unlabelled);
  EXPECT_EQ(s.truth[kTable], 0u);
  EXPECT_EQ(s.forest[kTable], s.pixels);
  EXPECT_NEAR(s.meanRangeM(), testing::kTableTopPlaneZ, 1e-6);
  EXPECT_NEAR(s.minRangeM(), testing::kTableTopPlaneZ, 1e-6);
  EXPECT_NEAR(s.range_max_m, testing::kTableTopPlaneZ, 1e-6);
}

TEST(ObjectProvenance, PixelsOutsideTheMapOrTheObjectsAreNotCounted) {
  const auto scene = testing::buildTableTopScene({kMugRegion}, kSizePx);
  const MapIndex& index = *scene->index;
  std::size_t mug = 0, unlabelled = 0;
  const RgbdFrame frame = topFrame(&mug, &unlabelled);
  ObjectProvenance provenance(index, {index.voxelsOfClass(kMug)}, testing::kTableTopClasses);
  // Shifted 5 m away, no pixel lands in a voxel of the map.
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(5.0, 0.0, 0.0);
  provenance.add(frame, frame.labels, far, 0);
  EXPECT_EQ(provenance.stats(0).pixels, 0u);
  EXPECT_EQ(provenance.stats(0).frames, 0u);
  EXPECT_EQ(provenance.stats(0).minRangeM(), 0.0);
  EXPECT_EQ(provenance.stats(0).meanRangeM(), 0.0);
  // No objects: nothing to count.
  ObjectProvenance none(index, {}, testing::kTableTopClasses);
  none.add(frame, frame.labels, Eigen::Isometry3d::Identity(), 0);
  EXPECT_EQ(none.size(), 0u);
}

TruthObject truthAt(double x, double y) {
  TruthObject t;
  t.centroid_W = Eigen::Vector3d(x, y, 0.0);
  return t;
}

MapObject foundAt(double x, double y) {
  MapObject o;
  o.centroid_W = Eigen::Vector3d(x, y, 0.0);
  return o;
}

TEST(NearestTruth, PicksTheClosestAndSaysWhenThereIsNone) {
  const std::vector<TruthObject> truths = {truthAt(0, 0), truthAt(1, 0)};
  const auto [k, d] = nearestTruth(truths, Eigen::Vector3d(0.9, 0.0, 0.0));
  EXPECT_EQ(k, 1u);
  EXPECT_NEAR(d, 0.1, 1e-12);
  const auto [none, inf] = nearestTruth({}, Eigen::Vector3d::Zero());
  EXPECT_EQ(none, 0u);
  EXPECT_TRUE(std::isinf(inf));
}

TEST(NearestOfFirstFound, OnlyTheFirstNAnswersCount) {
  const std::vector<TruthObject> truths = {truthAt(0, 0), truthAt(1, 0)};
  // The third answer sits on truth 1, but only the first two count.
  const std::vector<MapObject> found = {foundAt(0.01, 0), foundAt(0.5, 0), foundAt(1, 0)};
  const std::vector<double> d = nearestOfFirstFound(truths, found);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_NEAR(d[0], 0.01, 1e-12);
  EXPECT_NEAR(d[1], 0.5, 1e-12);
  const std::vector<double> nothing = nearestOfFirstFound(truths, {});
  EXPECT_TRUE(std::isinf(nothing[0]) && std::isinf(nothing[1]));
}

}  // namespace
}  // namespace semmap
