#pragma once

// The gRPC face of ServiceCore (internal to the server library).
//
// Every handler and every reactor callback runs behind runGuarded, and
// every call is counted in the metrics with its final code and latency.
// Streaming reactors follow the gRPC callback examples: they own their
// buffers, treat ok == false as the end, call Finish exactly once, and delete
// themselves in OnDone. They never hold their own mutex while calling into
// gRPC (StartRead/StartWrite/Finish may run reactions inline).

#include <memory>
#include <mutex>
#include <set>

#include <grpcpp/grpcpp.h>

#include "semmap/server/service_core.h"
#include "semmap/v1/mapping_service.grpc.pb.h"

namespace semmap::server {

class StoppableReactor {
 public:
  virtual ~StoppableReactor() = default;
  /// Ends the call as soon as its queued work is acknowledged (shutdown).
  virtual void requestStop() = 0;
};

using StreamSlotPtr = std::unique_ptr<TenantLimits::StreamSlot>;

/// The metadata key a proxy routes session-bound calls by (docs/operations.md,
/// "Replicas behind a proxy"): the session id, on every call that names a
/// session, including CreateSession and ImportMap.
inline constexpr const char* kSessionKeyHeader = "x-semmap-session";

class MappingServiceImpl final : public v1::MappingService::CallbackService {
 public:
  explicit MappingServiceImpl(ServiceCore& core) : core_(core) {}

  ServiceCore& core() { return core_; }

  /// Tells every open stream to finish (see Server shutdown order).
  void stopStreams();
  void registerStream(StoppableReactor* r);
  void unregisterStream(StoppableReactor* r);
  /// Who is calling: the `authorization` metadata checked against the
  /// tokens (CallerIdentity::local() without --auth-tokens), then one call
  /// from the tenant's rate bucket. kUnauthenticated / kResourceExhausted.
  Result<CallerIdentity> authenticate(const grpc::CallbackServerContext* ctx);
  /// The x-semmap-session metadata value, empty when absent.
  static std::string sessionKey(const grpc::CallbackServerContext* ctx);
  /// kInvalidArgument when the call carries a routing key that names another
  /// session than `session_id` (either empty: fine).
  static Status checkSessionKey(const grpc::CallbackServerContext* ctx,
                                const std::string& session_id);
  /// Records a finished call in the metrics and logs failures once.
  void recordCall(const char* method, const std::string& session_id, const grpc::Status& status,
                  double latency_ms);

  grpc::ServerUnaryReactor* ListModels(grpc::CallbackServerContext* ctx,
                                       const v1::ListModelsRequest* request,
                                       v1::ListModelsResponse* response) override;
  grpc::ServerUnaryReactor* ReloadModels(grpc::CallbackServerContext* ctx,
                                         const v1::ReloadModelsRequest* request,
                                         v1::ReloadModelsResponse* response) override;
  grpc::ServerUnaryReactor* CreateSession(grpc::CallbackServerContext* ctx,
                                          const v1::CreateSessionRequest* request,
                                          v1::SessionInfo* response) override;
  grpc::ServerUnaryReactor* GetSession(grpc::CallbackServerContext* ctx,
                                       const v1::GetSessionRequest* request,
                                       v1::SessionInfo* response) override;
  grpc::ServerUnaryReactor* ListSessions(grpc::CallbackServerContext* ctx,
                                         const v1::ListSessionsRequest* request,
                                         v1::ListSessionsResponse* response) override;
  grpc::ServerUnaryReactor* CloseSession(grpc::CallbackServerContext* ctx,
                                         const v1::CloseSessionRequest* request,
                                         v1::CloseSessionResponse* response) override;
  grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>* StreamFrames(
      grpc::CallbackServerContext* ctx) override;
  grpc::ServerWriteReactor<v1::LabelResult>* LabelBatch(
      grpc::CallbackServerContext* ctx, const v1::LabelBatchRequest* request) override;
  grpc::ServerUnaryReactor* BackProject(grpc::CallbackServerContext* ctx,
                                        const v1::BackProjectRequest* request,
                                        v1::BackProjectResponse* response) override;
  grpc::ServerUnaryReactor* QueryObjects(grpc::CallbackServerContext* ctx,
                                         const v1::QueryObjectsRequest* request,
                                         v1::QueryObjectsResponse* response) override;
  grpc::ServerUnaryReactor* QueryOccupancy(grpc::CallbackServerContext* ctx,
                                           const v1::QueryOccupancyRequest* request,
                                           v1::QueryOccupancyResponse* response) override;
  grpc::ServerWriteReactor<v1::MapChunk>* ExportMap(grpc::CallbackServerContext* ctx,
                                                    const v1::ExportMapRequest* request) override;
  grpc::ServerReadReactor<v1::ImportMapChunk>* ImportMap(grpc::CallbackServerContext* ctx,
                                                         v1::SessionInfo* response) override;
  grpc::ServerUnaryReactor* SaveMap(grpc::CallbackServerContext* ctx,
                                    const v1::SaveMapRequest* request,
                                    v1::SaveMapResponse* response) override;
  grpc::ServerUnaryReactor* GetStats(grpc::CallbackServerContext* ctx,
                                     const v1::GetStatsRequest* request,
                                     v1::Stats* response) override;

 private:
  template <typename Reactor, typename Make>
  Reactor* guardedReactor(grpc::CallbackServerContext* ctx, const char* method,
                          const std::string& session_id, Make&& make);
  template <typename F>
  grpc::ServerUnaryReactor* unary(grpc::CallbackServerContext* ctx, const char* method,
                                  const std::string& session_id, F&& body);

  ServiceCore& core_;
  std::mutex streams_mutex_;
  std::set<StoppableReactor*> streams_;
  bool streams_stopped_ = false;
};

}  // namespace semmap::server
