#include "semmap/server/metrics.h"

#include <algorithm>
#include <cstdio>

namespace semmap::server {
namespace {

std::string fmtDouble(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// Prometheus label values escape backslash, quote and newline.
std::string escapeLabel(std::string_view v) {
  std::string out;
  out.reserve(v.size());
  for (char c : v) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

void header(std::string& out, const char* name, const char* type, const char* help) {
  out += "# HELP ";
  out += name;
  out += ' ';
  out += help;
  out += "\n# TYPE ";
  out += name;
  out += ' ';
  out += type;
  out += '\n';
}

void sample(std::string& out, const std::string& name, double value) {
  out += name;
  out += ' ';
  out += fmtDouble(value);
  out += '\n';
}

}  // namespace

void LatencyHistogram::add(double ms) {
  std::size_t i = 0;
  while (i < kLatencyBucketsMs.size() && ms > kLatencyBucketsMs[i]) ++i;
  ++counts[i];
  ++count;
  sum_ms += ms;
}

double LatencyHistogram::quantileMs(double q) const {
  if (count == 0) return 0.0;
  const double target = std::clamp(q, 0.0, 1.0) * static_cast<double>(count);
  double seen = 0.0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const double next = seen + static_cast<double>(counts[i]);
    if (next >= target && counts[i] > 0) {
      const double lo = i == 0 ? 0.0 : kLatencyBucketsMs[i - 1];
      if (i == kLatencyBucketsMs.size()) return lo;  // +Inf bucket: its lower bound
      const double hi = kLatencyBucketsMs[i];
      return lo + (hi - lo) * (target - seen) / static_cast<double>(counts[i]);
    }
    seen = next;
  }
  return kLatencyBucketsMs.back();
}

void MetricsRegistry::recordRpc(std::string_view method, StatusCode code, double latency_ms) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = rpcs_.find(method);
  if (it == rpcs_.end()) {
    it = rpcs_.emplace(std::string(method), RpcMetrics{}).first;
    it->second.method = std::string(method);
  }
  RpcMetrics& m = it->second;
  ++m.calls;
  ++m.codes[std::string(toString(code))];
  m.latency.add(latency_ms);
}

std::vector<RpcMetrics> MetricsRegistry::rpcs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<RpcMetrics> out;
  out.reserve(rpcs_.size());
  for (const auto& [name, m] : rpcs_) out.push_back(m);
  return out;
}

ServiceStats MetricsRegistry::snapshot(LiveGauges gauges, double uptime_s,
                                       std::string version) const {
  return ServiceStats{.rpcs = rpcs(),
                      .frames_received = frames_received.load(),
                      .frames_fused = frames_fused.load(),
                      .frames_rejected = frames_rejected.load(),
                      .frames_labelled = frames_labelled.load(),
                      .sessions_created = sessions_created.load(),
                      .sessions_expired = sessions_expired.load(),
                      .gauges = std::move(gauges),
                      .uptime_s = uptime_s,
                      .version = std::move(version)};
}

namespace {

// Sessions, memory, queued and fused frames summed per tenant.
void renderTenants(std::string& out, const LiveGauges& gauges) {
  struct Sum {
    double sessions = 0, memory = 0, queue = 0, fused = 0;
  };
  std::map<std::string, Sum> tenants;
  for (const auto& s : gauges.sessions) {
    if (s.tenant.empty()) continue;
    Sum& t = tenants[s.tenant];
    t.sessions += 1;
    t.memory += static_cast<double>(s.memory_bytes);
    t.queue += s.queue_depth;
    t.fused += static_cast<double>(s.frames_fused);
  }
  if (tenants.empty()) return;
  const struct {
    const char* name;
    const char* help;
    double Sum::*value;
  } series[] = {
      {"semmap_tenant_sessions", "Open sessions per tenant.", &Sum::sessions},
      {"semmap_tenant_memory_bytes", "Map memory of a tenant's open sessions.", &Sum::memory},
      {"semmap_tenant_queue_depth", "Frames waiting for a tenant's sessions.", &Sum::queue},
      {"semmap_tenant_frames_fused", "Frames fused into a tenant's open sessions.", &Sum::fused},
  };
  for (const auto& g : series) {
    header(out, g.name, "gauge", g.help);
    for (const auto& [tenant, sum] : tenants)
      sample(out, std::string(g.name) + "{tenant=\"" + escapeLabel(tenant) + "\"}", sum.*g.value);
  }
}

std::string sessionLabels(const LiveGauges::Session& s) {
  std::string labels = "{session=\"" + escapeLabel(s.id) + "\"";
  if (!s.tenant.empty()) labels += ",tenant=\"" + escapeLabel(s.tenant) + "\"";
  return labels + "}";
}

}  // namespace

