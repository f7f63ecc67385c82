#include "convert/queries.h"

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <string>
#include <vector>

#include "convert/frames.h"
#include "convert/geometry.h"
#include "convert/internal.h"
#include "convert/labellings.h"
#include "convert/maps.h"

namespace semmap::convert {

using internal::sizeText;

Result<ObjectQueryOptions> objectQueryFromProto(const v1::ObjectsByClass& q) {
  ObjectQueryOptions options;
  if (q.min_voxels() > 0)
    options.min_voxels = static_cast<int>(std::min<std::uint32_t>(q.min_voxels(), 1u << 30));
  options.max_objects = q.max_results();
  if (q.min_belief() != 0.0f) {
    if (!(q.min_belief() > 0.0f && q.min_belief() <= 1.0f)) {
      return invalidArgumentError("by_class.min_belief " + std::to_string(q.min_belief()) +
                                  " is not in (0, 1]");
    }
    options.min_belief = q.min_belief();
  }
  if (q.has_min_margin()) options.min_margin = q.min_margin();
  if (q.has_core_belief()) options.core_belief = q.core_belief();
  if (q.has_halo_voxels())
    options.halo_voxels = static_cast<int>(std::min<std::uint32_t>(q.halo_voxels(), 1u << 20));
  if (q.has_min_extent_m()) options.min_extent_m = q.min_extent_m();
  if (q.has_max_extent_m()) options.max_extent_m = q.max_extent_m();
  if (q.has_min_thickness_m()) options.min_thickness_m = q.min_thickness_m();
  if (q.has_split_valley()) options.split_valley = q.split_valley();
  if (q.has_split_extent_m()) options.split_extent_m = q.split_extent_m();
  if (const Status s = options.validate(); !s.isOk())
    return invalidArgumentError("by_class: " + s.message());
  return options;
}

void mapObjectToProto(const MapObject& o, v1::MapObject* out) {
  out->set_class_index(o.class_id);
  out->set_class_name(o.class_name);
  vecToProto(o.centroid_W, out->mutable_centroid_w());
  vecToProto(o.box_W.min(), out->mutable_box_w()->mutable_min());
  vecToProto(o.box_W.max(), out->mutable_box_w()->mutable_max());
  out->set_voxel_count(o.voxel_count);
  out->set_mean_belief(o.mean_belief);
  if (o.confidence) out->set_confidence(*o.confidence);
  out->set_mean_margin(o.mean_margin);
  out->set_views(o.views);
  out->set_view_spread_deg(o.view_spread_deg);
  out->set_mean_range_m(o.mean_range_m);
  out->set_last_seen_sequence(o.last_seen_sequence);
  out->set_last_seen_time_s(o.last_seen_time_s);
}

Result<ConfidenceOptions> confidenceFromProto(const v1::ObjectsByClass& q) {
  ConfidenceOptions options;
  if (q.has_min_confidence()) options.min_confidence = q.min_confidence();
  options.all = q.all();
  if (const Status s = options.validate(); !s.isOk())
    return invalidArgumentError("by_class: " + s.message());
  return options;
}

Result<Eigen::AlignedBox3d> boxFromProto(const v1::Box3& box, std::string_view field) {
  const std::string f(field);
  SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d lo, finiteVecFromProto(box.min(), f + ".min"));
  SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d hi, finiteVecFromProto(box.max(), f + ".max"));
  if ((hi.array() < lo.array()).any()) return invalidArgumentError(f + ": max is below min");
  return Eigen::AlignedBox3d(lo, hi);
}

void classBeliefsToProto(std::span<const float> distribution, const ClassTable& classes,
                         v1::QueryObjectsResponse* out) {
  out->set_known(true);
  std::vector<int> order(distribution.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return distribution[a] > distribution[b]; });
  for (int c : order) {
    auto* b = out->add_beliefs();
    b->set_class_index(static_cast<std::uint32_t>(c));
    b->set_class_name(classes.name(static_cast<ClassId>(c)));
    b->set_belief(distribution[static_cast<std::size_t>(c)]);
  }
}

void classHistogramToProto(const ClassHistogram& h, const ClassTable& classes,
                           v1::QueryObjectsResponse* out) {
  for (std::size_t c = 0; c < h.voxels.size(); ++c) {
    const std::string& name = classes.name(static_cast<ClassId>(c));
    (*out->mutable_histogram())[name] = h.voxels[c];
    v1::ClassCount* count = out->add_class_counts();
    count->set_class_index(static_cast<std::uint32_t>(c));
    count->set_class_name(name);
    count->set_voxels(h.voxels[c]);
  }
}

