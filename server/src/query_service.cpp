#include "semmap/server/query_service.h"

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "convert/geometry.h"
#include "convert/labellings.h"
#include "convert/maps.h"
#include "convert/queries.h"
#include "semmap/core/timer.h"
#include "semmap/map/map_query.h"
#include "semmap/map/map_view.h"
#include "semmap/map/planner_query.h"

namespace semmap::server {
namespace {

// The closest object of the named class, or of any non-background class.
Status answerNearest(const Session& session, const v1::NearestObject& q,
                     v1::QueryObjectsResponse* out) {
  SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d p_W,
                          convert::finiteVecFromProto(q.point_w(), "nearest.point_W"));
  return session.withIndex([&](const MapIndex& index) -> Status {
    const ClassTable& classes = index.map().classTable();
    std::vector<ClassId> candidates;
    if (q.class_name().empty()) {
      for (int c = 1; c < classes.size(); ++c) candidates.push_back(static_cast<ClassId>(c));
    } else {
      SEMMAP_ASSIGN_OR_RETURN(const ClassId c, classes.require(q.class_name(), "nearest"));
      candidates.push_back(c);
    }
    std::optional<MapObject> best;
    double best_distance = 0.0;
    for (const ClassId c : candidates) {
      double distance = 0.0;
      Result<MapObject> o = nearestObject(index, c, p_W, {}, &distance);
      if (!o.isOk()) {
        if (o.status().code() == StatusCode::kNotFound) continue;
        return o.status();
      }
      if (!best || distance < best_distance) {
        best = std::move(o).value();
        best_distance = distance;
      }
    }
    if (best) {
      v1::MapObject* m = out->add_objects();
      convert::mapObjectToProto(*best, m);
      m->set_distance_m(best_distance);
    }
    return okStatus();
  });
}

}  // namespace

Status QueryService::backProject(const CallerIdentity& caller,
                                 const v1::BackProjectRequest& request,
                                 v1::BackProjectResponse* out) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session,
                          ctx_.findSession(caller, request.session_id()));
  Stopwatch total;
  SEMMAP_ASSIGN_OR_RETURN(const convert::ViewRequest view,
                          convert::viewRequestFromProto(request, ctx_.depthRange()));
  const int threads = std::max(1, ctx_.pool.threads() / 2);
  // Refuse a reply that cannot fit before rendering it: the cost of a view
  // grows with the pixels the client asks for, not with the map.
  const auto w = static_cast<std::uint64_t>(view.camera.width());
  const auto h = static_cast<std::uint64_t>(view.camera.height());
  const std::uint64_t reply_bytes =
      convert::labellingPayloadBytes(
          w, h, session->readMap([](const SemanticMap& map) { return map.numClasses(); }),
          view.form) +
      (view.depth_m ? 0u : w * h * sizeof(float));
  if (reply_bytes > ctx_.labellingByteBudget()) {
    return resourceExhaustedError(
        "BackProject: a " + std::to_string(w) + "x" + std::to_string(h) + " view needs " +
        std::to_string(reply_bytes) + " reply bytes, more than the message limit allows (" +
        std::to_string(ctx_.labellingByteBudget()) + ", max-message-mb); ask for a smaller view" +
        (view.form == v1::LABELLING_ARGMAX ? "" : " or LABELLING_ARGMAX"));
  }
  if (!view.depth_m) {
    // No depth: render the map (z-buffered voxels) from the pose.
    ViewRenderOptions options;
    options.threads = threads;
    return session->withIndex([&](const MapIndex& index) -> Status {
      SEMMAP_ASSIGN_OR_RETURN(const RenderedView rendered,
                              renderView(index, view.camera, view.T_W_C, options));
      SEMMAP_RETURN_IF_ERROR(convert::renderedViewToProto(rendered, index.numClasses(), out));
      out->mutable_timings()->set_total_ms(total.elapsedMs());
      return okStatus();
    });
  }
  BackProjectionOptions options;
  options.threads = threads;
  options.with_distributions = view.form != v1::LABELLING_ARGMAX;
  return session->withIndex([&](const MapIndex& index) -> Status {
    SEMMAP_ASSIGN_OR_RETURN(
        const BackProjection projected,
        semmap::backProject(index, view.camera, view.T_W_C, *view.depth_m, options));
    SEMMAP_RETURN_IF_ERROR(convert::backProjectionToProto(projected, index.numClasses(), view.form,
                                                          ctx_.labellingByteBudget(), out));
    out->mutable_timings()->set_total_ms(total.elapsedMs());
    return okStatus();
  });
}

