// fitFloor (issue 23): the plane through a sequence's floor-labelled pixels
// in the world frame, on rendered views of a floor with a box.
#include "semmap/eval/floor_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "common/forest/geometry_test.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

// Frames in memory, as a dataset reader would hand them out.
class MemorySource final : public FrameSource {
 public:
  MemorySource(std::vector<RgbdFrame> frames, std::optional<ClassTable> classes, bool posed)
      : frames_(std::move(frames)), classes_(std::move(classes)), posed_(posed) {}
  std::string format() const override { return "memory"; }
  std::string path() const override { return "memory"; }
  std::size_t size() const override { return frames_.size(); }
  std::string frameName(std::size_t i) const override { return frames_[i].name; }
  Result<RgbdFrame> read(std::size_t i) const override { return frames_[i]; }
  const std::optional<ClassTable>& classTable() const override { return classes_; }
  bool hasPoses() const override { return posed_; }

 private:
  std::vector<RgbdFrame> frames_;
  std::optional<ClassTable> classes_;
  bool posed_;
};

ClassTable floorClasses() {
  return ClassTable::create({{0, "floor", {0, 0, 255}}, {1, "box", {255, 0, 0}}}).value();
}

// Views over a floor at z = 0.4 from several heights, the whole world
// turned by `R_W'_W` so that up is not an axis.
std::vector<RgbdFrame> views(const Eigen::Matrix3d& R, bool box_labelled_floor = false) {
  std::vector<RgbdFrame> frames;
  for (const double camera_z : {1.1, 1.4, 1.7}) {
    RgbdFrame f = testing::floorFrame(0.4, camera_z, 0.7, 60, 100, 50, 80);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    f.T_W_C = T * *f.T_W_C;
    if (box_labelled_floor) f.labels.setTo(cv::Scalar(0));  // labels bleed onto the box top
    frames.push_back(std::move(f));
  }
  return frames;
}

TEST(FloorFit, FindsATurnedWorldsUpAxisAndFloorHeight) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, -2.0, 0.5).normalized()).toRotationMatrix();
  MemorySource source(views(R), floorClasses(), true);
  auto fit = fitFloor(source, 0, FloorFitOptions{.pixel_step = 2});
  ASSERT_OK(fit.status());
  EXPECT_LT((fit->up_W - R * Eigen::Vector3d::UnitZ()).norm(), 1e-4) << fit->up_W.transpose();
  // Heights along the turned up axis are the untouched world's z.
  EXPECT_NEAR(fit->floor_height_m, 0.4, 1e-4);
  EXPECT_EQ(fit->frames, 3u);
  EXPECT_GT(fit->points, 1000u);
  EXPECT_LT(fit->rms_m, 1e-4);
}

TEST(FloorFit, PointsOffThePlaneAreDroppedBeforeTheSecondFit) {
  // The box top, 30 cm up, labelled floor too: the first fit tilts and
  // lifts, the refit on points within 5 cm of it is the floor again.
  MemorySource source(views(Eigen::Matrix3d::Identity(), true), floorClasses(), true);
  auto fit = fitFloor(source, 0, {});
  ASSERT_OK(fit.status());
  EXPECT_GT(fit->up_W.z(), 0.9999);
  EXPECT_NEAR(fit->floor_height_m, 0.4, 2e-3);
  // A band that keeps the box top in fits the mixture, lifted off the floor.
  auto loose = fitFloor(source, 0, FloorFitOptions{.inlier_distance_m = 1.0});
  ASSERT_OK(loose.status());
  EXPECT_GT(loose->floor_height_m, 0.405);
  EXPECT_GT(loose->points, fit->points);
}

TEST(FloorFit, NeedsPosesLabelsAndFloorPixels) {
  EXPECT_STATUS_CODE(
      fitFloor(MemorySource(views(Eigen::Matrix3d::Identity()), floorClasses(), false), 0).status(),
      StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(
      fitFloor(MemorySource(views(Eigen::Matrix3d::Identity()), std::nullopt, true), 0).status(),
      StatusCode::kInvalidArgument);
  // Class 1 (the box) as the "floor" of frames that show it on few pixels
  // at step 64: too few points.
  EXPECT_STATUS_CODE(
      fitFloor(MemorySource(views(Eigen::Matrix3d::Identity()), floorClasses(), true), 1,
               FloorFitOptions{.pixel_step = 64})
          .status(),
      StatusCode::kFailedPrecondition);
  EXPECT_STATUS_CODE(
      fitFloor(MemorySource({}, floorClasses(), true), 0, FloorFitOptions{.pixel_step = 0})
          .status(),
      StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap
