#pragma once

/// @file
/// Server metrics: per-RPC call counts by final code and latency histograms,
/// frame counters, and the live gauges (sessions, queue depths, per-session
/// memory) the service samples when asked. Rendered as a GetStats reply and
/// as Prometheus text (version 0.0.4). Thread safe: counters are atomics,
/// the per-RPC table sits behind a mutex taken briefly.

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/status.h"

namespace semmap::server {

/// Latency bucket upper bounds in milliseconds (Prometheus `le`), chosen to
/// resolve the 1–100 ms range where frame latency goals sit.
inline constexpr std::array<double, 14> kLatencyBucketsMs = {0.5, 1,  2,   5,   10,  20,   35,
                                                             50,  75, 100, 200, 500, 1000, 5000};

struct LatencyHistogram {
  std::array<std::uint64_t, kLatencyBucketsMs.size() + 1> counts{};  ///< last = +Inf
  std::uint64_t count = 0;
  double sum_ms = 0.0;
  void add(double ms);
  /// Linear interpolation inside the bucket holding quantile q in (0,1].
  double quantileMs(double q) const;
};

struct RpcMetrics {
  std::string method;
  std::uint64_t calls = 0;
  std::map<std::string, std::uint64_t> codes;  ///< "OK", "INVALID_ARGUMENT", ...
  LatencyHistogram latency;
};

/// What the service samples at render time (not stored by the registry).
struct LiveGauges {
  struct Session {
    std::string id;
    std::string tenant;  ///< empty without --auth-tokens
    std::uint64_t frames_fused = 0;
    std::uint64_t memory_bytes = 0;
    int queue_depth = 0;
  };
  std::vector<Session> sessions;
  int worker_queue_depth = 0;
  int worker_threads = 0;
  int active_streams = 0;
  int models = 0;
};

/// Everything GetStats reports, read at one moment (each value atomically).
struct ServiceStats {
  std::vector<RpcMetrics> rpcs;  ///< sorted by method name
  std::uint64_t frames_received = 0;
  std::uint64_t frames_fused = 0;
  std::uint64_t frames_rejected = 0;
  std::uint64_t frames_labelled = 0;
  std::uint64_t sessions_created = 0;
  std::uint64_t sessions_expired = 0;
  LiveGauges gauges;
  double uptime_s = 0.0;
  std::string version;
};

class MetricsRegistry {
 public:
  /// Records one finished call: `code` is its final status.
  void recordRpc(std::string_view method, StatusCode code, double latency_ms);
  std::vector<RpcMetrics> rpcs() const;  ///< sorted by method name
  /// The calls and counters with the service's `gauges`, uptime and version.
  ServiceStats snapshot(LiveGauges gauges, double uptime_s, std::string version) const;

  std::atomic<std::uint64_t> frames_received{0};
  std::atomic<std::uint64_t> frames_fused{0};
  std::atomic<std::uint64_t> frames_rejected{0};
  std::atomic<std::uint64_t> frames_labelled{0};
  std::atomic<std::uint64_t> sessions_created{0};
  std::atomic<std::uint64_t> sessions_expired{0};
  std::atomic<std::uint64_t> exceptions_caught{0};

  /// Prometheus exposition text of everything above plus `gauges` (with
  /// per-tenant sums, and session series labelled with session and tenant).
  /// Without `server_wide` (a tenant's scrape) only the per-tenant sums of
  /// `gauges`, which the caller has filtered to what the tenant may see.
  std::string renderPrometheus(const LiveGauges& gauges, double uptime_s,
                               bool server_wide = true) const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, RpcMetrics, std::less<>> rpcs_;
};

}  // namespace semmap::server
