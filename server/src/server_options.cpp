// ServerOptions' own checks: validate() and the start-up warnings. How the
// options are read from flags and a config file is server_args.cpp.
#include "semmap/server/server_options.h"

#include <cmath>

#include <spdlog/spdlog.h>

#include "semmap/core/strings.h"
#include "server_option_error.h"

namespace semmap::server {
namespace {

constexpr auto bad = &internal::badOption;

// Loopback hosts: 127.0.0.0/8, ::1 and localhost. Anything else (0.0.0.0,
// a LAN address, a name) may be reachable from other machines.
bool isLoopbackHost(std::string host) {
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::string hostOf(const std::string& address) {
  const auto colon = address.rfind(':');
  return colon == std::string::npos ? address : address.substr(0, colon);
}

bool hostPortOk(const std::string& address) {
  const auto colon = address.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= address.size()) return false;
  const auto port = parseInt(address.substr(colon + 1), "port");
  return port.isOk() && *port >= 0 && *port <= 65535;
}

}  // namespace

std::vector<std::string> ServerOptions::warnings() const {
  std::vector<std::string> out;
  if (max_session_queue < max_stream_inflight) {
    out.push_back("--max-session-queue " + std::to_string(max_session_queue) +
                  " is below --max-stream-inflight " + std::to_string(max_stream_inflight) +
                  ": a single stream with a full window queues up to " +
                  std::to_string(max_stream_inflight) + " frames and " +
                  std::to_string(max_stream_inflight - max_session_queue) +
                  " of them are refused with RESOURCE_EXHAUSTED; raise --max-session-queue to at "
                  "least --max-stream-inflight (times the streams a session takes at once)");
  }
  return out;
}

Status ServerOptions::validate() const {
  if (!hostPortOk(listen_address))
    return bad("listen", listen_address, "expected HOST:PORT with port 0..65535");
  if (!metrics_address.empty() && !hostPortOk(metrics_address)) {
    return bad("metrics-listen", metrics_address, "expected HOST:PORT with port 0..65535");
  }
  if (model_extension.empty() || model_extension[0] != '.') {
    return bad("model-extension", model_extension, "must start with '.'");
  }
  if (max_message_bytes < (1u << 20)) {
    return bad("max-message-bytes", std::to_string(max_message_bytes), "must be at least 1 MiB");
  }
  if (max_message_bytes > (std::size_t{2000} << 20)) {
    return bad("max-message-bytes", std::to_string(max_message_bytes), "must be at most 2000 MiB");
  }
  if (max_sessions < 1 || max_sessions > 10000) {
    return bad("max-sessions", std::to_string(max_sessions), "must be in 1..10000");
  }
  if (max_session_memory_bytes == 0) return bad("max-session-memory", "0", "must be positive");
  if (max_stream_inflight < 1 || max_stream_inflight > 1024) {
    return bad("max-stream-inflight", std::to_string(max_stream_inflight), "must be in 1..1024");
  }
  if (max_session_queue < 1 || max_session_queue > 65536) {
    return bad("max-session-queue", std::to_string(max_session_queue), "must be in 1..65536");
  }
  if (!std::isfinite(session_idle_timeout_s) || session_idle_timeout_s < 0) {
    return bad("session-idle-timeout-s", std::to_string(session_idle_timeout_s), "must be >= 0");
  }
  if (max_batch_frames < 1 || max_batch_frames > 100000) {
    return bad("max-batch-frames", std::to_string(max_batch_frames), "must be in 1..100000");
  }
  if (threads < 0 || threads > 1024)
    return bad("threads", std::to_string(threads), "must be in 0..1024");
  if (!std::isfinite(shutdown_grace_s) || shutdown_grace_s < 0 || shutdown_grace_s > 3600) {
    return bad("shutdown-grace-s", std::to_string(shutdown_grace_s), "must be in 0..3600");
  }
  if (!std::isfinite(drain_delay_s) || drain_delay_s < 0 || drain_delay_s > 600) {
    return bad("drain-delay-s", std::to_string(drain_delay_s), "must be in 0..600");
  }
  if (!etcd_endpoint.empty()) {
    if (etcd_endpoint.rfind("http://", 0) != 0 || etcd_endpoint.size() <= 7)
      return bad("etcd", etcd_endpoint, "must be an etcd client URL http://HOST:PORT");
    // Ownership is of files in a folder the replicas share.
    if (data_dir.empty())
      return bad("etcd", etcd_endpoint, "needs --data-dir (shared by the replicas)");
    if (lease_ttl_s < 2 || lease_ttl_s > 300)
      return bad("lease-ttl-s", std::to_string(lease_ttl_s), "must be in 2..300");
  }
  if (!std::isfinite(snapshot_every_s) || snapshot_every_s < 0)
    return bad("snapshot-every-s", std::to_string(snapshot_every_s), "must be >= 0");
  if (snapshot_journal_bytes == 0) return bad("snapshot-journal-mb", "0", "must be positive");
  if (!std::isfinite(retention_s) || !(retention_s > 0))
    return bad("retention", std::to_string(retention_s), "must be > 0");
  if (spdlog::level::from_str(log_level) == spdlog::level::off && log_level != "off") {
    return bad("log-level", log_level,
               "unknown level (trace, debug, info, warn, error, critical, off)");
  }
  if (!(min_depth_m > 0) || !(max_depth_m > min_depth_m) || !std::isfinite(max_depth_m)) {
    return bad("min-depth-m/max-depth-m",
               std::to_string(min_depth_m) + ".." + std::to_string(max_depth_m),
               "need 0 < min < max, finite");
  }
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return bad(tls_cert_file.empty() ? "tls-key" : "tls-cert",
               tls_cert_file.empty() ? tls_key_file : tls_cert_file,
               "--tls-cert and --tls-key go together");
  }
  if (!tls_client_ca_file.empty() && tls_cert_file.empty()) {
    return bad("tls-client-ca", tls_client_ca_file, "needs --tls-cert and --tls-key");
  }
  if (!std::isfinite(tls_reload_interval_s) || tls_reload_interval_s < 1 ||
      tls_reload_interval_s > 86400) {
    return bad("tls-reload-interval-s", std::to_string(tls_reload_interval_s),
               "must be in 1..86400");
  }
  if (!std::isfinite(tenant_requests_per_s) || tenant_requests_per_s < 0 ||
      tenant_requests_per_s > 1e6) {
    return bad("tenant-requests-per-s", std::to_string(tenant_requests_per_s),
               "must be in 0..1000000");
  }
  if (tenant_burst < 1 || tenant_burst > 1000000)
    return bad("tenant-burst", std::to_string(tenant_burst), "must be in 1..1000000");
  for (const auto& [flag, value] :
       {std::pair<const char*, int>{"max-streams-per-session", max_streams_per_session},
        {"max-streams-per-tenant", max_streams_per_tenant},
        {"max-sessions-per-tenant", max_sessions_per_tenant}}) {
    if (value < 0 || value > 100000)
      return bad(flag, std::to_string(value), "must be in 0..100000");
  }
  // Safe default: beyond loopback the server must encrypt and authenticate.
  if (!insecure && (!tlsEnabled() || !authEnabled())) {
    for (const auto& [flag, address] :
         {std::pair<const char*, const std::string*>{"listen", &listen_address},
          {"metrics-listen", &metrics_address}}) {
      if (address->empty() || isLoopbackHost(hostOf(*address))) continue;
      std::string add;
      if (!tlsEnabled()) add = "--tls-cert FILE --tls-key FILE";
      if (!authEnabled()) add += std::string(add.empty() ? "" : " and ") + "--auth-tokens FILE";
      return bad(flag, *address,
                 "is not a loopback address; add " + add +
                     " (or --insecure to listen without TLS and tokens)");
    }
  }
  return okStatus();
}

}  // namespace semmap::server
