#include "convert/labellings.h"

#include "semmap/core/class_table.h"

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap::convert {
namespace {

TEST(ConvertLabellings, LabellingFormsCarryWhatTheyPromise) {
  ClassProbabilityImage p = ClassProbabilityImage::create(2, 1, 3);
  p.probabilities = {0.2f, 0.7f, 0.1f, 0.0f, 0.0f, 0.0f};  // pixel 1: no prediction
  p.setPrediction(0, 0);
  v1::Labelling l;
  ASSERT_OK(labellingToProto(p, v1::LABELLING_QUANTISED, 0, &l));
  auto d = labellingFromProto(l);
  ASSERT_OK(d.status());
  EXPECT_EQ(d->labels.at<std::uint16_t>(0, 0), 1);
  EXPECT_EQ(d->labels.at<std::uint16_t>(0, 1), kNoPrediction);
  EXPECT_NEAR(d->confidence.at<float>(0, 0), 0.7f, 1.0f / 255);
  ASSERT_EQ(d->probabilities.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i)
    EXPECT_NEAR(d->probabilities[i], p.probabilities[i], 0.5f / 255 + 1e-6f);

  ASSERT_OK(labellingToProto(p, v1::LABELLING_FLOAT, 0, &l));
  d = labellingFromProto(l);
  ASSERT_OK(d.status());
  EXPECT_EQ(d->probabilities, p.probabilities);

  ASSERT_OK(labellingToProto(p, v1::LABELLING_ARGMAX, 0, &l));
  EXPECT_TRUE(l.probabilities_u8().empty());
  EXPECT_TRUE(l.probabilities_f32().empty());
  ASSERT_OK(labellingToProto(p, v1::LABELLING_NONE, 0, &l));
  EXPECT_TRUE(l.argmax().empty());

  EXPECT_STATUS_CODE(labellingToProto(p, v1::LABELLING_FLOAT, 16, &l),
                     StatusCode::kResourceExhausted);
  p.probabilities.pop_back();
  EXPECT_STATUS_CODE(labellingToProto(p, v1::LABELLING_ARGMAX, 0, &l),
                     StatusCode::kInvalidArgument);

  v1::Labelling broken;
  broken.set_width(4);
  broken.set_height(4);
  broken.set_num_classes(2);
  broken.set_form(v1::LABELLING_ARGMAX);
  broken.set_argmax("xx");
  EXPECT_STATUS_CODE(labellingFromProto(broken).status(), StatusCode::kInvalidArgument);
}

TEST(ConvertLabellings, ArgmaxFromLabelImageKeepsNoPrediction) {
  cv::Mat labels(1, 3, CV_16UC1);
  labels.at<std::uint16_t>(0, 0) = 2;
  labels.at<std::uint16_t>(0, 1) = kIgnoreLabel;
  labels.at<std::uint16_t>(0, 2) = 0;
  cv::Mat confidence(1, 3, CV_32FC1);
  confidence.at<float>(0, 0) = 0.5f;
  confidence.at<float>(0, 1) = 0.9f;  // ignored: no prediction there
  confidence.at<float>(0, 2) = 1.0f;
  v1::Labelling l;
  ASSERT_OK(argmaxLabellingToProto(labels, confidence, 3, &l));
  EXPECT_EQ(l.form(), v1::LABELLING_ARGMAX);
  auto d = labellingFromProto(l);
  ASSERT_OK(d.status());
  EXPECT_EQ(d->labels.at<std::uint16_t>(0, 0), 2);
  EXPECT_EQ(d->labels.at<std::uint16_t>(0, 1), kNoPrediction);
  EXPECT_EQ(d->labels.at<std::uint16_t>(0, 2), 0);
  EXPECT_NEAR(d->confidence.at<float>(0, 0), 0.5f, 1.0f / 255);
  EXPECT_EQ(d->confidence.at<float>(0, 1), 0.0f);
  EXPECT_EQ(d->confidence.at<float>(0, 2), 1.0f);
  EXPECT_STATUS_CODE(argmaxLabellingToProto(labels, cv::Mat(1, 3, CV_8UC1), 3, &l),
                     StatusCode::kInvalidArgument);
}

TEST(ConvertLabellings, UnsetFormMeansArgmax) {
  EXPECT_EQ(formOrArgmax(v1::LABELLING_NONE), v1::LABELLING_ARGMAX);
  EXPECT_EQ(formOrArgmax(v1::LABELLING_FLOAT), v1::LABELLING_FLOAT);
}

}  // namespace
}  // namespace semmap::convert
