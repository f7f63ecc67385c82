#include "convert/queries.h"

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "convert/frames.h"
#include "convert/geometry.h"
#include "convert/labellings.h"
#include "testing/test_util.h"

namespace semmap::convert {
namespace {

ClassTable threeClasses() {
  auto table = ClassTable::create(
      {{0, "background", {1, 2, 3}}, {1, "mug", {200, 10, 10}}, {2, "bowl", {10, 200, 10}}});
  EXPECT_OK(table.status());
  return *table;
}

TEST(ConvertQueries, ObjectQueryKeepsDefaultsAndTakesWhatIsSet) {
  auto defaults = objectQueryFromProto(v1::ObjectsByClass());
  ASSERT_OK(defaults.status());
  EXPECT_EQ(defaults->min_belief, ObjectQueryOptions::kDefaultMinBelief);
  EXPECT_EQ(defaults->min_voxels, ObjectQueryOptions::kDefaultMinVoxels);
  EXPECT_EQ(defaults->halo_voxels, ObjectQueryOptions::kDefaultHaloVoxels);

  v1::ObjectsByClass q;
  q.set_min_voxels(7);
  q.set_max_results(2);
  q.set_min_belief(0.8f);
  q.set_halo_voxels(0);
  q.set_max_extent_m(0.5);
  auto o = objectQueryFromProto(q);
  ASSERT_OK(o.status());
  EXPECT_EQ(o->min_voxels, 7);
  EXPECT_EQ(o->max_objects, 2u);
  EXPECT_EQ(o->min_belief, 0.8f);
  EXPECT_EQ(o->halo_voxels, 0);
  EXPECT_EQ(o->max_extent_m, 0.5);
}

TEST(ConvertQueries, BadObjectQueriesNameByClass) {
  v1::ObjectsByClass q;
  q.set_min_belief(1.5f);
  Status s = objectQueryFromProto(q).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("by_class.min_belief"), std::string::npos) << s;
  v1::ObjectsByClass extent;
  extent.set_min_extent_m(0.3);
  extent.set_max_extent_m(0.2);
  s = objectQueryFromProto(extent).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("by_class"), std::string::npos) << s;
}

TEST(ConvertQueries, MapObjectsCarryTheirBoxAndBelief) {
  MapObject o;
  o.class_id = 1;
  o.class_name = "mug";
  o.centroid_W = {1, 2, 3};
  o.box_W = Eigen::AlignedBox3d(Eigen::Vector3d(0.5, 1.5, 2.5), Eigen::Vector3d(1.5, 2.5, 3.5));
  o.voxel_count = 12;
  o.mean_belief = 0.75f;
  v1::MapObject wire;
  mapObjectToProto(o, &wire);
  EXPECT_EQ(wire.class_index(), 1u);
  EXPECT_EQ(wire.class_name(), "mug");
  EXPECT_EQ(vecFromProto(wire.centroid_w()), o.centroid_W);
  EXPECT_EQ(vecFromProto(wire.box_w().min()), o.box_W.min());
  EXPECT_EQ(vecFromProto(wire.box_w().max()), o.box_W.max());
  EXPECT_EQ(wire.voxel_count(), 12u);
  EXPECT_EQ(wire.mean_belief(), 0.75f);
}

TEST(ConvertQueries, BoxesMustBeFiniteAndOrdered) {
  v1::Box3 box;
  vecToProto({0, 0, 0}, box.mutable_min());
  vecToProto({1, 1, 1}, box.mutable_max());
  auto ok = boxFromProto(box, "histogram.box_W");
  ASSERT_OK(ok.status());
  EXPECT_EQ(ok->max(), Eigen::Vector3d(1, 1, 1));
  v1::Box3 inverted = box;
  inverted.mutable_max()->set_y(-1);
  Status s = boxFromProto(inverted, "histogram.box_W").status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "histogram.box_W: max is below min");
  v1::Box3 infinite = box;
  infinite.mutable_min()->set_x(NAN);
  s = boxFromProto(infinite, "histogram.box_W").status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("histogram.box_W.min"), std::string::npos) << s;
}

TEST(ConvertQueries, BeliefsComeBestFirstWithNames) {
  const ClassTable classes = threeClasses();
  const float distribution[] = {0.2f, 0.1f, 0.7f};
  v1::QueryObjectsResponse out;
  classBeliefsToProto(distribution, classes, &out);
  EXPECT_TRUE(out.known());
  ASSERT_EQ(out.beliefs_size(), 3);
  EXPECT_EQ(out.beliefs(0).class_name(), "bowl");
  EXPECT_EQ(out.beliefs(0).class_index(), 2u);
  EXPECT_EQ(out.beliefs(0).belief(), 0.7f);
  EXPECT_EQ(out.beliefs(1).class_name(), "background");
  EXPECT_EQ(out.beliefs(2).class_name(), "mug");
}

TEST(ConvertQueries, HistogramsAreKeyedByClassName) {
  ClassHistogram h;
  h.voxels = {5, 0, 9};
  v1::QueryObjectsResponse out;
  classHistogramToProto(h, threeClasses(), &out);
  ASSERT_EQ(out.histogram().size(), 3u);
  EXPECT_EQ(out.histogram().at("background"), 5u);
  EXPECT_EQ(out.histogram().at("mug"), 0u);
  EXPECT_EQ(out.histogram().at("bowl"), 9u);
}

