#include <filesystem>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "semmap/datasets/osd_reader.h"
#include "testing/test_util.h"

// In semmap::testing, beside the fixtures (fixtures.h) and TempDir.
namespace semmap::testing {
namespace {
namespace fs = std::filesystem;

// learn0 (box 2, cylinder 3), learn2 (occluded), learn10 (cylinder 2), 8x6.
class OsdLayoutTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = tmp_.path() / "osd";
    for (const char* name : {"learn0", "learn2", "learn10"}) {
      writePng(root_ / (std::string(name) + "-depth.png"), u16(8, 6, 800));
      writePng(root_ / (std::string(name) + "-color.png"),
               cv::Mat(6, 8, CV_8UC3, cv::Scalar(5, 6, 7)));
      cv::Mat inst(6, 8, CV_8UC1, cv::Scalar(1));
      inst.at<std::uint8_t>(0, 0) = 0;
      inst.at<std::uint8_t>(2, 2) = 2;
      inst.at<std::uint8_t>(3, 3) = std::string(name) == "learn0" ? 3 : 2;
      writePng(root_ / (std::string(name) + "-instance.png"), inst);
    }
    writeText(
        root_ / "objects.csv",
        "frame,instance,class,pixels\nlearn0,2,box,1\nlearn0,3,cylinder,1\nlearn2,2,occluded,2\n"
        "learn10,2,cylinder,2\n");
  }
  Result<std::unique_ptr<FrameSource>> open(const std::string& scheme = "",
                                            const std::string& frames = "") {
    DatasetOptions options;
    options.scheme = scheme;
    options.frames = FrameSelection::parse(frames).value();
    return openOsdDataset(root_.string(), options);
  }
  TempDir tmp_;
  fs::path root_;
};

TEST_F(OsdLayoutTest, ShapeSchemeMapsInstancesAndDropsOccluded) {
  auto source = open();
  ASSERT_OK(source.status());
  EXPECT_EQ((*source)->format(), "osd");
  EXPECT_FALSE((*source)->hasPoses());
  ASSERT_EQ((*source)->size(), 2u);
  EXPECT_EQ((*source)->frameName(0), "learn0");
  EXPECT_EQ((*source)->frameName(1), "learn10");
  EXPECT_EQ((*source)->droppedFrames(), 1u);
  ASSERT_TRUE((*source)->classTable().has_value());
  EXPECT_EQ(*(*source)->classTable(), osdClassTable("shape").value());
  auto f = (*source)->read(0);
  ASSERT_OK(f.status());
  EXPECT_DOUBLE_EQ(f->camera.fx(), 525.0 * 8 / 640);  // scaled to the 8x6 fixture
  EXPECT_FLOAT_EQ(f->depth_m.at<float>(0, 0), 0.8f);
  EXPECT_EQ(f->labels.at<std::uint16_t>(0, 0), kIgnoreLabel);
  EXPECT_EQ(f->labels.at<std::uint16_t>(1, 1), 0);  // table = background
  EXPECT_EQ(f->labels.at<std::uint16_t>(2, 2), 1);  // box
  EXPECT_EQ(f->labels.at<std::uint16_t>(3, 3), 2);  // cylinder
  EXPECT_EQ(f->instances.at<std::uint16_t>(3, 3), 3);
  auto g = (*source)->read(1);
  ASSERT_OK(g.status());
  EXPECT_EQ(g->labels.at<std::uint16_t>(2, 2), 2);
}

TEST_F(OsdLayoutTest, ObjectSchemeKeepsAllFramesInNaturalOrder) {
  auto source = open("object");
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 3u);
  EXPECT_EQ((*source)->frameName(0), "learn0");
  EXPECT_EQ((*source)->frameName(1), "learn2");
  EXPECT_EQ((*source)->frameName(2), "learn10");
  EXPECT_EQ((*source)->droppedFrames(), 0u);
  EXPECT_EQ((*source)->classTable()->name(1), "object");
  auto f = (*source)->read(1);
  ASSERT_OK(f.status());
  EXPECT_EQ(f->labels.at<std::uint16_t>(2, 2), 1);
  EXPECT_EQ(f->labels.at<std::uint16_t>(1, 1), 0);
}

TEST_F(OsdLayoutTest, SelectionByPatternAndIndex) {
  auto source = open("object", "learn1*");
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 1u);
  EXPECT_EQ((*source)->frameName(0), "learn10");
  source = open("object", "1");
  ASSERT_OK(source.status());
  EXPECT_EQ((*source)->frameName(0), "learn2");
  EXPECT_STATUS_CODE(open("shape", "learn2").status(), StatusCode::kInvalidArgument);
}

