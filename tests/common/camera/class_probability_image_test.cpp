#include "semmap/camera/class_probability_image.h"

#include <algorithm>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap {
namespace {

TEST(ClassProbabilityImage, CreatedWithoutAnyPrediction) {
  const ClassProbabilityImage image = ClassProbabilityImage::create(3, 2, 4);
  ASSERT_OK(image.validate());
  EXPECT_EQ(image.probabilities.size(), 3u * 2u * 4u);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 3; ++x) {
      EXPECT_FALSE(image.hasPrediction(x, y));
      EXPECT_EQ(image.confidence.at<float>(y, x), 0.0f);
      for (int c = 0; c < 4; ++c) EXPECT_EQ(image.pixel(x, y)[c], 0.0f);
    }
  }
}

TEST(ClassProbabilityImage, PredictionIsTheArgmaxLowestOnTiesWithItsProbability) {
  ClassProbabilityImage image = ClassProbabilityImage::create(2, 1, 3);
  const float tie[] = {0.2f, 0.4f, 0.4f};
  const float clear[] = {0.7f, 0.1f, 0.2f};
  std::copy(std::begin(tie), std::end(tie), image.pixel(0, 0));
  std::copy(std::begin(clear), std::end(clear), image.pixel(1, 0));
  image.setPrediction(0, 0);
  image.setPrediction(1, 0);
  EXPECT_EQ(image.labels.at<std::uint16_t>(0, 0), 1);
  EXPECT_EQ(image.confidence.at<float>(0, 0), 0.4f);
  EXPECT_EQ(image.labels.at<std::uint16_t>(0, 1), 0);
  EXPECT_EQ(image.confidence.at<float>(0, 1), 0.7f);

  image.clearPrediction(1, 0);
  EXPECT_FALSE(image.hasPrediction(1, 0));
  EXPECT_TRUE(image.hasPrediction(0, 0));
  EXPECT_EQ(image.confidence.at<float>(0, 1), 0.0f);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(image.pixel(1, 0)[c], 0.0f);
}

TEST(ClassProbabilityImage, ValidateNamesWhatDoesNotFit) {
  ClassProbabilityImage image = ClassProbabilityImage::create(4, 3, 2);
  image.labels = cv::Mat(3, 4, CV_8UC1, cv::Scalar(0));
  EXPECT_STATUS_CODE(image.validate(), StatusCode::kInvalidArgument);
  EXPECT_NE(image.validate().message().find("labels"), std::string::npos);

  image = ClassProbabilityImage::create(4, 3, 2);
  image.confidence = cv::Mat(2, 4, CV_32FC1, cv::Scalar(0));
  EXPECT_NE(image.validate().message().find("confidence"), std::string::npos);

  image = ClassProbabilityImage::create(4, 3, 2);
  image.probabilities.pop_back();
  EXPECT_STATUS_CODE(image.validate(), StatusCode::kInvalidArgument);

  image = ClassProbabilityImage::create(4, 3, 2);
  image.prior = {0.5f, 0.0f};
  EXPECT_NE(image.validate().message().find("prior[1]"), std::string::npos);
  image.prior = {0.5f, 0.5f};
  EXPECT_OK(image.validate());
}

}  // namespace
}  // namespace semmap