Result<ViewRequest> viewRequestFromProto(const v1::BackProjectRequest& request,
                                         const DepthRange& range) {
  ViewRequest view;
  SEMMAP_ASSIGN_OR_RETURN(view.camera, cameraFromProto(request.intrinsics(), "intrinsics"));
  if (!request.has_t_w_c()) return invalidArgumentError("T_W_C: missing");
  SEMMAP_ASSIGN_OR_RETURN(view.T_W_C, poseFromProto(request.t_w_c(), "T_W_C"));
  view.form = formOrArgmax(request.labelling());
  if (!request.has_depth()) {
    if (view.form != v1::LABELLING_ARGMAX) {
      return invalidArgumentError(
          "labelling: a rendered view (no depth) carries argmax and confidence only");
    }
    return view;
  }
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat depth_m, depthFromProto(request.depth(), range, "depth"));
  if (depth_m.cols != view.camera.width() || depth_m.rows != view.camera.height()) {
    return invalidArgumentError("depth is " + std::to_string(depth_m.cols) + "x" +
                                std::to_string(depth_m.rows) + " but intrinsics say " +
                                sizeText(view.camera.width(), view.camera.height()));
  }
  view.depth_m = std::move(depth_m);
  return view;
}

Status renderedViewToProto(const RenderedView& view, int num_classes,
                           v1::BackProjectResponse* out) {
  SEMMAP_RETURN_IF_ERROR(
      argmaxLabellingToProto(view.labels, view.confidence, num_classes, out->mutable_labelling()));
  const cv::Mat depth = view.depth_m.isContinuous() ? view.depth_m : view.depth_m.clone();
  out->set_rendered_depth_f32(reinterpret_cast<const char*>(depth.data),
                              depth.total() * sizeof(float));
  out->set_pixels_with_belief(view.pixels_covered);
  return okStatus();
}

Status backProjectionToProto(const BackProjection& view, int num_classes, v1::LabellingForm form,
                             std::size_t max_bytes, v1::BackProjectResponse* out) {
  if (form != v1::LABELLING_ARGMAX) {
    SEMMAP_RETURN_IF_ERROR(
        labellingToProto(view.distributions, form, max_bytes, out->mutable_labelling()));
  } else {
    SEMMAP_RETURN_IF_ERROR(argmaxLabellingToProto(view.labels, view.confidence, num_classes,
                                                  out->mutable_labelling()));
  }
  out->set_pixels_with_belief(view.pixels_found);
  return okStatus();
}

void pointStateToProto(const PointState& state, const ClassTable& classes,
                       v1::PointStateAnswer* out) {
  switch (state.state) {
    case CellState::kUnknown:
      out->set_state(v1::CELL_UNKNOWN);
      break;
    case CellState::kFree:
      out->set_state(v1::CELL_FREE);
      break;
    case CellState::kOccupied:
      out->set_state(v1::CELL_OCCUPIED);
      break;
  }
  out->set_occupancy_probability(state.occupancy_probability);
  vecToProto(state.center_W, out->mutable_center_w());
  out->set_size_m(state.size_m);
  const bool has_class = state.has_observations && state.label >= 0 && state.label < classes.size();
  out->set_has_class(has_class);
  if (has_class) {
    out->set_class_index(static_cast<std::uint32_t>(state.label));
    out->set_class_name(classes.name(static_cast<ClassId>(state.label)));
    out->set_class_belief(state.label_probability);
  }
}

void boxCellCountsToProto(const BoxCellCounts& counts, v1::BoxCountAnswer* out) {
  out->set_total(counts.total);
  out->set_occupied(counts.occupied);
  out->set_free(counts.free);
  out->set_unknown(counts.unknown);
  out->set_cell_volume_m3(counts.cell_volume_m3);
}

Result<RayCastRequest> rayCastFromProto(const v1::RayCastQuery& query) {
  RayCastRequest r;
  SEMMAP_ASSIGN_OR_RETURN(r.origin_W, finiteVecFromProto(query.origin_w(), "ray.origin_W"));
  SEMMAP_ASSIGN_OR_RETURN(r.direction_W,
                          finiteVecFromProto(query.direction_w(), "ray.direction_W"));
  if (query.max_range_m() != 0.0) r.options.max_range_m = query.max_range_m();
  r.options.unknown_stops = !query.ignore_unknown();
  const Status s = r.options.validate();
  if (!s.isOk()) return s.withContext("ray");
  return r;
}

void rayCastResultToProto(const RayCastResult& result, v1::RayCastAnswer* out) {
  switch (result.outcome) {
    case RayOutcome::kOccupied:
      out->set_outcome(v1::RAY_OCCUPIED);
      break;
    case RayOutcome::kUnknown:
      out->set_outcome(v1::RAY_UNKNOWN);
      break;
    case RayOutcome::kMaxRange:
      out->set_outcome(v1::RAY_MAX_RANGE);
      break;
    case RayOutcome::kLeftMap:
      out->set_outcome(v1::RAY_LEFT_MAP);
      break;
  }
  out->set_distance_m(result.distance_m);
  vecToProto(result.end_W, out->mutable_end_w());
  vecToProto(result.cell_center_W, out->mutable_cell_center_w());
  out->set_occupancy_probability(result.occupancy_probability);
  out->set_cells_traversed(result.cells_traversed);
}

}  // namespace semmap::convert
