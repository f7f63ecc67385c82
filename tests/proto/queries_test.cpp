#include "convert/queries.h"

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "convert/frames.h"
#include "convert/geometry.h"
#include "convert/labellings.h"
#include "convert/maps.h"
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
  EXPECT_FALSE(wire.has_confidence()) << "no calibration, no confidence";
  o.confidence = 0.25f;
  o.views = 17;
  o.view_spread_deg = 30.0f;
  o.last_seen_sequence = 42;
  o.last_seen_time_s = 1.5;
  mapObjectToProto(o, &wire);
  ASSERT_TRUE(wire.has_confidence());
  EXPECT_EQ(wire.confidence(), 0.25f);
  EXPECT_EQ(wire.views(), 17u);
  EXPECT_EQ(wire.view_spread_deg(), 30.0f);
  EXPECT_EQ(wire.last_seen_sequence(), 42u);
  EXPECT_EQ(wire.last_seen_time_s(), 1.5);
}

TEST(ConvertQueries, ConfidenceAndSplitOptions) {
  v1::ObjectsByClass q;
  auto c = confidenceFromProto(q);
  ASSERT_OK(c.status());
  EXPECT_EQ(c->min_confidence, ConfidenceOptions::kDefaultMinConfidence);
  EXPECT_FALSE(c->all);
  q.set_min_confidence(0.8);
  q.set_all(true);
  q.set_split_valley(2.0f);
  q.set_split_extent_m(0.3);
  c = confidenceFromProto(q);
  ASSERT_OK(c.status());
  EXPECT_EQ(c->min_confidence, 0.8);
  EXPECT_TRUE(c->all);
  auto o = objectQueryFromProto(q);
  ASSERT_OK(o.status());
  EXPECT_EQ(o->split_valley, 2.0f);
  EXPECT_EQ(o->split_extent_m, 0.3);
  q.set_min_confidence(1.5);
  EXPECT_EQ(confidenceFromProto(q).status().code(), StatusCode::kInvalidArgument);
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
  // And in class-index order, whatever the names sort as (issue 21).
  ASSERT_EQ(out.class_counts_size(), 3);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(out.class_counts(c).class_index(), static_cast<std::uint32_t>(c));
    EXPECT_EQ(out.class_counts(c).class_name(), threeClasses().name(static_cast<ClassId>(c)));
    EXPECT_EQ(out.class_counts(c).voxels(), h.voxels[static_cast<std::size_t>(c)]);
  }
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

TEST(ConvertQueries, OccupancyAnswersCarryStatesModesAndNames) {
  EXPECT_EQ(freeSpaceModeToProto(FreeSpaceMode::kOff), v1::FREE_SPACE_OFF);
  EXPECT_EQ(freeSpaceModeToProto(FreeSpaceMode::kClearSeenSurface),
            v1::FREE_SPACE_CLEAR_SEEN_SURFACE);
  EXPECT_EQ(freeSpaceModeToProto(FreeSpaceMode::kFullRayCast), v1::FREE_SPACE_FULL_RAY_CAST);

  PointState occupied;
  occupied.state = CellState::kOccupied;
  occupied.occupancy_probability = 0.9f;
  occupied.center_W = Eigen::Vector3d(0.01, 0.03, 0.05);
  occupied.size_m = 0.02;
  occupied.has_observations = true;
  occupied.label = 2;
  occupied.label_probability = 0.75f;
  v1::PointStateAnswer a;
  pointStateToProto(occupied, threeClasses(), &a);
  EXPECT_EQ(a.state(), v1::CELL_OCCUPIED);
  EXPECT_FLOAT_EQ(static_cast<float>(a.occupancy_probability()), 0.9f);
  EXPECT_EQ(a.center_w().z(), 0.05);
  EXPECT_TRUE(a.has_class());
  EXPECT_EQ(a.class_name(), "bowl");
  EXPECT_EQ(a.class_index(), 2u);

  PointState free_cell;
  free_cell.state = CellState::kFree;
  v1::PointStateAnswer f;
  pointStateToProto(free_cell, threeClasses(), &f);
  EXPECT_EQ(f.state(), v1::CELL_FREE);
  EXPECT_FALSE(f.has_class());
  EXPECT_TRUE(f.class_name().empty());

  BoxCellCounts counts;
  counts.total = 10;
  counts.occupied = 1;
  counts.free = 2;
  counts.unknown = 7;
  v1::BoxCountAnswer b;
  boxCellCountsToProto(counts, &b);
  EXPECT_EQ(b.total(), 10u);
  EXPECT_EQ(b.unknown(), 7u);

  RayCastResult hit;
  hit.outcome = RayOutcome::kLeftMap;
  hit.distance_m = 3.5;
  hit.cells_traversed = 12;
  v1::RayCastAnswer r;
  rayCastResultToProto(hit, &r);
  EXPECT_EQ(r.outcome(), v1::RAY_LEFT_MAP);
  EXPECT_EQ(r.distance_m(), 3.5);
  EXPECT_EQ(r.cells_traversed(), 12u);
}

TEST(ConvertQueries, RayQueriesTakeDefaultsAndRefuseBadValues) {
  v1::RayCastQuery q;
  vecToProto(Eigen::Vector3d(1, 2, 3), q.mutable_origin_w());
  vecToProto(Eigen::Vector3d(0, 0, -1), q.mutable_direction_w());
  auto r = rayCastFromProto(q);
  ASSERT_OK(r.status());
  EXPECT_EQ(r->options.max_range_m, RayCastOptions::kDefaultMaxRangeM);
  EXPECT_TRUE(r->options.unknown_stops);
  EXPECT_EQ(r->origin_W, Eigen::Vector3d(1, 2, 3));
  q.set_ignore_unknown(true);
  q.set_max_range_m(2.5);
  r = rayCastFromProto(q);
  ASSERT_OK(r.status());
  EXPECT_FALSE(r->options.unknown_stops);
  EXPECT_EQ(r->options.max_range_m, 2.5);
  q.set_max_range_m(5000.0);
  EXPECT_STATUS_CODE(rayCastFromProto(q).status(), StatusCode::kInvalidArgument);
  q.set_max_range_m(1.0);
  q.mutable_origin_w()->set_x(std::nan(""));
  EXPECT_STATUS_CODE(rayCastFromProto(q).status(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap::convert
