#pragma once

/// @file
/// Models, sessions and map files: ListModels, ReloadModels, CreateSession,
/// GetSession, ListSessions, CloseSession, ExportMap, ImportMap and SaveMap,
/// on protobuf messages but without gRPC. Requests are converted and
/// validated by proto/convert/; every failure is a Status with a message
/// that names the field.
///
/// Thread safe: every method may be called from any thread.

#include <string>

#include "semmap/core/result.h"
#include "semmap/server/service_context.h"
#include "semmap/v1/mapping_service.pb.h"

namespace semmap::server {

class SessionService {
 public:
  explicit SessionService(ServiceContext& context) : ctx_(context) {}

  // ---- models
  Status listModels(v1::ListModelsResponse* out) const;
  /// Admin only (kPermissionDenied otherwise).
  Status reloadModels(const CallerIdentity& caller, v1::ReloadModelsResponse* out);

  // ---- sessions
  // Sessions belong to the caller's tenant; another tenant's session is
  // kNotFound exactly like an unused id (an admin sees every tenant's).
  Status createSession(const CallerIdentity& caller, const v1::CreateSessionRequest& request,
                       v1::SessionInfo* out);
  Status getSession(const CallerIdentity& caller, const std::string& id, v1::SessionInfo* out);
  /// The caller's sessions (an admin: all).
  Status listSessions(const CallerIdentity& caller, v1::ListSessionsResponse* out);
  Status closeSession(const CallerIdentity& caller, const std::string& id,
                      v1::CloseSessionResponse* out);

  // ---- map files
  /// The whole file in `format` (see ExportMapRequest; empty = smap); the
  /// gRPC layer chunks it.
  Result<std::string> exportMap(const CallerIdentity& caller, const std::string& session_id,
                                const std::string& format);
  /// Creates a session from a "smap" file's bytes; `model_name` may be
  /// empty (the session then answers queries but rejects frames). `floor`
  /// as in CreateSession.
  Status importMap(const CallerIdentity& caller, const std::string& session_id,
                   const std::string& model_name, const v1::FloorSpec& floor,
                   const std::string& bytes, v1::SessionInfo* out);
  /// Writes the session's smap file into the map directory with
  /// writeFileAtomic (a reader never sees half a file, a crash leaves the
  /// old one). With tokens the file goes into the tenant's own folder
  /// `<map-dir>/<tenant>/`, so no tenant overwrites another's file.
  Status saveMap(const CallerIdentity& caller, const v1::SaveMapRequest& request,
                 v1::SaveMapResponse* out);

 private:
  /// kAlreadyExists when `id` belongs to an unloaded persisted session.
  Status checkIdFree(const CallerIdentity& caller, const std::string& id) const;
  /// With --data-dir, the new session's first snapshot; on failure the
  /// session is removed again and the error returned.
  Status persistNew(Session& session);

  ServiceContext& ctx_;
};

}  // namespace semmap::server