// Issue 21: the dropped count is of the selection (learn2 is occluded but
// not selected by learn1*).
TEST_F(OsdLayoutTest, DroppedFramesAreThoseOfTheSelection) {
  auto all = open("shape");
  ASSERT_OK(all.status());
  EXPECT_EQ((*all)->droppedFrames(), 1u);
  auto some = open("shape", "learn1*");
  ASSERT_OK(some.status());
  EXPECT_EQ((*some)->size(), 1u);
  EXPECT_EQ((*some)->droppedFrames(), 0u) << (*some)->droppedReason();
  EXPECT_TRUE((*some)->droppedReason().empty());
}

// Issue 21: an unorganised cloud (one row of points) is named as such and
// skipped, not reported as an impossible image size.
TEST_F(OsdLayoutTest, UnorganisedCloudsAreNamedAndSkipped) {
  writePng(root_ / "learn3-depth.png", u16(20, 1, 800));
  writePng(root_ / "learn3-color.png", cv::Mat(1, 20, CV_8UC3, cv::Scalar(5, 6, 7)));
  writePng(root_ / "learn3-instance.png", cv::Mat(1, 20, CV_8UC1, cv::Scalar(1)));
  auto source = open("object");
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 3u);
  for (std::size_t i = 0; i < (*source)->size(); ++i) EXPECT_NE((*source)->frameName(i), "learn3");
  EXPECT_EQ((*source)->droppedFrames(), 1u);
  EXPECT_NE((*source)->droppedReason().find("learn3 (unorganised point cloud: 20 × 1)"),
            std::string::npos)
      << (*source)->droppedReason();
  const Status only = open("object", "learn3").status();
  EXPECT_STATUS_CODE(only, StatusCode::kInvalidArgument);
  EXPECT_NE(only.message().find("unorganised point cloud: 20 × 1"), std::string::npos) << only;
}

TEST_F(OsdLayoutTest, ClassTableFileAndCameraOverride) {
  writeText(root_ / "classes-shape.txt",
            "0 background 1 1 1\n1 box 2 2 2\n2 cylinder 3 3 3\n255 unlabelled 0 0 0\n");
  writeText(root_ / "camera.txt", "8 6 6 6 3.5 2.5\n");
  auto source = open();
  ASSERT_OK(source.status());
  EXPECT_EQ((*source)->classTable()->color(1)[0], 2);
  auto f = (*source)->read(0);
  ASSERT_OK(f.status());
  EXPECT_DOUBLE_EQ(f->camera.fx(), 6.0);
}

TEST_F(OsdLayoutTest, ErrorsNameTheFile) {
  writeText(root_ / "objects.csv", "frame,instance,class,pixels\nlearn0,2,sphere,1\n");
  auto unknown = open();
  ASSERT_EQ(unknown.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.status().message().find("objects.csv:2"), std::string::npos)
      << unknown.status();
  writeText(root_ / "objects.csv", "frame,instance,class,pixels\nlearn0,2,box\n");
  EXPECT_NE(open().status().message().find("objects.csv:2"), std::string::npos);
  // Instance 3 of learn0 has no row.
  writeText(root_ / "objects.csv",
            "frame,instance,class,pixels\nlearn0,2,box,1\nlearn10,2,box,1\n");
  auto source = open();
  ASSERT_OK(source.status());
  auto missing_row = (*source)->read(0);
  ASSERT_EQ(missing_row.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing_row.status().message().find("learn0-instance.png"), std::string::npos);
  fs::remove(root_ / "objects.csv");
  EXPECT_STATUS_CODE(open().status(), StatusCode::kNotFound);
  ASSERT_OK(open("object").status());
  writePng(root_ / "learn0-color.png", cv::Mat(5, 8, CV_8UC3, cv::Scalar(0)));
  source = open("object");
  ASSERT_OK(source.status());
  auto sizes = (*source)->read(0);
  ASSERT_EQ(sizes.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(sizes.status().message().find("learn0-color.png"), std::string::npos);
  fs::remove(root_ / "learn0-color.png");
  EXPECT_FALSE((*source)->read(0).isOk());
}

TEST(OsdClassTableTest, BuiltInTables) {
  auto shape = osdClassTable("shape");
  ASSERT_OK(shape.status());
  EXPECT_EQ(shape->size(), 3);
  EXPECT_EQ(shape->fileIgnoreValue(), 255);
  EXPECT_EQ(shape->name(2), "cylinder");
  EXPECT_STATUS_CODE(osdClassTable("colour").status(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap::testing
