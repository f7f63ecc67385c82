#include "semmap/server/session_service.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include <spdlog/spdlog.h>

#include "convert/maps.h"
#include "convert/sessions.h"
#include "semmap/core/file_system.h"
#include "semmap/map/map_file.h"
#include "semmap/map/map_file_name.h"

namespace semmap::server {
namespace {

namespace fs = std::filesystem;

Result<int> labelStrideFromProto(std::uint32_t stride) {
  if (stride > static_cast<std::uint32_t>(FastLabellerOptions::kMaxStride)) {
    return invalidArgumentError("label_stride " + std::to_string(stride) + " must be in 0..16");
  }
  return stride == 0 ? 1 : static_cast<int>(stride);
}

}  // namespace

Status SessionService::checkIdFree(const CallerIdentity& caller, const std::string& id) const {
  // Unloaded (idle) sessions keep their ids.
  if (ctx_.durability && ctx_.durability->holdsUnloaded(Session::keyOf(caller.tenant, id))) {
    return alreadyExistsError("session '" + id + "' already exists");
  }
  return okStatus();
}

Status SessionService::persistNew(Session& session) {
  if (!ctx_.durability) return okStatus();
  const Status persisted = ctx_.durability->persistNew(session);
  // A session that cannot be persisted is not announced.
  if (!persisted.isOk()) (void)ctx_.sessions.close(session.key());
  return persisted;
}

// ------------------------------------------------------------------ models

Status SessionService::listModels(v1::ListModelsResponse* out) const {
  for (const auto& m : ctx_.models.list()) convert::modelInfoToProto(*m, out->add_models());
  return okStatus();
}

Status SessionService::reloadModels(const CallerIdentity& caller, v1::ReloadModelsResponse* out) {
  if (!caller.isAdmin())
    return Status(StatusCode::kPermissionDenied, "ReloadModels needs an admin token");
  const ModelRegistry::ScanReport report = ctx_.models.rescan();
  convert::scanReportToProto(report, out);
  spdlog::info("models rescanned: {} loaded, {} skipped", report.models.size(),
               report.errors.size());
  return okStatus();
}

// ---------------------------------------------------------------- sessions

Status SessionService::createSession(const CallerIdentity& caller,
                                     const v1::CreateSessionRequest& request,
                                     v1::SessionInfo* out) {
  SEMMAP_RETURN_IF_ERROR(ctx_.checkRunning());
  SEMMAP_RETURN_IF_ERROR(ctx_.checkRestored());
  if (request.model().empty()) return invalidArgumentError("model: missing (see ListModels)");
  if (!request.session_id().empty())
    SEMMAP_RETURN_IF_ERROR(SessionManager::validateId(request.session_id()));
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<const Model> model, ctx_.models.find(request.model()));
  const ClassTable& classes = model->forest->classes();
  SEMMAP_ASSIGN_OR_RETURN(MapOptions map_options,
                          convert::mapOptionsFromProto(request.map_options(), classes.size()));
  // Built with append: GCC 12 reports a false -Wrestrict on "v" + string.
  std::string version = "v";
  version.append(std::to_string(model->version));
  SEMMAP_ASSIGN_OR_RETURN(const int stride, labelStrideFromProto(request.label_stride()));
  SEMMAP_ASSIGN_OR_RETURN(FloorOptions floor, convert::floorFromProto(request.floor(), "floor"));
  SEMMAP_ASSIGN_OR_RETURN(
      SemanticMap map,
      SemanticMap::create(map_options, classes, ModelInfo{model->name, version, stride}));
  SEMMAP_RETURN_IF_ERROR(checkIdFree(caller, request.session_id()));
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session,
                          ctx_.sessions.create(caller.tenant, request.session_id(), model,
                                               std::move(map), false, stride, std::move(floor)));
  SEMMAP_RETURN_IF_ERROR(persistNew(*session));
  ctx_.metrics.sessions_created.fetch_add(1);
  spdlog::info("[session {}] created with model {} v{}, voxel {} m", session->id(), model->name,
               model->version, map_options.voxel_size_m);
  convert::sessionInfoToProto(session->summary(), out);
  return okStatus();
}

Status SessionService::getSession(const CallerIdentity& caller, const std::string& id,
                                  v1::SessionInfo* out) {
  // Reading a session's info is not using it: polling `sessions --info`
  // must not keep an abandoned session alive (ListSessions does not either).
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> s,
                          ctx_.findSession(caller, id, SessionAccess::kPeek));
  convert::sessionInfoToProto(s->summary(), out);
  return okStatus();
}

Status SessionService::listSessions(const CallerIdentity& caller, v1::ListSessionsResponse* out) {
  for (const auto& s : ctx_.sessions.list()) {
    if (ServiceContext::maySee(caller, *s))
      convert::sessionInfoToProto(s->summary(), out->add_sessions());
  }
  return okStatus();
}

Status SessionService::closeSession(const CallerIdentity& caller, const std::string& id,
                                    v1::CloseSessionResponse* out) {
  SEMMAP_RETURN_IF_ERROR(ctx_.checkRestored());
  // Found first (an unloaded session is loaded and closed like a loaded
  // one; an admin may close another tenant's), then closed by its key.
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> found, ctx_.findSession(caller, id));
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> s, ctx_.sessions.close(found->key()));
  const SessionSummary summary = s->summary();
  convert::sessionInfoToProto(summary, out->mutable_final_info());
  // Its journal and snapshots go; a map saved with SaveMap stays in
  // --map-dir.
  if (ctx_.durability) ctx_.durability->remove(s->key());
  spdlog::info("[session {}] closed after {} frames", id, summary.frames_fused);
  return okStatus();
}

