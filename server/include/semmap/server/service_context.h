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
#include "semmap/server/auth.h"
#include "semmap/server/metrics.h"
#include "semmap/server/model_registry.h"
#include "semmap/server/server_options.h"
#include "semmap/server/service_environment.h"
#include "semmap/server/session_durability.h"
#include "semmap/server/session_manager.h"
#include "semmap/server/tenant_limits.h"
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
  /// Bearer tokens (--auth-tokens; disabled without). Set once by
  /// ServiceCore::create; the gRPC layer authenticates every call with it.
  std::unique_ptr<Authenticator> auth;
  /// Per-tenant request rate and open streams.
  TenantLimits tenant_limits;

  /// The session `id` of the caller's tenant: loaded, or loaded back from
  /// the data folder. An admin also finds another tenant's loaded session
  /// by its id (when only one tenant uses it). kNotFound naming the id, the
  /// same whether the id is unused or another tenant's; kUnavailable while
  /// sessions are restored. `access` says whether this counts as use
  /// (restarts the idle timer; see SessionAccess).
  Result<std::shared_ptr<Session>> findSession(const CallerIdentity& caller, const std::string& id,
                                               SessionAccess access = SessionAccess::kUse);
  /// True when `caller` may see `session` (its tenant, or an admin).
  static bool maySee(const CallerIdentity& caller, const Session& session) {
    return caller.isAdmin() || session.owner() == caller.tenant;
  }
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
  /// Sessions, queues, streams and models as of now; only the sessions
  /// `caller` may see.
  LiveGauges liveGauges(const CallerIdentity& caller) const;

 private:
  const std::chrono::steady_clock::time_point started_;
  std::atomic<bool> shutting_down_{false};
};

}  // namespace semmap::server
