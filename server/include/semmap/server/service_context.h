#pragma once

/// @file
/// The state the services share: options, metrics, the worker pool, the
/// models and the sessions, the durable store (with --data-dir), plus the
/// shutdown flag. Owned by ServiceCore;
/// every service holds a reference. No protobuf and no gRPC here.
///
/// Thread safe: each member is (see its header); the flag is an atomic.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <memory>
#include <string>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/server/metrics.h"
#include "semmap/server/model_registry.h"
#include "semmap/server/server_options.h"
#include "semmap/server/service_environment.h"
#include "semmap/server/session_durability.h"
#include "semmap/server/session_manager.h"
#include "semmap/server/worker_pool.h"

namespace semmap::server {

struct ServiceContext {
  /// `options` must be valid (ServiceCore::create checks them).
  ServiceContext(const ServerOptions& options, ServiceEnvironment environment);

  const ServerOptions options;
  const ServiceEnvironment environment;
  MetricsRegistry metrics;
  WorkerPool pool;
  ModelRegistry models;
  SessionManager sessions;
  /// With --data-dir: journals, snapshots, restore; null without (sessions
  /// then live in memory only). Set once by ServiceCore::create.
  std::unique_ptr<SessionDurability> durability;

  /// The session `id`: loaded, or loaded back from the data folder.
  /// kNotFound naming the id; kUnavailable while sessions are restored.
  Result<std::shared_ptr<Session>> findSession(const std::string& id);
  /// kUnavailable while persisted sessions are restored at start, else OK.
  Status checkRestored() const;

  /// From now on new work is rejected with UNAVAILABLE; queued work still
  /// completes.
  void beginShutdown() { shutting_down_.store(true); }
  bool shuttingDown() const { return shutting_down_.load(); }
  /// kUnavailable "server is shutting down" once shutdown began, else OK.
  Status checkRunning() const;

  /// Bytes left for a labelling payload in one reply.
  std::size_t labellingByteBudget() const;
  /// The valid depth range applied to incoming depth images.
  DepthRange depthRange() const;
  double uptimeS() const;
  /// Sessions, queues, streams and models as of now.
  LiveGauges liveGauges() const;

 private:
  const std::chrono::steady_clock::time_point started_;
  std::atomic<bool> shutting_down_{false};
};

}  // namespace semmap::server