Status QueryService::queryObjects(const CallerIdentity& caller,
                                  const v1::QueryObjectsRequest& request,
                                  v1::QueryObjectsResponse* out) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session,
                          ctx_.findSession(caller, request.session_id()));
  switch (request.query_case()) {
    case v1::QueryObjectsRequest::kByClass: {
      const auto& q = request.by_class();
      SEMMAP_ASSIGN_OR_RETURN(ObjectQueryOptions options, convert::objectQueryFromProto(q));
      SEMMAP_ASSIGN_OR_RETURN(const ConfidenceOptions confidence, convert::confidenceFromProto(q));
      // The session model's calibration, when it has one (MODEL.calib).
      const ObjectCalibration* calibration = session->model() && session->model()->calibration
                                                 ? session->model()->calibration.get()
                                                 : nullptr;
      // max_results applies to the answer, after ranking by confidence.
      const std::size_t max_results = options.max_objects;
      if (calibration != nullptr) options.max_objects = 0;
      return session->withIndex([&](const MapIndex& index) -> Status {
        SEMMAP_ASSIGN_OR_RETURN(const ClassId c,
                                index.map().classTable().require(q.class_name(), "by_class"));
        SEMMAP_ASSIGN_OR_RETURN(std::vector<MapObject> objects, findObjects(index, c, options));
        if (calibration != nullptr && calibration->findClass(q.class_name()) >= 0) {
          SEMMAP_RETURN_IF_ERROR(rankByConfidence(calibration, confidence, &objects).status());
          out->set_calibrated(true);
        }
        if (max_results > 0 && objects.size() > max_results) objects.resize(max_results);
        for (const MapObject& o : objects) convert::mapObjectToProto(o, out->add_objects());
        return okStatus();
      });
    }
    case v1::QueryObjectsRequest::kNearest:
      return answerNearest(*session, request.nearest(), out);
    case v1::QueryObjectsRequest::kClassAtPoint: {
      SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d p_W,
                              convert::finiteVecFromProto(request.class_at_point().point_w(),
                                                          "class_at_point.point_W"));
      return session->withIndex([&](const MapIndex& index) -> Status {
        Result<std::vector<float>> d = classDistributionAt(index, p_W);
        if (!d.isOk()) {
          if (d.status().code() == StatusCode::kNotFound) return okStatus();  // known = false
          return d.status();
        }
        convert::classBeliefsToProto(*d, index.map().classTable(), out);
        return okStatus();
      });
    }
    case v1::QueryObjectsRequest::kHistogram: {
      SEMMAP_ASSIGN_OR_RETURN(
          const Eigen::AlignedBox3d box_W,
          convert::boxFromProto(request.histogram().box_w(), "histogram.box_W"));
      return session->withIndex([&](const MapIndex& index) -> Status {
        SEMMAP_ASSIGN_OR_RETURN(const ClassHistogram h, classHistogram(index, box_W));
        convert::classHistogramToProto(h, index.map().classTable(), out);
        return okStatus();
      });
    }
    case v1::QueryObjectsRequest::QUERY_NOT_SET:
      break;
  }
  return invalidArgumentError("query: none of by_class, nearest, class_at_point, histogram is set");
}

Status QueryService::queryOccupancy(const CallerIdentity& caller,
                                    const v1::QueryOccupancyRequest& request,
                                    v1::QueryOccupancyResponse* out) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session,
                          ctx_.findSession(caller, request.session_id()));
  switch (request.query_case()) {
    case v1::QueryOccupancyRequest::kPoint: {
      SEMMAP_ASSIGN_OR_RETURN(
          const Eigen::Vector3d p_W,
          convert::finiteVecFromProto(request.point().point_w(), "point.point_W"));
      return session->readMap([&](const SemanticMap& map) -> Status {
        SEMMAP_ASSIGN_OR_RETURN(const PointState state, queryPoint(map, p_W));
        out->set_free_space_mode(convert::freeSpaceModeToProto(state.free_space_mode));
        out->set_voxel_size_m(map.voxelSizeM());
        convert::pointStateToProto(state, map.classTable(), out->mutable_point());
        return okStatus();
      });
    }
    case v1::QueryOccupancyRequest::kBox: {
      SEMMAP_ASSIGN_OR_RETURN(const Eigen::AlignedBox3d box_W,
                              convert::boxFromProto(request.box().box_w(), "box.box_W"));
      return session->readMap([&](const SemanticMap& map) -> Status {
        SEMMAP_ASSIGN_OR_RETURN(const BoxCellCounts counts, countCellsInBox(map, box_W));
        out->set_free_space_mode(convert::freeSpaceModeToProto(counts.free_space_mode));
        out->set_voxel_size_m(map.voxelSizeM());
        convert::boxCellCountsToProto(counts, out->mutable_box());
        return okStatus();
      });
    }
    case v1::QueryOccupancyRequest::kRay: {
      SEMMAP_ASSIGN_OR_RETURN(const convert::RayCastRequest ray,
                              convert::rayCastFromProto(request.ray()));
      return session->readMap([&](const SemanticMap& map) -> Status {
        SEMMAP_ASSIGN_OR_RETURN(const RayCastResult hit,
                                castRay(map, ray.origin_W, ray.direction_W, ray.options));
        out->set_free_space_mode(convert::freeSpaceModeToProto(hit.free_space_mode));
        out->set_voxel_size_m(map.voxelSizeM());
        convert::rayCastResultToProto(hit, out->mutable_ray());
        return okStatus();
      });
    }
    case v1::QueryOccupancyRequest::QUERY_NOT_SET:
      break;
  }
  return invalidArgumentError("QueryOccupancy: set one of point, box or ray");
}

}  // namespace semmap::server
