#pragma once

/// @file
/// Everything the mapping service does, on protobuf messages but without
/// gRPC: the gRPC layer (mapping_service.cpp) only moves messages between
/// reactors and these methods, and converts Status with toGrpcStatus. Keeping
/// the logic here keeps grpcpp out of all but two translation units and lets
/// tests call the logic directly.
///
/// Thread safe: every method may be called from any gRPC thread. Frame and
/// batch work runs on the shared WorkerPool (see worker_pool.h for how cores
/// are shared); completion callbacks run on a worker thread and must be
/// quick and must not throw.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "semmap/core/result.h"
#include "semmap/server/metrics.h"
#include "semmap/server/model_registry.h"
#include "semmap/server/server_options.h"
#include "semmap/server/session_manager.h"
#include "semmap/server/worker_pool.h"
#include "semmap/v1/mapping_service.pb.h"

namespace semmap::server {

class ServiceCore {
 public:
  /// Validates `options`, starts the worker pool and the idle-expiry thread,
  /// and loads the models (bad files are skipped and logged, see
  /// initialScan()).
  static Result<std::unique_ptr<ServiceCore>> create(const ServerOptions& options);
  ~ServiceCore();
  ServiceCore(const ServiceCore&) = delete;
  ServiceCore& operator=(const ServiceCore&) = delete;

  const ServerOptions& options() const { return options_; }
  MetricsRegistry& metrics() { return metrics_; }
  SessionManager& sessions() { return sessions_; }
  ModelRegistry& models() { return models_; }
  WorkerPool& pool() { return pool_; }
  /// The report of the scan done at start.
  const ModelRegistry::ScanReport& initialScan() const { return initial_scan_; }

  // ---- models
  Status listModels(v1::ListModelsResponse* out) const;
  Status reloadModels(v1::ReloadModelsResponse* out);

  // ---- sessions
  Status createSession(const v1::CreateSessionRequest& request, v1::SessionInfo* out);
  Status getSession(const std::string& id, v1::SessionInfo* out);
  Status listSessions(v1::ListSessionsResponse* out);
  Status closeSession(const std::string& id, v1::CloseSessionResponse* out);

  // ---- frames
  using AckCallback = std::function<void(v1::FrameAck ack)>;
  /// Queues one frame for `session` (in its lane, so frames of all its
  /// streams are fused one at a time in arrival order). `done` is called
  /// exactly once: inline when the frame is rejected before queueing (session
  /// queue full: RESOURCE_EXHAUSTED ack; shutdown), else from a worker.
  void submitFrame(const std::shared_ptr<Session>& session,
                   std::shared_ptr<const v1::FrameRequest> request, AckCallback done);

  // ---- batch labelling
  struct BatchJob {
    std::shared_ptr<const Model> model;
    std::shared_ptr<WorkerPool::Lane> lane;
  };
  /// Checks the model and the frame count (kResourceExhausted beyond
  /// max_batch_frames) and opens a lane that may use every worker.
  Result<BatchJob> startBatch(const v1::LabelBatchRequest& request);
  using LabelCallback = std::function<void(v1::LabelResult result)>;
  /// Labels frame `index` of `request`; `done` exactly once (from a worker,
  /// or inline at shutdown).
  void submitBatchFrame(const BatchJob& job, std::shared_ptr<const v1::LabelBatchRequest> request,
                        int index, LabelCallback done);

  // ---- views, queries, files
  Status backProject(const v1::BackProjectRequest& request, v1::BackProjectResponse* out);
  Status queryObjects(const v1::QueryObjectsRequest& request, v1::QueryObjectsResponse* out);
  /// The whole file in `format` (see ExportMapRequest); the gRPC layer
  /// chunks it.
  Result<std::string> exportMap(const std::string& session_id, const std::string& format);
  /// Creates a session from a "smap" file's bytes.
  Status importMap(const std::string& session_id, const std::string& model_name,
                   const std::string& bytes, v1::SessionInfo* out);
  Status saveMap(const v1::SaveMapRequest& request, v1::SaveMapResponse* out);

  // ---- observability
  Status getStats(v1::Stats* out);
  std::string renderPrometheus();
  LiveGauges liveGauges();
  double uptimeS() const;

  /// From now on new frames and batch frames are rejected with UNAVAILABLE
  /// and streams end; queued work still completes.
  void beginShutdown() { shutting_down_.store(true); }
  bool shuttingDown() const { return shutting_down_.load(); }

  /// Bytes left for a labelling payload in one reply.
  std::size_t labellingByteBudget() const;

 private:
  explicit ServiceCore(const ServerOptions& options);
  void expiryLoop();
  void fillSessionInfo(Session& session, v1::SessionInfo* out);
  v1::FrameAck processFrame(Session& session, const v1::FrameRequest& request, int threads,
                            std::chrono::steady_clock::time_point received);

  ServerOptions options_;
  MetricsRegistry metrics_;
  WorkerPool pool_;
  ModelRegistry models_;
  SessionManager sessions_;
  ModelRegistry::ScanReport initial_scan_;
  std::chrono::steady_clock::time_point started_;
  std::atomic<bool> shutting_down_{false};
  std::atomic<int> batch_serial_{0};

  std::mutex expiry_mutex_;
  std::condition_variable expiry_cv_;
  bool stop_expiry_ = false;
  std::thread expiry_thread_;
};

}  // namespace semmap::server
