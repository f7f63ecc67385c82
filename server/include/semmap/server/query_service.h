#pragma once

/// @file
/// Views and queries of a session's map: BackProject, QueryObjects and
/// QueryOccupancy, on
/// protobuf messages but without gRPC. Every call reads the session's
/// shared MapIndex snapshot under the shared map lock, so queries run
/// concurrently with each other and wait only for a fusion in progress.
///
/// Thread safe: every method may be called from any thread.

#include "semmap/core/status.h"
#include "semmap/server/service_context.h"
#include "semmap/v1/mapping_service.pb.h"

namespace semmap::server {

class QueryService {
 public:
  explicit QueryService(ServiceContext& context) : ctx_(context) {}

  /// Back-projects a depth image into the map, or renders the map from the
  /// pose when the request has no depth.
  Status backProject(const CallerIdentity& caller, const v1::BackProjectRequest& request,
                     v1::BackProjectResponse* out);
  Status queryObjects(const CallerIdentity& caller, const v1::QueryObjectsRequest& request,
                      v1::QueryObjectsResponse* out);
  /// A planner's point, box and ray questions (planner_query.h); reads the
  /// map itself under the shared lock (no index needed).
  Status queryOccupancy(const CallerIdentity& caller, const v1::QueryOccupancyRequest& request,
                        v1::QueryOccupancyResponse* out);

 private:
  ServiceContext& ctx_;
};

}  // namespace semmap::server
