#include "mapping_service.h"

#include <spdlog/spdlog.h>

#include "convert/status.h"
#include "export_map_reactor.h"
#include "frame_stream_reactor.h"
#include "import_map_reactor.h"
#include "label_batch_reactor.h"
#include "semmap/core/timer.h"
#include "semmap/server/grpc_status.h"

namespace semmap::server {

// ------------------------------------------------------------ bookkeeping

void MappingServiceImpl::recordCall(const char* method, const std::string& session_id,
                                    const grpc::Status& status, double latency_ms) {
  const StatusCode code = convert::fromGrpcCode(status.error_code());
  core_.metrics().recordRpc(method, code, latency_ms);
  if (status.ok()) return;
  // Log each failure once, here at the boundary: client mistakes at warn,
  // our own faults at error.
  const bool ours = code == StatusCode::kInternal || code == StatusCode::kUnknown ||
                    code == StatusCode::kDataLoss;
  if (ours) {
    spdlog::error("[{}{}{}] {}: {}", method, session_id.empty() ? "" : " session=", session_id,
                  toString(code), status.error_message());
  } else {
    spdlog::warn("[{}{}{}] {}: {}", method, session_id.empty() ? "" : " session=", session_id,
                 toString(code), status.error_message());
  }
}

void MappingServiceImpl::registerStream(StoppableReactor* r) {
  bool stop_now = false;
  {
    std::lock_guard<std::mutex> lock(streams_mutex_);
    streams_.insert(r);
    stop_now = streams_stopped_;
  }
  if (stop_now) r->requestStop();
}

void MappingServiceImpl::unregisterStream(StoppableReactor* r) {
  std::lock_guard<std::mutex> lock(streams_mutex_);
  streams_.erase(r);
}

void MappingServiceImpl::stopStreams() {
  // requestStop never deletes the reactor synchronously under this lock:
  // OnDone (which unregisters) needs the lock first.
  std::lock_guard<std::mutex> lock(streams_mutex_);
  streams_stopped_ = true;
  for (StoppableReactor* r : streams_) r->requestStop();
}

std::string MappingServiceImpl::sessionKey(const grpc::CallbackServerContext* ctx) {
  const auto& metadata = ctx->client_metadata();
  const auto it = metadata.find(kSessionKeyHeader);
  if (it == metadata.end()) return std::string();
  return std::string(it->second.data(), it->second.size());
}

Status MappingServiceImpl::checkSessionKey(const grpc::CallbackServerContext* ctx,
                                           const std::string& session_id) {
  // A proxy routed this call by the key; a body naming another session would
  // reach a replica that the session's other calls never reach.
  const std::string key = sessionKey(ctx);
  if (key.empty() || session_id.empty() || key == session_id) return okStatus();
  return invalidArgumentError(std::string(kSessionKeyHeader) + " '" + key +
                              "' differs from session_id '" + session_id +
                              "' (the proxy routes by the header)");
}

Result<CallerIdentity> MappingServiceImpl::authenticate(const grpc::CallbackServerContext* ctx) {
  const auto& metadata = ctx->client_metadata();
  const auto it = metadata.find("authorization");
  std::string_view header;
  if (it != metadata.end()) header = std::string_view(it->second.data(), it->second.size());
  SEMMAP_ASSIGN_OR_RETURN(CallerIdentity caller, core_.context().auth->authenticate(
                                                     it == metadata.end() ? nullptr : &header));
  SEMMAP_RETURN_IF_ERROR(core_.context().tenant_limits.admitRequest(caller.tenant));
  return caller;
}

template <typename F>
grpc::ServerUnaryReactor* MappingServiceImpl::unary(grpc::CallbackServerContext* ctx,
                                                    const char* method,
                                                    const std::string& session_id, F&& body) {
  const Stopwatch timer;
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  // Authenticated before anything else: a call without a valid token learns
  // nothing, not even whether its request was well formed.
  const grpc::Status status = runGuarded(method, session_id, [&]() -> grpc::Status {
    Result<CallerIdentity> caller = authenticate(ctx);
    if (!caller.isOk()) return convert::toGrpcStatus(caller.status());
    const Status key = checkSessionKey(ctx, session_id);
    if (!key.isOk()) return convert::toGrpcStatus(key);
    return convert::toGrpcStatus(body(*caller));
  });
  recordCall(method, session_id, status, timer.elapsedMs());
  reactor->Finish(status);
  return reactor;
}

// ------------------------------------------------------------------ unary

grpc::ServerUnaryReactor* MappingServiceImpl::ListModels(grpc::CallbackServerContext* ctx,
                                                         const v1::ListModelsRequest*,
                                                         v1::ListModelsResponse* response) {
  return unary(ctx, "ListModels", "",
               [&](const CallerIdentity&) { return core_.sessionService().listModels(response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::ReloadModels(grpc::CallbackServerContext* ctx,
                                                           const v1::ReloadModelsRequest*,
                                                           v1::ReloadModelsResponse* response) {
  return unary(ctx, "ReloadModels", "", [&](const CallerIdentity& c) {
    return core_.sessionService().reloadModels(c, response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::CreateSession(grpc::CallbackServerContext* ctx,
                                                            const v1::CreateSessionRequest* request,
                                                            v1::SessionInfo* response) {
  // Without a session_id the routing key names the new session, so that the
  // creation and every later call hash to the same replica.
  const std::string key = sessionKey(ctx);
  if (request->session_id().empty() && !key.empty()) {
    v1::CreateSessionRequest keyed = *request;
    keyed.set_session_id(key);
    return unary(ctx, "CreateSession", keyed.session_id(), [&](const CallerIdentity& c) {
      return core_.sessionService().createSession(c, keyed, response);
    });
  }
  return unary(ctx, "CreateSession", request->session_id(), [&](const CallerIdentity& c) {
    return core_.sessionService().createSession(c, *request, response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::GetSession(grpc::CallbackServerContext* ctx,
                                                         const v1::GetSessionRequest* request,
                                                         v1::SessionInfo* response) {
  return unary(ctx, "GetSession", request->session_id(), [&](const CallerIdentity& c) {
    return core_.sessionService().getSession(c, request->session_id(), response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::ListSessions(grpc::CallbackServerContext* ctx,
                                                           const v1::ListSessionsRequest*,
                                                           v1::ListSessionsResponse* response) {
  return unary(ctx, "ListSessions", "", [&](const CallerIdentity& c) {
    return core_.sessionService().listSessions(c, response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::CloseSession(grpc::CallbackServerContext* ctx,
                                                           const v1::CloseSessionRequest* request,
                                                           v1::CloseSessionResponse* response) {
  return unary(ctx, "CloseSession", request->session_id(), [&](const CallerIdentity& c) {
    return core_.sessionService().closeSession(c, request->session_id(), response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::BackProject(grpc::CallbackServerContext* ctx,
                                                          const v1::BackProjectRequest* request,
                                                          v1::BackProjectResponse* response) {
  return unary(ctx, "BackProject", request->session_id(), [&](const CallerIdentity& c) {
    return core_.queryService().backProject(c, *request, response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::QueryObjects(grpc::CallbackServerContext* ctx,
                                                           const v1::QueryObjectsRequest* request,
                                                           v1::QueryObjectsResponse* response) {
  return unary(ctx, "QueryObjects", request->session_id(), [&](const CallerIdentity& c) {
    return core_.queryService().queryObjects(c, *request, response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::QueryOccupancy(
    grpc::CallbackServerContext* ctx, const v1::QueryOccupancyRequest* request,
    v1::QueryOccupancyResponse* response) {
  return unary(ctx, "QueryOccupancy", request->session_id(), [&](const CallerIdentity& c) {
    return core_.queryService().queryOccupancy(c, *request, response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::SaveMap(grpc::CallbackServerContext* ctx,
                                                      const v1::SaveMapRequest* request,
                                                      v1::SaveMapResponse* response) {
  return unary(ctx, "SaveMap", request->session_id(), [&](const CallerIdentity& c) {
    return core_.sessionService().saveMap(c, *request, response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::GetStats(grpc::CallbackServerContext* ctx,
                                                       const v1::GetStatsRequest*,
                                                       v1::Stats* response) {
  return unary(ctx, "GetStats", "",
               [&](const CallerIdentity& c) { return core_.getStats(c, response); });
}

namespace {

// Finishes at once: with INTERNAL when constructing a reactor threw
// (instead of gRPC's UNIMPLEMENTED), or with the refusal of a call that
// was not admitted (token, rate, stream limits).
template <typename Base>
class FailedReactor final : public Base {
 public:
  explicit FailedReactor(grpc::Status status = grpc::Status(grpc::StatusCode::INTERNAL,
                                                            std::string(kInternalErrorMessage))) {
    this->Finish(std::move(status));
  }
  void OnDone() override { delete this; }
};

}  // namespace

// Builds a streaming reactor behind the firewall, for an authenticated
// caller holding one of its tenant's stream places.
template <typename Reactor, typename Make>
Reactor* MappingServiceImpl::guardedReactor(grpc::CallbackServerContext* ctx, const char* method,
                                            const std::string& session_id, Make&& make) {
  const Stopwatch timer;
  Reactor* reactor = nullptr;
  grpc::Status refused;
  const bool ran = runGuardedVoid(method, session_id, [&] {
    Result<CallerIdentity> caller = authenticate(ctx);
    Result<std::unique_ptr<TenantLimits::StreamSlot>> slot =
        caller.isOk() ? core_.context().tenant_limits.openStream(caller->tenant)
                      : Result<std::unique_ptr<TenantLimits::StreamSlot>>(caller.status());
    if (!slot.isOk()) {
      refused = convert::toGrpcStatus(slot.status());
      return;
    }
    reactor = make(*caller, std::move(slot).value());
  });
  if (ran && reactor != nullptr) return reactor;
  if (ran) {
    recordCall(method, session_id, refused, timer.elapsedMs());
    return new FailedReactor<Reactor>(refused);
  }
  return new FailedReactor<Reactor>();
}

grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>* MappingServiceImpl::StreamFrames(
    grpc::CallbackServerContext* ctx) {
  return guardedReactor<grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>>(
      ctx, "StreamFrames", "", [&](const CallerIdentity& c, StreamSlotPtr slot) {
        return newFrameStreamReactor(*this, c, std::move(slot), sessionKey(ctx));
      });
}

grpc::ServerWriteReactor<v1::LabelResult>* MappingServiceImpl::LabelBatch(
    grpc::CallbackServerContext* ctx, const v1::LabelBatchRequest* request) {
  return guardedReactor<grpc::ServerWriteReactor<v1::LabelResult>>(
      ctx, "LabelBatch", "", [&](const CallerIdentity&, StreamSlotPtr slot) {
        return newLabelBatchReactor(*this, *request, std::move(slot));
      });
}

grpc::ServerWriteReactor<v1::MapChunk>* MappingServiceImpl::ExportMap(
    grpc::CallbackServerContext* ctx, const v1::ExportMapRequest* request) {
  return guardedReactor<grpc::ServerWriteReactor<v1::MapChunk>>(
      ctx, "ExportMap", request->session_id(), [&](const CallerIdentity& c, StreamSlotPtr slot) {
        return newExportMapReactor(*this, c, *request, std::move(slot));
      });
}

grpc::ServerReadReactor<v1::ImportMapChunk>* MappingServiceImpl::ImportMap(
    grpc::CallbackServerContext* ctx, v1::SessionInfo* response) {
  return guardedReactor<grpc::ServerReadReactor<v1::ImportMapChunk>>(
      ctx, "ImportMap", "", [&](const CallerIdentity& c, StreamSlotPtr slot) {
        return newImportMapReactor(*this, c, response, std::move(slot), sessionKey(ctx));
      });
}

}  // namespace semmap::server