std::string MetricsRegistry::renderPrometheus(const LiveGauges& gauges, double uptime_s,
                                              bool server_wide) const {
  std::string out;
  // A tenant's scrape: its own sessions summed, no session ids, nothing
  // about the server or other tenants.
  if (!server_wide) {
    renderTenants(out, gauges);
    return out;
  }
  const auto rpc_list = rpcs();

  header(out, "semmap_rpc_calls_total", "counter",
         "Finished RPCs by method and final status code.");
  for (const auto& m : rpc_list) {
    for (const auto& [code, n] : m.codes) {
      sample(out,
             "semmap_rpc_calls_total{method=\"" + escapeLabel(m.method) + "\",code=\"" +
                 escapeLabel(code) + "\"}",
             static_cast<double>(n));
    }
  }
  header(out, "semmap_rpc_latency_ms", "histogram",
         "RPC latency in milliseconds, receipt to final status.");
  for (const auto& m : rpc_list) {
    const std::string label = "method=\"" + escapeLabel(m.method) + "\"";
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i < kLatencyBucketsMs.size(); ++i) {
      cumulative += m.latency.counts[i];
      sample(out,
             "semmap_rpc_latency_ms_bucket{" + label + ",le=\"" + fmtDouble(kLatencyBucketsMs[i]) +
                 "\"}",
             static_cast<double>(cumulative));
    }
    sample(out, "semmap_rpc_latency_ms_bucket{" + label + ",le=\"+Inf\"}",
           static_cast<double>(m.latency.count));
    sample(out, "semmap_rpc_latency_ms_sum{" + label + "}", m.latency.sum_ms);
    sample(out, "semmap_rpc_latency_ms_count{" + label + "}", static_cast<double>(m.latency.count));
  }

  const struct {
    const char* name;
    const char* help;
    const std::atomic<std::uint64_t>& value;
  } counters[] = {
      {"semmap_frames_received_total", "Frames received on StreamFrames.", frames_received},
      {"semmap_frames_fused_total", "Frames fused into a session map.", frames_fused},
      {"semmap_frames_rejected_total", "Frames acknowledged with an error.", frames_rejected},
      {"semmap_frames_labelled_total", "Frames labelled by a forest (streams and batches).",
       frames_labelled},
      {"semmap_sessions_created_total", "Sessions created or imported.", sessions_created},
      {"semmap_sessions_expired_total", "Sessions closed for being idle.", sessions_expired},
      {"semmap_exceptions_caught_total", "Exceptions stopped at the gRPC boundary.",
       exceptions_caught},
  };
  for (const auto& c : counters) {
    header(out, c.name, "counter", c.help);
    sample(out, c.name, static_cast<double>(c.value.load()));
  }

  header(out, "semmap_sessions", "gauge", "Open sessions.");
  sample(out, "semmap_sessions", static_cast<double>(gauges.sessions.size()));
  header(out, "semmap_active_streams", "gauge", "Open StreamFrames calls.");
  sample(out, "semmap_active_streams", gauges.active_streams);
  header(out, "semmap_models", "gauge", "Loaded models.");
  sample(out, "semmap_models", gauges.models);
  header(out, "semmap_worker_queue_depth", "gauge", "Tasks waiting for a worker thread.");
  sample(out, "semmap_worker_queue_depth", gauges.worker_queue_depth);
  header(out, "semmap_worker_threads", "gauge", "Worker threads.");
  sample(out, "semmap_worker_threads", gauges.worker_threads);
  header(out, "semmap_uptime_seconds", "gauge", "Seconds since the server started.");
  sample(out, "semmap_uptime_seconds", uptime_s);

  renderTenants(out, gauges);
  header(out, "semmap_session_memory_bytes", "gauge", "Map memory per session.");
  for (const auto& s : gauges.sessions) {
    sample(out, "semmap_session_memory_bytes" + sessionLabels(s),
           static_cast<double>(s.memory_bytes));
  }
  header(out, "semmap_session_queue_depth", "gauge", "Frames waiting for each session.");
  for (const auto& s : gauges.sessions)
    sample(out, "semmap_session_queue_depth" + sessionLabels(s), s.queue_depth);
  header(out, "semmap_session_frames_fused", "gauge", "Frames fused per open session.");
  for (const auto& s : gauges.sessions) {
    sample(out, "semmap_session_frames_fused" + sessionLabels(s),
           static_cast<double>(s.frames_fused));
  }
  return out;
}

}  // namespace semmap::server
