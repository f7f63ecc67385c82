#pragma once

/// @file
/// Everything the mapping service does, on protobuf messages but without
/// gRPC: the shared state (ServiceContext) and the three services by role,
///
///   SessionService  models, sessions, map files
///   FrameService    StreamFrames and LabelBatch frames
///   QueryService    BackProject and QueryObjects
///
/// plus statistics, the idle-session expiry thread and shutdown. The gRPC
/// layer (mapping_service.cpp and one reactor per streaming RPC) only moves
/// messages between gRPC and these services and converts Status with
/// convert::toGrpcStatus. Tests call the services directly
/// (tests/integration/service_core_test.cpp).
///
/// Where the next layers go: authentication and tenant checks sit in the
/// gRPC layer in front of the services (an interceptor or MappingServiceImpl
/// before dispatch); per-tenant limits beside the per-session ones in
/// FrameService::submitFrame and SessionManager::create. Durability
/// (--data-dir) is ServiceContext::durability, called by the services at
/// create, fuse, SaveMap and close (session_durability.h).
///
/// Thread safe: every method may be called from any gRPC thread. Frame and
/// batch work runs on the shared WorkerPool (see worker_pool.h for how cores
/// are shared).

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "semmap/core/result.h"
#include "semmap/server/frame_service.h"
#include "semmap/server/query_service.h"
#include "semmap/server/service_context.h"
#include "semmap/server/session_service.h"
#include "semmap/v1/mapping_service.pb.h"

namespace semmap::server {

class ServiceCore {
 public:
  /// Validates `options`, checks that --map-dir and --data-dir exist and are
  /// writable (the error names the path and the reason), opens the data
  /// folder, starts the worker pool and the idle-expiry thread, and loads
  /// the models (bad files are skipped and logged, see initialScan()).
  /// With a data folder the core starts "restoring": session calls are
  /// UNAVAILABLE until restoreSessions() ran.
  static Result<std::unique_ptr<ServiceCore>> create(const ServerOptions& options,
                                                     ServiceEnvironment environment = {});
  /// Stops new work, drains the pool and closes every session.
  ~ServiceCore();
  ServiceCore(const ServiceCore&) = delete;
  ServiceCore& operator=(const ServiceCore&) = delete;

  ServiceContext& context() { return ctx_; }
  const ServerOptions& options() const { return ctx_.options; }
  MetricsRegistry& metrics() { return ctx_.metrics; }
  SessionManager& sessions() { return ctx_.sessions; }
  ModelRegistry& models() { return ctx_.models; }
  WorkerPool& pool() { return ctx_.pool; }
  /// The report of the scan done at start.
  const ModelRegistry::ScanReport& initialScan() const { return initial_scan_; }

  SessionService& sessionService() { return session_service_; }
  FrameService& frameService() { return frame_service_; }
  QueryService& queryService() { return query_service_; }

  // ---- durability (no-ops without --data-dir)
  /// Restores the persisted sessions (SessionDurability::restoreAll); once
  /// at start, before health reports SERVING.
  void restoreSessions();
  bool restoring() const { return ctx_.durability && ctx_.durability->restoring(); }
  /// Snapshots every changed session (clean shutdown, after the pool
  /// drained).
  void snapshotAll();
  /// With --etcd: become a replica reachable at `advertise_address`
  /// (SessionDurability::joinCluster); before restoreSessions().
  /// kFailedPrecondition without --data-dir.
  Status joinCluster(const std::string& advertise_address);
  /// Releases every session's ownership (drain, after snapshotAll()).
  void leaveCluster();

  // ---- observability
  /// Server-wide statistics: admin only (kPermissionDenied otherwise).
  Status getStats(const CallerIdentity& caller, v1::Stats* out);
  /// An admin's scrape has everything; a tenant's only its own sessions
  /// summed (no ids, see MetricsRegistry::renderPrometheus).
  std::string renderPrometheus(const CallerIdentity& caller);

  /// From now on new frames and batch frames are rejected with UNAVAILABLE
  /// and streams end; queued work still completes.
  void beginShutdown() { ctx_.beginShutdown(); }
  bool shuttingDown() const { return ctx_.shuttingDown(); }
  /// Bytes left for a labelling payload in one reply.
  std::size_t labellingByteBudget() const { return ctx_.labellingByteBudget(); }

 private:
  ServiceCore(const ServerOptions& options, ServiceEnvironment environment);
  void expiryLoop();

  ServiceContext ctx_;
  SessionService session_service_;
  FrameService frame_service_;
  QueryService query_service_;
  ModelRegistry::ScanReport initial_scan_;

  std::mutex expiry_mutex_;
  std::condition_variable expiry_cv_;
  bool stop_expiry_ = false;
  std::thread expiry_thread_;
};

}  // namespace semmap::server
