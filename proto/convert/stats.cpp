#include "convert/stats.h"

#include <algorithm>
#include <cstdint>

namespace semmap::convert {

void statsToProto(const server::ServiceStats& stats, v1::Stats* out) {
  for (const server::RpcMetrics& m : stats.rpcs) {
    auto* r = out->add_rpcs();
    r->set_method(m.method);
    r->set_calls(m.calls);
    for (const auto& [code, n] : m.codes) (*r->mutable_codes())[code] = n;
    auto* h = r->mutable_latency();
    for (double b : server::kLatencyBucketsMs) h->add_upper_bounds_ms(b);
    for (std::uint64_t c : m.latency.counts) h->add_counts(c);
    h->set_count(m.latency.count);
    h->set_sum_ms(m.latency.sum_ms);
  }
  out->set_frames_received(stats.frames_received);
  out->set_frames_fused(stats.frames_fused);
  out->set_frames_rejected(stats.frames_rejected);
  out->set_frames_labelled(stats.frames_labelled);
  out->set_sessions_created(stats.sessions_created);
  out->set_sessions_expired(stats.sessions_expired);
  const server::LiveGauges& g = stats.gauges;
  out->set_sessions(static_cast<std::uint32_t>(g.sessions.size()));
  out->set_worker_queue_depth(static_cast<std::uint32_t>(g.worker_queue_depth));
  out->set_worker_threads(static_cast<std::uint32_t>(g.worker_threads));
  std::uint64_t memory = 0;
  for (const auto& s : g.sessions) {
    auto* ss = out->add_session_stats();
    ss->set_session_id(s.id);
    ss->set_frames_fused(s.frames_fused);
    ss->set_memory_bytes(s.memory_bytes);
    ss->set_queue_depth(static_cast<std::uint32_t>(std::max(0, s.queue_depth)));
    memory += s.memory_bytes;
  }
  out->set_memory_bytes(memory);
  out->set_uptime_s(stats.uptime_s);
  out->set_version(stats.version);
}

}  // namespace semmap::convert
