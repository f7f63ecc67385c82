#include "semmap/server/service_core.h"

#include <algorithm>
#include <chrono>

#include <spdlog/spdlog.h>

#include "convert/stats.h"
#include "semmap/core/file_system.h"
#include "semmap/core/version.h"
#include "semmap/persist/restore_policy.h"

namespace semmap::server {

ServiceCore::ServiceCore(const ServerOptions& options, ServiceEnvironment environment)
    : ctx_(options, std::move(environment)),
      session_service_(ctx_),
      frame_service_(ctx_),
      query_service_(ctx_) {}

Result<std::unique_ptr<ServiceCore>> ServiceCore::create(const ServerOptions& options,
                                                         ServiceEnvironment environment) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (!environment.file_system) environment.file_system = posixFileSystem();
  if (!environment.restore_policy) environment.restore_policy = persist::restoreAllPolicy();
  // Folders are checked at start, not at the first SaveMap or frame, so a
  // typo fails the deploy instead of a robot's session hours later.
  if (!options.map_dir.empty()) {
    SEMMAP_RETURN_IF_ERROR(
        checkWritableDirectory(*environment.file_system, options.map_dir, /*create=*/false)
            .withContext("--map-dir " + options.map_dir));
  }
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<Authenticator> auth,
                          Authenticator::create(options.auth_tokens_file));
  std::unique_ptr<ServiceCore> core(new ServiceCore(options, std::move(environment)));
  core->ctx_.auth = std::move(auth);
  if (!options.data_dir.empty()) {
    SEMMAP_ASSIGN_OR_RETURN(core->ctx_.durability, SessionDurability::open(core->ctx_));
  }
  core->initial_scan_ = core->ctx_.models.rescan();  // logs what it skips
  core->expiry_thread_ = std::thread([c = core.get()] { c->expiryLoop(); });
  return core;
}

ServiceCore::~ServiceCore() {
  beginShutdown();
  {
    std::lock_guard<std::mutex> lock(expiry_mutex_);
    stop_expiry_ = true;
  }
  expiry_cv_.notify_all();
  if (expiry_thread_.joinable()) expiry_thread_.join();
  ctx_.pool.shutdown();
  ctx_.sessions.closeAll();
}

void ServiceCore::expiryLoop() {
  const double timeout_s = ctx_.options.session_idle_timeout_s;
  std::unique_lock<std::mutex> lock(expiry_mutex_);
  while (!stop_expiry_) {
    // Poll at a fraction of the timeout so expiry is prompt for short
    // timeouts (tests) and cheap for long ones.
    const double period_s = std::clamp((timeout_s > 0 ? timeout_s : 4.0) / 4.0, 0.05, 1.0);
    expiry_cv_.wait_for(lock, std::chrono::duration<double>(period_s),
                        [this] { return stop_expiry_; });
    if (stop_expiry_) break;
    lock.unlock();
    if (ctx_.durability) {
      // Idle sessions are snapshotted and unloaded, not deleted.
      ctx_.durability->housekeeping();
    } else {
      for (const std::string& id : ctx_.sessions.expireIdle()) {
        ctx_.metrics.sessions_expired.fetch_add(1);
        spdlog::info("[session {}] closed after {:.1f} s idle", id, timeout_s);
      }
    }
    lock.lock();
  }
}

void ServiceCore::restoreSessions() {
  if (ctx_.durability) ctx_.durability->restoreAll();
}

void ServiceCore::snapshotAll() {
  if (ctx_.durability) ctx_.durability->snapshotAll();
}

Status ServiceCore::joinCluster(const std::string& advertise_address) {
  if (!ctx_.durability) return failedPreconditionError("--etcd needs --data-dir");
  return ctx_.durability->joinCluster(advertise_address);
}

void ServiceCore::leaveCluster() {
  if (ctx_.durability) ctx_.durability->leaveCluster();
}

Status ServiceCore::getStats(const CallerIdentity& caller, v1::Stats* out) {
  if (!caller.isAdmin())
    return Status(StatusCode::kPermissionDenied, "GetStats (server-wide) needs an admin token");
  convert::statsToProto(
      ctx_.metrics.snapshot(ctx_.liveGauges(caller), ctx_.uptimeS(), std::string(versionString())),
      out);
  return okStatus();
}

std::string ServiceCore::renderPrometheus(const CallerIdentity& caller) {
  return ctx_.metrics.renderPrometheus(ctx_.liveGauges(caller), ctx_.uptimeS(), caller.isAdmin());
}

}  // namespace semmap::server