// --------------------------------------------------------------- map files

Result<std::string> SessionService::exportMap(const CallerIdentity& caller,
                                              const std::string& session_id,
                                              const std::string& format) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session, ctx_.findSession(caller, session_id));
  const std::optional<MapFileFormat> parsed =
      format.empty() ? MapFileFormat::kSmap : parseMapFileFormat(format);
  if (!parsed) {
    return invalidArgumentError("format '" + format + "' is not supported (use one of " +
                                mapFileFormatList() + ")");
  }
  std::ostringstream bytes;
  const Status written = needsIndex(*parsed) ? session->withIndex([&](const MapIndex& index) {
    return writeMapFile(index, *parsed, bytes);
  })
                                             : session->readMap([&](const SemanticMap& map) {
                                                 return writeMapFile(map, *parsed, bytes);
                                               });
  SEMMAP_RETURN_IF_ERROR(written);
  return std::move(bytes).str();
}

Status SessionService::importMap(const CallerIdentity& caller, const std::string& session_id,
                                 const std::string& model_name, const v1::FloorSpec& floor_spec,
                                 const std::string& bytes, v1::SessionInfo* out) {
  SEMMAP_RETURN_IF_ERROR(ctx_.checkRunning());
  SEMMAP_RETURN_IF_ERROR(ctx_.checkRestored());
  if (!session_id.empty()) SEMMAP_RETURN_IF_ERROR(SessionManager::validateId(session_id));
  if (bytes.empty()) return invalidArgumentError("data: the map file is empty");
  SEMMAP_ASSIGN_OR_RETURN(FloorOptions floor, convert::floorFromProto(floor_spec, "floor"));
  Result<SemanticMap> map = SemanticMap::deserialize(bytes, "imported map");
  if (!map.isOk()) {
    // A file that does not parse is the client's bad input, whatever the
    // engine calls it.
    return Status(map.status().code() == StatusCode::kDataLoss ? StatusCode::kInvalidArgument
                                                               : map.status().code(),
                  map.status().message());
  }
  std::shared_ptr<const Model> model;
  if (!model_name.empty()) {
    SEMMAP_ASSIGN_OR_RETURN(model, ctx_.models.find(model_name));
    if (!(model->forest->classes() == map->classTable())) {
      return invalidArgumentError("model '" + model_name +
                                  "' has different classes from the imported map");
    }
  }
  if (map->memoryUsageBytes() > ctx_.options.max_session_memory_bytes) {
    return resourceExhaustedError(
        "the imported map needs " + std::to_string(map->memoryUsageBytes()) +
        " bytes, over the per-session limit of " +
        std::to_string(ctx_.options.max_session_memory_bytes) + " (max-session-memory-mb)");
  }
  SEMMAP_RETURN_IF_ERROR(checkIdFree(caller, session_id));
  // The map says which stride its frames were labelled with (format ≥ 5).
  const int stride = std::clamp(map->model().label_stride, 1, FastLabellerOptions::kMaxStride);
  SEMMAP_ASSIGN_OR_RETURN(
      std::shared_ptr<Session> session,
      ctx_.sessions.create(caller.tenant, session_id, std::move(model), std::move(map).value(),
                           true, stride, std::move(floor)));
  SEMMAP_RETURN_IF_ERROR(persistNew(*session));
  ctx_.metrics.sessions_created.fetch_add(1);
  spdlog::info("[session {}] imported ({} bytes)", session->id(), bytes.size());
  convert::sessionInfoToProto(session->summary(), out);
  return okStatus();
}

Status SessionService::saveMap(const CallerIdentity& caller, const v1::SaveMapRequest& request,
                               v1::SaveMapResponse* out) {
  if (ctx_.options.map_dir.empty()) {
    return failedPreconditionError("SaveMap is disabled: the server was started without --map-dir");
  }
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session,
                          ctx_.findSession(caller, request.session_id()));
  const std::string name = request.file_name().empty()
                               ? session->id() + std::string(kMapFileExtension)
                               : request.file_name();
  SEMMAP_RETURN_IF_ERROR(validateMapFileName(name));
  // The session owner's folder (tenant names are a safe charset, see
  // validateTenant): one tenant cannot overwrite another's file.
  fs::path folder = fs::path(ctx_.options.map_dir);
  if (!session->owner().empty()) {
    folder /= session->owner();
    SEMMAP_RETURN_IF_ERROR(
        ctx_.environment.file_system->createDirectories(folder.string()).withContext("SaveMap"));
  }
  const fs::path path = folder / name;
  const std::string bytes =
      session->readMap([](const SemanticMap& map) { return map.serialize(); });
  // Atomic and synced (file and folder): after a crash the file is the old
  // one or the whole new one.
  if (const Status s = writeFileAtomic(*ctx_.environment.file_system, path.string(), bytes);
      !s.isOk()) {
    return s.withContext("SaveMap " + name);
  }
  if (ctx_.durability && session->log()) {
    session->setSavedName(name);
    // A snapshot too (it also clears a read-only state once the disk
    // accepts writes again).
    SEMMAP_RETURN_IF_ERROR(ctx_.durability->snapshotInLane(session, "SaveMap"));
  }
  out->set_path(path.string());
  out->set_bytes(bytes.size());
  spdlog::info("[session {}] map saved to {} ({} bytes)", session->id(), path.string(),
               bytes.size());
  return okStatus();
}

}  // namespace semmap::server
