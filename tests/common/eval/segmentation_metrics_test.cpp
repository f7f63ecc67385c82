#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/eval/segmentation_metrics.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

ClassTable threeClasses() {
  std::vector<ClassInfo> infos = {
      {0, "background", {80, 80, 80}}, {1, "box", {200, 0, 0}}, {2, "cylinder", {0, 0, 200}}};
  return ClassTable::create(std::move(infos)).value();
}

cv::Mat labels(std::initializer_list<int> values, int w) {
  std::vector<std::uint16_t> v;
  for (int x : values) v.push_back(x < 0 ? kIgnoreLabel : static_cast<std::uint16_t>(x));
  cv::Mat m(static_cast<int>(v.size()) / w, w, CV_16UC1);
  std::copy(v.begin(), v.end(), m.ptr<std::uint16_t>(0));
  return m.clone();
}

TEST(ConfusionMatrixTest, HandComputedTable) {
  ConfusionMatrix m(3);
  // truth:     0 0 0 0 1 1 1 2 2 -
  // predicted: 0 0 1 - 1 1 2 2 0 1
  const cv::Mat truth = labels({0, 0, 0, 0, 1, 1, 1, 2, 2, -1}, 10);
  const cv::Mat pred = labels({0, 0, 1, -1, 1, 1, 2, 2, 0, 1}, 10);
  ASSERT_OK(m.accumulate(truth, pred));
  EXPECT_EQ(m.truthPixels(), 9u);
  EXPECT_EQ(m.predictedPixels(), 8u);
  EXPECT_EQ(m.unpredicted(0), 1u);
  const SegmentationReport r = computeReport(m, threeClasses());
  // background: tp 2, fp 1 (a cylinder), fn 1 (predicted box)
  EXPECT_EQ(r.classes[0].tp, 2u);
  EXPECT_EQ(r.classes[0].fp, 1u);
  EXPECT_EQ(r.classes[0].fn, 1u);
  EXPECT_NEAR(r.classes[0].accuracy, 2.0 / 4.0, 1e-12);
  // box: tp 2, fp 1, fn 1; cylinder: tp 1, fp 1, fn 1
  EXPECT_NEAR(r.classes[1].precision, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(r.classes[1].recall, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(r.classes[1].accuracy, 0.5, 1e-12);
  EXPECT_NEAR(r.classes[2].accuracy, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(r.without_background.accuracy, (0.5 + 1.0 / 3.0) / 2.0, 1e-12);
  EXPECT_NEAR(r.with_background.accuracy, (0.5 + 0.5 + 1.0 / 3.0) / 3.0, 1e-12);
  EXPECT_NEAR(r.coverage, 8.0 / 9.0, 1e-12);
  const std::string table = formatReport(r, "t");
  EXPECT_NE(table.find("mean w/o background"), std::string::npos);
  EXPECT_NE(reportToJson(r).find("\"coverage\": 0.888889"), std::string::npos) << reportToJson(r);
  EXPECT_EQ(confusionToCsv(m, threeClasses()).substr(0, 52),
            "truth\\predicted,background,box,cylinder,unpredicted\n");
}

TEST(ConfusionMatrixTest, UndefinedClassesAreLeftOutOfMeans) {
  ConfusionMatrix m(3);
  ASSERT_OK(m.accumulate(labels({0, 1}, 2), labels({0, 1}, 2)));
  const SegmentationReport r = computeReport(m, threeClasses());
  EXPECT_TRUE(std::isnan(r.classes[2].accuracy));
  EXPECT_NEAR(r.without_background.accuracy, 1.0, 1e-12);
  EXPECT_NE(reportToJson(r).find("null"), std::string::npos);
}

TEST(ConfusionMatrixTest, RejectsMismatchedInput) {
  ConfusionMatrix m(3);
  EXPECT_STATUS_CODE(m.accumulate(labels({0, 1}, 2), labels({0, 1, 2, 0}, 2)),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(m.accumulate(labels({0, 7}, 2), labels({0, 1}, 2)),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(m.accumulate(labels({0, 1}, 2), labels({0, 9}, 2)),
                     StatusCode::kInvalidArgument);
  cv::Mat f(1, 2, CV_32FC1, cv::Scalar(0));
  EXPECT_STATUS_CODE(m.accumulate(f, labels({0, 1}, 2)), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.truthPixels(), 0u) << "a rejected frame adds nothing";
  EXPECT_STATUS_CODE(m.merge(ConfusionMatrix(2)), StatusCode::kInvalidArgument);
}

// SPEC §6: 2D and 3D are compared on the pixels both predict; each keeps
// its own coverage.
TEST(PairedEvaluationTest, ComparesOnCommonPixels) {
  PairedEvaluation e(3);
  const cv::Mat truth = labels({1, 1, 1, 1}, 4);
  const cv::Mat a = labels({1, 1, 0, 1}, 4);    // predicts all, one wrong
  const cv::Mat b = labels({1, -1, -1, 1}, 4);  // predicts half, all right
  ASSERT_OK(e.accumulate(truth, a, b));
  EXPECT_EQ(e.allA().predictedPixels(), 4u);
  EXPECT_EQ(e.allB().predictedPixels(), 2u);
  EXPECT_EQ(e.commonA().predictedPixels(), 2u);
  EXPECT_EQ(e.commonB().predictedPixels(), 2u);
  EXPECT_EQ(e.commonA().at(1, 1), 2u) << "A's mistake falls outside the common pixels";
  const SegmentationReport rb = computeReport(e.allB(), threeClasses());
  EXPECT_NEAR(rb.coverage, 0.5, 1e-12);
}

TEST(WritersTest, ConfusionPngAndTextFiles) {
  testing::TempDir dir;
  ConfusionMatrix m(3);
  ASSERT_OK(m.accumulate(labels({0, 1, 2, 2}, 4), labels({0, 1, 2, 1}, 4)));
  ASSERT_OK(writeConfusionPng(m, threeClasses(), dir.file("c.png")));
  auto img = readImage(dir.file("c.png"), -1);
  ASSERT_OK(img.status());
  EXPECT_GT(img->cols, 3 * 64);
  ASSERT_OK(writeTextFile(dir.file("r.json"), reportToJson(computeReport(m, threeClasses()))));
  EXPECT_GT(std::filesystem::file_size(dir.file("r.json")), 100u);
  EXPECT_STATUS_CODE(writeTextFile("/nonexistent/dir/x.json", "x"), StatusCode::kInternal);
}

}  // namespace
}  // namespace semmap
