#include "semmap/server/service_context.h"

#include "semmap/core/parallel.h"

namespace semmap::server {

ServiceContext::ServiceContext(const ServerOptions& o, ServiceEnvironment env)
    : options(o),
      environment(std::move(env)),
      pool(resolveThreadCount(o.threads)),
      models(ModelRegistry::Options{o.model_dir, o.model_extension}),
      sessions(SessionManager::Options{o.max_sessions, o.max_sessions_per_tenant,
                                       o.session_idle_timeout_s},
               pool),
      tenant_limits(
          TenantLimits::Options{o.tenant_requests_per_s, o.tenant_burst, o.max_streams_per_tenant}),
      started_(std::chrono::steady_clock::now()) {}

Status ServiceContext::checkRunning() const {
  if (shuttingDown()) return unavailableError("server is shutting down");
  return okStatus();
}

Result<std::shared_ptr<Session>> ServiceContext::findSession(const CallerIdentity& caller,
                                                             const std::string& id,
                                                             SessionAccess access) {
  if (id.empty()) return invalidArgumentError("session_id: missing");
  const std::string key = Session::keyOf(caller.tenant, id);
  Result<std::shared_ptr<Session>> found =
      durability ? durability->find(key, access) : sessions.get(key, access);
  if (found.isOk() || found.status().code() != StatusCode::kNotFound || !caller.isAdmin())
    return found;
  // An admin reaches other tenants' sessions by their ids.
  std::shared_ptr<Session> only;
  for (const auto& s : sessions.list()) {
    if (s->id() != id) continue;
    if (only) {
      return failedPreconditionError("session id '" + id +
                                     "' is used by several tenants; an admin cannot tell which");
    }
    only = s;
  }
  if (!only) return found;
  if (access == SessionAccess::kUse) only->touch();
  return only;
}

Status ServiceContext::checkRestored() const {
  return durability ? durability->checkRestored() : okStatus();
}

std::size_t ServiceContext::labellingByteBudget() const {
  // Leave room for the ack's other fields and gRPC framing.
  const std::size_t margin = 64u << 10;
  return options.max_message_bytes > margin ? options.max_message_bytes - margin : 0;
}

DepthRange ServiceContext::depthRange() const {
  DepthRange range;
  range.min_depth_m = static_cast<float>(options.min_depth_m);
  range.max_depth_m = static_cast<float>(options.max_depth_m);
  return range;
}

double ServiceContext::uptimeS() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
}

LiveGauges ServiceContext::liveGauges(const CallerIdentity& caller) const {
  LiveGauges g;
  for (const auto& s : sessions.list()) {
    if (!maySee(caller, *s)) continue;
    const Session::Counters c = s->counters();
    g.sessions.push_back({s->id(), s->owner(), c.frames_fused, c.memory_bytes, c.queue_depth});
    g.active_streams += c.active_streams;
  }
  g.worker_queue_depth = pool.queuedTasks();
  g.worker_threads = pool.threads();
  g.models = models.size();
  return g;
}

}  // namespace semmap::server
