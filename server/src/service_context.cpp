#include "semmap/server/service_context.h"

#include "semmap/core/parallel.h"

namespace semmap::server {

ServiceContext::ServiceContext(const ServerOptions& o, ServiceEnvironment env)
    : options(o),
      environment(std::move(env)),
      pool(resolveThreadCount(o.threads)),
      models(ModelRegistry::Options{o.model_dir, o.model_extension}),
      sessions(SessionManager::Options{o.max_sessions, o.session_idle_timeout_s}, pool),
      started_(std::chrono::steady_clock::now()) {}

Status ServiceContext::checkRunning() const {
  if (shuttingDown()) return unavailableError("server is shutting down");
  return okStatus();
}

Result<std::shared_ptr<Session>> ServiceContext::findSession(const std::string& id) {
  if (durability) return durability->find(id);
  return sessions.get(id);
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

LiveGauges ServiceContext::liveGauges() const {
  LiveGauges g;
  for (const auto& s : sessions.list()) {
    const Session::Counters c = s->counters();
    g.sessions.push_back({s->id(), c.frames_fused, c.memory_bytes, c.queue_depth});
    g.active_streams += c.active_streams;
  }
  g.worker_queue_depth = pool.queuedTasks();
  g.worker_threads = pool.threads();
  g.models = models.size();
  return g;
}

}  // namespace semmap::server
