#include <filesystem>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "semmap/camera/pose.h"
#include "semmap/datasets/frames_reader.h"
#include "testing/test_util.h"

// In semmap::testing, beside the fixtures (fixtures.h) and TempDir.
namespace semmap::testing {
namespace {
namespace fs = std::filesystem;

constexpr const char* kIdentityPose = "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";

// frame-000000..000002 of 8x6, depth 1.5 m, colour .png for 0 and .jpg for
// the rest, labels beside in `seq-labels` for frames 0 and 1.
class FramesLayoutTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = tmp_.path() / "seq";
    writeText(root_ / "camera-intrinsics.txt", "7 0 3.5\n0 7.5 2.5\n0 0 1\n");
    for (int i = 0; i < 3; ++i) {
      const std::string name = "frame-00000" + std::to_string(i);
      writePng(root_ / (name + ".depth.png"), u16(8, 6, 1500));
      writePng(root_ / (name + (i == 0 ? ".color.png" : ".color.jpg")),
               cv::Mat(6, 8, CV_8UC3, cv::Scalar(10, 20, 30)));
      writeText(root_ / (name + ".pose.txt"),
                i == 2 ? "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n" : kIdentityPose);
    }
    labels_ = tmp_.path() / "seq-labels";
    writeText(labels_ / "classes.txt", "0 background 0 0 0\n1 mug 1 2 3\n255 unlabelled 0 0 0\n");
    cv::Mat label(6, 8, CV_8UC1, cv::Scalar(1));
    label.at<std::uint8_t>(0, 0) = 255;
    writePng(labels_ / "frame-000000.label.png", label);
    writePng(labels_ / "frame-000001.label.png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(0)));
  }
  Result<std::unique_ptr<FrameSource>> open(DatasetOptions options = {}) {
    return openFramesDataset(root_.string(), options);
  }
  TempDir tmp_;
  fs::path root_, labels_;
};

TEST_F(FramesLayoutTest, ReadsFramesPosesAndLabelsBeside) {
  auto source = open();
  ASSERT_OK(source.status());
  EXPECT_EQ((*source)->format(), "frames");
  ASSERT_EQ((*source)->size(), 3u);
  EXPECT_TRUE((*source)->hasPoses());
  ASSERT_TRUE((*source)->classTable().has_value());
  EXPECT_EQ((*source)->classTable()->name(1), "mug");
  auto f0 = (*source)->read(0);
  ASSERT_OK(f0.status());
  EXPECT_EQ(f0->name, "frame-000000");
  EXPECT_DOUBLE_EQ(f0->camera.fx(), 7.0);
  EXPECT_DOUBLE_EQ(f0->camera.fy(), 7.5);
  EXPECT_EQ(f0->camera.width(), 8);
  EXPECT_FLOAT_EQ(f0->depth_m.at<float>(2, 2), 1.5f);
  EXPECT_EQ(f0->color.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));
  EXPECT_EQ(f0->labels.at<std::uint16_t>(0, 0), kIgnoreLabel);
  EXPECT_EQ(f0->labels.at<std::uint16_t>(1, 0), 1);
  auto f2 = (*source)->read(2);
  ASSERT_OK(f2.status());
  EXPECT_FALSE(f2->hasLabels());  // no label file: no labels, not an error
  ASSERT_TRUE(f2->T_W_C.has_value());
  EXPECT_NEAR(f2->T_W_C->translation().x(), 0.5, 1e-12);
  auto pose = (*source)->readPose(2);
  ASSERT_OK(pose.status());
  EXPECT_NEAR((*pose)->translation().x(), 0.5, 1e-12);
}

TEST_F(FramesLayoutTest, ExplicitLabelsDirAndSelection) {
  const fs::path other = tmp_.path() / "elsewhere";
  fs::rename(labels_, other);
  auto none = open();
  ASSERT_OK(none.status());
  EXPECT_FALSE((*none)->classTable().has_value());
  DatasetOptions options;
  options.labels_dir = other.string();
  options.frames = FrameSelection::parse("1:").value();
  auto source = open(options);
  ASSERT_OK(source.status());
  ASSERT_EQ((*source)->size(), 2u);
  EXPECT_EQ((*source)->frameName(0), "frame-000001");
  auto f = (*source)->read(0);
  ASSERT_OK(f.status());
  EXPECT_TRUE(f->hasLabels());
  options.labels_dir = (tmp_.path() / "missing").string();
  EXPECT_STATUS_CODE(open(options).status(), StatusCode::kNotFound);
}

