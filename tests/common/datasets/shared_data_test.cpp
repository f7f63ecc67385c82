// Reads one real frame of each set in ../shared/data and checks properties
// the data's README states. Skips when the folder is absent.
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "semmap/camera/pose.h"
#include "semmap/datasets/frame_source.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

TEST(SharedDataTest, OsdLearn0) {
  SEMMAP_SKIP_WITHOUT_SHARED_DATA(data);
  DatasetOptions options;
  options.frames = FrameSelection::parse("learn0").value();
  auto source = openDataset((data / "osd").string(), options);
  ASSERT_OK(source.status());
  EXPECT_EQ((*source)->format(), "osd");
  ASSERT_EQ((*source)->size(), 1u);
  EXPECT_FALSE((*source)->hasPoses());
  ASSERT_TRUE((*source)->classTable().has_value());
  const ClassTable& classes = *(*source)->classTable();
  ASSERT_EQ(classes.size(), 3);
  EXPECT_EQ(classes.name(1), "box");
  EXPECT_EQ(classes.name(2), "cylinder");
  auto frame = (*source)->read(0);
  ASSERT_OK(frame.status());
  EXPECT_EQ(frame->name, "learn0");
  EXPECT_EQ(frame->width(), 640);
  EXPECT_EQ(frame->height(), 480);
  EXPECT_DOUBLE_EQ(frame->camera.fx(), 525.0);
  EXPECT_DOUBLE_EQ(frame->camera.cy(), 239.5);
  ASSERT_TRUE(frame->hasLabels());
  // objects.csv: learn0 holds two boxes, instances 2 and 3.
  int box = 0, cylinder = 0, table = 0, ignore = 0, inst2 = 0, inst3 = 0;
  for (int r = 0; r < frame->height(); ++r) {
    for (int c = 0; c < frame->width(); ++c) {
      const auto l = frame->labels.at<std::uint16_t>(r, c);
      const auto k = frame->instances.at<std::uint16_t>(r, c);
      box += l == 1;
      cylinder += l == 2;
      table += l == 0;
      ignore += l == kIgnoreLabel;
      inst2 += k == 2;
      inst3 += k == 3;
      if (k >= 2) {
        EXPECT_EQ(l, 1) << "(" << c << ", " << r << ")";
      }
    }
  }
  EXPECT_EQ(box, inst2 + inst3);
  EXPECT_EQ(inst2, 20792);  // the pixel counts objects.csv lists
  EXPECT_EQ(inst3, 8177);
  EXPECT_EQ(cylinder, 0);
  EXPECT_GT(table, 0);
  EXPECT_GT(ignore, 0);
}

TEST(SharedDataTest, OsdObjectSchemeKeepsOccludedFrames) {
  SEMMAP_SKIP_WITHOUT_SHARED_DATA(data);
  DatasetOptions options;
  auto shape = openDataset((data / "osd").string(), options);
  ASSERT_OK(shape.status());
  options.scheme = "object";
  auto object = openDataset((data / "osd").string(), options);
  ASSERT_OK(object.status());
  // README: occluded frames learn25-32 and test24-30.
  EXPECT_EQ((*object)->size(), 88u);
  EXPECT_EQ((*shape)->size(), 88u - 8u - 7u);
  EXPECT_EQ((*shape)->droppedFrames(), 15u);
  EXPECT_EQ((*object)->frameName(0), "learn0");
  EXPECT_EQ((*object)->frameName(2), "learn2");  // natural order
  EXPECT_EQ((*object)->classTable()->name(1), "object");
}

TEST(SharedDataTest, SevenScenesFrame0) {
  SEMMAP_SKIP_WITHOUT_SHARED_DATA(data);
  DatasetOptions options;
  options.frames = FrameSelection::parse("0").value();
  const auto dir = data / "7scenes-redkitchen";
  auto source = openDataset(dir.string(), options);
  ASSERT_OK(source.status());
  EXPECT_EQ((*source)->format(), "frames");
  ASSERT_EQ((*source)->size(), 1u);
  EXPECT_TRUE((*source)->hasPoses());
  ASSERT_TRUE((*source)->classTable().has_value());
  const ClassTable& classes = *(*source)->classTable();
  ASSERT_EQ(classes.size(), 5);
  const char* names[] = {"background", "table", "chair", "mug", "floor"};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(classes.name(static_cast<ClassId>(i)), names[i]);
  auto frame = (*source)->read(0);
  ASSERT_OK(frame.status());
  EXPECT_EQ(frame->name, "frame-000000");
  EXPECT_EQ(frame->width(), 640);
  EXPECT_EQ(frame->height(), 480);
  EXPECT_DOUBLE_EQ(frame->camera.fx(), 585.0);
  EXPECT_DOUBLE_EQ(frame->camera.cx(), 320.0);
  // The pose equals the file's matrix.
  std::ifstream in(dir / "frame-000000.pose.txt");
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) in >> m(i / 4, i % 4);
  ASSERT_TRUE(in.good() || in.eof());
  ASSERT_TRUE(frame->T_W_C.has_value());
  // The file's rotation is printed to ~7 digits and not quite orthonormal;
  // the reader re-orthonormalises it, which moves entries by ~6e-5.
  EXPECT_LT((frame->T_W_C->translation() - m.topRightCorner<3, 1>()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((frame->T_W_C->linear() - m.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), 2e-4);
  ASSERT_TRUE(frame->hasLabels());
  int labelled = 0;
  for (int r = 0; r < frame->height(); ++r) {
    for (int c = 0; c < frame->width(); ++c)
      labelled += frame->labels.at<std::uint16_t>(r, c) != kIgnoreLabel;
  }
  EXPECT_GT(labelled, 640 * 480 / 10);
  EXPECT_GT(cv::countNonZero(frame->depth_m), 640 * 480 / 2);
}

TEST(SharedDataTest, SevenScenesFramesBeyondLabelsHaveNone) {
  SEMMAP_SKIP_WITHOUT_SHARED_DATA(data);
  DatasetOptions options;
  options.frames = FrameSelection::parse("499:500").value();
  auto source = openDataset((data / "7scenes-redkitchen").string(), options);
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 2u);
  auto labelled = (*source)->read(0);
  auto unlabelled = (*source)->read(1);
  ASSERT_OK(labelled.status());
  ASSERT_OK(unlabelled.status());
  EXPECT_TRUE(labelled->hasLabels());
  EXPECT_FALSE(unlabelled->hasLabels());
  EXPECT_EQ(unlabelled->name, "frame-000500");
}

}  // namespace
}  // namespace semmap
