#pragma once

/// @file
/// Map queries on the wire <-> the engine's query and view types: object
/// query options, found objects, per-point class beliefs, class histograms,
/// and the views BackProject returns (back-projected depth or a rendered
/// view). Request fields are validated (kInvalidArgument naming the field);
/// reply encoders fill only the fields they own.
///
/// Stateless free functions, thread safe, never throw.

#include <cstddef>
#include <optional>
#include <span>
#include <string_view>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"
#include "semmap/map/map_query.h"
#include "semmap/map/map_view.h"
#include "semmap/map/object_calibration.h"
#include "semmap/map/planner_query.h"
#include "semmap/v1/mapping_service.pb.h"

namespace semmap::convert {

/// by_class's thresholds over the engine defaults (unset = default),
/// checked by ObjectQueryOptions::validate. The class name is the caller's
/// to resolve against the map's class table.
Result<ObjectQueryOptions> objectQueryFromProto(const v1::ObjectsByClass& query);
/// by_class's min_confidence (unset = 0.5) and all; kInvalidArgument for a
/// min_confidence outside [0, 1].
Result<ConfidenceOptions> confidenceFromProto(const v1::ObjectsByClass& query);

void mapObjectToProto(const MapObject& object, v1::MapObject* out);

/// Both corners finite and max >= min on every axis.
Result<Eigen::AlignedBox3d> boxFromProto(const v1::Box3& box, std::string_view field);

/// class_at_point's answer: `known` and the beliefs, best first (ties keep
/// class order). `distribution` has one value per class of `classes`.
void classBeliefsToProto(std::span<const float> distribution, const ClassTable& classes,
                         v1::QueryObjectsResponse* out);
/// histogram's answer: voxels per class name (histogram) and per class in
/// class-index order (class_counts).
void classHistogramToProto(const ClassHistogram& histogram, const ClassTable& classes,
                           v1::QueryObjectsResponse* out);

// --- QueryOccupancy (planner_query.h) --------------------------------------

/// `classes` names the label of a voxel with class observations.
void pointStateToProto(const PointState& state, const ClassTable& classes,
                       v1::PointStateAnswer* out);
void boxCellCountsToProto(const BoxCellCounts& counts, v1::BoxCountAnswer* out);

/// A ray query in engine terms; origin and direction finite (the direction's
/// length and the range are the engine's to check: castRay, validate()).
struct RayCastRequest {
  Eigen::Vector3d origin_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction_W = Eigen::Vector3d::Zero();
  RayCastOptions options;
};
/// max_range_m 0 = the engine's default; ignore_unknown → !unknown_stops.
Result<RayCastRequest> rayCastFromProto(const v1::RayCastQuery& query);
void rayCastResultToProto(const RayCastResult& result, v1::RayCastAnswer* out);

/// A BackProject request in engine terms.
struct ViewRequest {
  PinholeCamera camera;
  Eigen::Isometry3d T_W_C = Eigen::Isometry3d::Identity();
  /// CV_32FC1 metres of the camera's size; none = render the map instead.
  std::optional<cv::Mat> depth_m;
  /// Never LABELLING_NONE (unset means ARGMAX); a rendered view carries
  /// ARGMAX only.
  v1::LabellingForm form = v1::LABELLING_ARGMAX;
};
/// Validates intrinsics, pose, depth (decoded with `range`, the size of the
/// intrinsics) and the labelling form.
Result<ViewRequest> viewRequestFromProto(const v1::BackProjectRequest& request,
                                         const DepthRange& range);

/// A rendered view: argmax labelling, rendered depth, covered pixels.
Status renderedViewToProto(const RenderedView& view, int num_classes, v1::BackProjectResponse* out);
/// A back-projection in `form`; distributions (when the form carries them)
/// are bounded by `max_bytes` as in labellingToProto.
Status backProjectionToProto(const BackProjection& view, int num_classes, v1::LabellingForm form,
                             std::size_t max_bytes, v1::BackProjectResponse* out);

}  // namespace semmap::convert