// Issue 21: 3DMatch keeps camera-intrinsics.txt at the scene root and the
// frames in seq-NN/ folders.
TEST_F(FramesLayoutTest, ThreeDMatchSceneRootWithSequenceFolders) {
  const fs::path scene = tmp_.path() / "scene";
  fs::create_directories(scene);
  fs::rename(root_ / "camera-intrinsics.txt", scene / "camera-intrinsics.txt");
  fs::rename(root_, scene / "seq-01");
  fs::copy(scene / "seq-01", scene / "seq-02", fs::copy_options::recursive);
  auto one = openDataset((scene / "seq-01").string());
  ASSERT_OK(one.status());
  EXPECT_EQ((*one)->size(), 3u);
  auto frame = (*one)->read(0);
  ASSERT_OK(frame.status());
  EXPECT_DOUBLE_EQ(frame->camera.fx(), 7.0);
  EXPECT_EQ(sceneSequenceFolders(scene.string()),
            (std::vector<std::string>{(scene / "seq-01").string(), (scene / "seq-02").string()}));
  EXPECT_TRUE(sceneSequenceFolders((scene / "seq-01").string()).empty());
  // The root with several sequences names them; with one it is that one.
  const Status several = openDataset(scene.string()).status();
  EXPECT_STATUS_CODE(several, StatusCode::kInvalidArgument);
  EXPECT_NE(several.message().find("2 sequences (seq-01, seq-02)"), std::string::npos) << several;
  fs::remove_all(scene / "seq-02");
  auto root = openDataset(scene.string());
  ASSERT_OK(root.status());
  EXPECT_EQ((*root)->size(), 3u);
}

TEST_F(FramesLayoutTest, MissingIntrinsics) {
  fs::remove(root_ / "camera-intrinsics.txt");
  auto source = open();
  EXPECT_EQ(source.status().code(), StatusCode::kNotFound);
  EXPECT_NE(source.status().message().find("camera-intrinsics.txt"), std::string::npos);
  EXPECT_NE(source.status().message().find("or in the folder above"), std::string::npos);
}

TEST_F(FramesLayoutTest, BadIntrinsicsMatrix) {
  writeText(root_ / "camera-intrinsics.txt", "7 0 3.5\n0 7.5 2.5\n");
  EXPECT_STATUS_CODE(open().status(), StatusCode::kInvalidArgument);
  writeText(root_ / "camera-intrinsics.txt", "7 1 3.5\n0 7.5 2.5\n0 0 1\n");
  EXPECT_STATUS_CODE(open().status(), StatusCode::kInvalidArgument);
}

TEST_F(FramesLayoutTest, MalformedPoseFile) {
  writeText(root_ / "frame-000001.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 zero\n0 0 0 1\n");
  writeText(root_ / "frame-000002.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n");
  auto source = open();
  ASSERT_OK(source.status());
  auto bad = (*source)->read(1);
  ASSERT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("frame-000001.pose.txt:3"), std::string::npos)
      << bad.status();
  auto short_pose = (*source)->read(2);
  ASSERT_EQ(short_pose.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(short_pose.status().message().find("16 numbers"), std::string::npos)
      << short_pose.status();
  writeText(root_ / "frame-000002.pose.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_STATUS_CODE((*source)->read(2).status(), StatusCode::kInvalidArgument);
  fs::remove(root_ / "frame-000002.pose.txt");
  auto missing = (*source)->read(2);
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("frame-000002.pose.txt"), std::string::npos);
}

TEST_F(FramesLayoutTest, MismatchedSizesMissingColourCorruptDepth) {
  writePng(root_ / "frame-000001.color.jpg", cv::Mat(4, 8, CV_8UC3, cv::Scalar(0)));
  writePng(labels_ / "frame-000000.label.png", cv::Mat(6, 7, CV_8UC1, cv::Scalar(0)));
  auto source = open();
  ASSERT_OK(source.status());
  auto colour = (*source)->read(1);
  ASSERT_EQ(colour.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(colour.status().message().find("frame-000001.color.jpg"), std::string::npos)
      << colour.status();
  auto label = (*source)->read(0);
  ASSERT_EQ(label.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(label.status().message().find("frame-000000.label.png"), std::string::npos)
      << label.status();
  fs::remove(root_ / "frame-000002.color.jpg");
  writeText(root_ / "frame-000002.depth.png", "not an image");
  source = open();
  ASSERT_OK(source.status());
  auto depth = (*source)->read(2);
  ASSERT_FALSE(depth.isOk());
  EXPECT_NE(depth.status().message().find("frame-000002.depth.png"), std::string::npos)
      << depth.status();
  // An 8-bit depth image is refused rather than read as millimetres.
  writePng(root_ / "frame-000002.depth.png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(9)));
  auto narrow = (*source)->read(2);
  ASSERT_EQ(narrow.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(narrow.status().message().find("16-bit"), std::string::npos);
  writePng(root_ / "frame-000002.depth.png", u16(8, 6, 1000));
  auto no_colour = (*source)->read(2);
  ASSERT_EQ(no_colour.status().code(), StatusCode::kNotFound);
  EXPECT_NE(no_colour.status().message().find("frame-000002"), std::string::npos);
}

TEST_F(FramesLayoutTest, UnknownLabelValue) {
  writePng(labels_ / "frame-000001.label.png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(4)));
  auto source = open();
  ASSERT_OK(source.status());
  auto f = (*source)->read(1);
  ASSERT_EQ(f.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(f.status().message().find("label value 4"), std::string::npos);
}

}  // namespace
}  // namespace semmap::testing
