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

template <typename F>
grpc::ServerUnaryReactor* MappingServiceImpl::unary(grpc::CallbackServerContext* ctx,
                                                    const char* method,
                                                    const std::string& session_id, F&& body) {
  const Stopwatch timer;
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  const grpc::Status status = runGuarded(method, session_id, std::forward<F>(body));
  recordCall(method, session_id, status, timer.elapsedMs());
  reactor->Finish(status);
  return reactor;
}

// ------------------------------------------------------------------ unary

grpc::ServerUnaryReactor* MappingServiceImpl::ListModels(grpc::CallbackServerContext* ctx,
                                                         const v1::ListModelsRequest*,
                                                         v1::ListModelsResponse* response) {
  return unary(ctx, "ListModels", "", [&] { return core_.sessionService().listModels(response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::ReloadModels(grpc::CallbackServerContext* ctx,
                                                           const v1::ReloadModelsRequest*,
                                                           v1::ReloadModelsResponse* response) {
  return unary(ctx, "ReloadModels", "",
               [&] { return core_.sessionService().reloadModels(response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::CreateSession(grpc::CallbackServerContext* ctx,
                                                            const v1::CreateSessionRequest* request,
                                                            v1::SessionInfo* response) {
  return unary(ctx, "CreateSession", request->session_id(),
               [&] { return core_.sessionService().createSession(*request, response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::GetSession(grpc::CallbackServerContext* ctx,
                                                         const v1::GetSessionRequest* request,
                                                         v1::SessionInfo* response) {
  return unary(ctx, "GetSession", request->session_id(),
               [&] { return core_.sessionService().getSession(request->session_id(), response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::ListSessions(grpc::CallbackServerContext* ctx,
                                                           const v1::ListSessionsRequest*,
                                                           v1::ListSessionsResponse* response) {
  return unary(ctx, "ListSessions", "",
               [&] { return core_.sessionService().listSessions(response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::CloseSession(grpc::CallbackServerContext* ctx,
                                                           const v1::CloseSessionRequest* request,
                                                           v1::CloseSessionResponse* response) {
  return unary(ctx, "CloseSession", request->session_id(), [&] {
    return core_.sessionService().closeSession(request->session_id(), response);
  });
}

grpc::ServerUnaryReactor* MappingServiceImpl::BackProject(grpc::CallbackServerContext* ctx,
                                                          const v1::BackProjectRequest* request,
                                                          v1::BackProjectResponse* response) {
  return unary(ctx, "BackProject", request->session_id(),
               [&] { return core_.queryService().backProject(*request, response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::QueryObjects(grpc::CallbackServerContext* ctx,
                                                           const v1::QueryObjectsRequest* request,
                                                           v1::QueryObjectsResponse* response) {
  return unary(ctx, "QueryObjects", request->session_id(),
               [&] { return core_.queryService().queryObjects(*request, response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::SaveMap(grpc::CallbackServerContext* ctx,
                                                      const v1::SaveMapRequest* request,
                                                      v1::SaveMapResponse* response) {
  return unary(ctx, "SaveMap", request->session_id(),
               [&] { return core_.sessionService().saveMap(*request, response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::GetStats(grpc::CallbackServerContext* ctx,
                                                       const v1::GetStatsRequest*,
                                                       v1::Stats* response) {
  return unary(ctx, "GetStats", "", [&] { return core_.getStats(response); });
}

namespace {

// Returned when constructing a reactor threw: finishes at once with INTERNAL
// instead of gRPC's UNIMPLEMENTED.
template <typename Base>
class FailedReactor final : public Base {
 public:
  FailedReactor() {
    this->Finish(grpc::Status(grpc::StatusCode::INTERNAL, std::string(kInternalErrorMessage)));
  }
  void OnDone() override { delete this; }
};

// Builds a streaming reactor behind the firewall.
template <typename Reactor, typename Make>
Reactor* guardedReactor(const char* method, const std::string& session_id, Make&& make) {
  Reactor* reactor = nullptr;
  if (runGuardedVoid(method, session_id, [&] { reactor = make(); })) return reactor;
  return new FailedReactor<Reactor>();
}

}  // namespace

grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>* MappingServiceImpl::StreamFrames(
    grpc::CallbackServerContext*) {
  return guardedReactor<grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>>(
      "StreamFrames", "", [&] { return newFrameStreamReactor(*this); });
}

grpc::ServerWriteReactor<v1::LabelResult>* MappingServiceImpl::LabelBatch(
    grpc::CallbackServerContext*, const v1::LabelBatchRequest* request) {
  return guardedReactor<grpc::ServerWriteReactor<v1::LabelResult>>(
      "LabelBatch", "", [&] { return newLabelBatchReactor(*this, *request); });
}

grpc::ServerWriteReactor<v1::MapChunk>* MappingServiceImpl::ExportMap(
    grpc::CallbackServerContext*, const v1::ExportMapRequest* request) {
  return guardedReactor<grpc::ServerWriteReactor<v1::MapChunk>>(
      "ExportMap", request->session_id(), [&] { return newExportMapReactor(*this, *request); });
}

grpc::ServerReadReactor<v1::ImportMapChunk>* MappingServiceImpl::ImportMap(
    grpc::CallbackServerContext*, v1::SessionInfo* response) {
  return guardedReactor<grpc::ServerReadReactor<v1::ImportMapChunk>>(
      "ImportMap", "", [&] { return newImportMapReactor(*this, response); });
}

}  // namespace semmap::server