v1::BackProjectRequest viewRequest(int width, int height) {
  v1::BackProjectRequest r;
  auto camera = PinholeCamera::create(width, height, 10, 10, width / 2.0, height / 2.0);
  EXPECT_OK(camera.status());
  cameraToProto(*camera, r.mutable_intrinsics());
  poseToProto(Eigen::Isometry3d::Identity(), r.mutable_t_w_c());
  return r;
}

TEST(ConvertQueries, ViewRequestsWithoutDepthRenderArgmaxOnly) {
  v1::BackProjectRequest r = viewRequest(8, 6);
  auto view = viewRequestFromProto(r, {});
  ASSERT_OK(view.status());
  EXPECT_FALSE(view->depth_m.has_value());
  EXPECT_EQ(view->form, v1::LABELLING_ARGMAX);
  EXPECT_EQ(view->camera.width(), 8);
  r.set_labelling(v1::LABELLING_FLOAT);
  EXPECT_STATUS_CODE(viewRequestFromProto(r, {}).status(), StatusCode::kInvalidArgument);
  r = viewRequest(8, 6);
  r.clear_t_w_c();
  const Status s = viewRequestFromProto(r, {}).status();
  EXPECT_EQ(s.message(), "T_W_C: missing");
}

TEST(ConvertQueries, ViewRequestDepthMustMatchTheIntrinsics) {
  v1::BackProjectRequest r = viewRequest(8, 6);
  ASSERT_OK(depthToProto(cv::Mat(6, 8, CV_32FC1, cv::Scalar(1.5f)), v1::DepthImage::RAW_F32, 0,
                         r.mutable_depth()));
  r.set_labelling(v1::LABELLING_QUANTISED);
  auto view = viewRequestFromProto(r, {});
  ASSERT_OK(view.status());
  ASSERT_TRUE(view->depth_m.has_value());
  EXPECT_EQ(view->depth_m->at<float>(2, 3), 1.5f);
  EXPECT_EQ(view->form, v1::LABELLING_QUANTISED);
  ASSERT_OK(depthToProto(cv::Mat(5, 8, CV_32FC1, cv::Scalar(1.5f)), v1::DepthImage::RAW_F32, 0,
                         r.mutable_depth()));
  const Status s = viewRequestFromProto(r, {}).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "depth is 8x5 but intrinsics say 8x6");
}

TEST(ConvertQueries, RenderedViewsCarryDepthAndCoverage) {
  RenderedView view;
  view.labels = cv::Mat(2, 2, CV_16UC1, cv::Scalar(1));
  view.labels.at<std::uint16_t>(1, 1) = kIgnoreLabel;
  view.confidence = cv::Mat(2, 2, CV_32FC1, cv::Scalar(0.5f));
  view.depth_m = cv::Mat(2, 2, CV_32FC1, cv::Scalar(2.0f));
  view.pixels_covered = 3;
  v1::BackProjectResponse out;
  ASSERT_OK(renderedViewToProto(view, 3, &out));
  EXPECT_EQ(out.pixels_with_belief(), 3u);
  ASSERT_EQ(out.rendered_depth_f32().size(), 4 * sizeof(float));
  float d = 0;
  std::memcpy(&d, out.rendered_depth_f32().data() + 3 * sizeof(float), sizeof(float));
  EXPECT_EQ(d, 2.0f);
  auto l = labellingFromProto(out.labelling());
  ASSERT_OK(l.status());
  EXPECT_EQ(l->labels.at<std::uint16_t>(1, 1), kNoPrediction);
  EXPECT_EQ(l->labels.at<std::uint16_t>(0, 0), 1);
}

TEST(ConvertQueries, BackProjectionsCarryTheRequestedForm) {
  BackProjection view;
  view.labels = cv::Mat(1, 2, CV_16UC1, cv::Scalar(2));
  view.confidence = cv::Mat(1, 2, CV_32FC1, cv::Scalar(0.6f));
  view.distributions = ClassProbabilityImage::create(2, 1, 3);
  view.distributions.probabilities = {0.1f, 0.3f, 0.6f, 0.1f, 0.3f, 0.6f};
  view.distributions.setPrediction(0, 0);  // as backProject() marks the pixels it fills
  view.distributions.setPrediction(1, 0);
  view.pixels_found = 2;
  v1::BackProjectResponse argmax;
  ASSERT_OK(backProjectionToProto(view, 3, v1::LABELLING_ARGMAX, 0, &argmax));
  EXPECT_EQ(argmax.labelling().form(), v1::LABELLING_ARGMAX);
  EXPECT_EQ(argmax.pixels_with_belief(), 2u);
  v1::BackProjectResponse full;
  ASSERT_OK(backProjectionToProto(view, 3, v1::LABELLING_FLOAT, 0, &full));
  auto l = labellingFromProto(full.labelling());
  ASSERT_OK(l.status());
  EXPECT_EQ(l->probabilities, view.distributions.probabilities);
  EXPECT_EQ(l->labels.at<std::uint16_t>(0, 1), 2);
  EXPECT_STATUS_CODE(backProjectionToProto(view, 3, v1::LABELLING_FLOAT, 8, &full),
                     StatusCode::kResourceExhausted);
}

}  // namespace
}  // namespace semmap::convert
