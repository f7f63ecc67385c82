// Reading ServerOptions: the flags of semmap-server and the same names in a
// 'name = value' config file, one setter per option for both.
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include <spdlog/spdlog.h>

#include "semmap/args/arg_parser.h"
#include "semmap/core/strings.h"
#include "semmap/server/server_options.h"
#include "server_option_error.h"

namespace semmap::server {
namespace {

constexpr auto bad = &internal::badOption;

// One setter per option, shared by flags and the config file, so both accept
// exactly the same names and values.
using Setter = std::function<Status(ServerOptions&, const std::string&)>;

template <typename T>
Setter intSetter(T ServerOptions::*field, const char* name) {
  return [field, name](ServerOptions& o, const std::string& v) -> Status {
    auto parsed = parseInt(v, name);
    if (!parsed.isOk()) return parsed.status();
    if (*parsed < 0) return bad(name, v, "must not be negative");
    o.*field = static_cast<T>(*parsed);
    return okStatus();
  };
}

// "90", "90s", "30m", "12h", "7d" -> seconds.
Result<double> parseDurationS(const std::string& v, const char* name) {
  if (v.empty()) return bad(name, v, "empty duration");
  double unit = 1.0;
  std::string number = v;
  switch (v.back()) {
    case 's':
      number.pop_back();
      break;
    case 'm':
      unit = 60.0;
      number.pop_back();
      break;
    case 'h':
      unit = 3600.0;
      number.pop_back();
      break;
    case 'd':
      unit = 86400.0;
      number.pop_back();
      break;
    default:
      break;
  }
  auto parsed = parseDouble(number, name);
  if (!parsed.isOk() || !(*parsed > 0) || !std::isfinite(*parsed))
    return bad(name, v, "expected a positive duration such as 90s, 30m, 12h or 7d");
  return *parsed * unit;
}

Setter doubleSetter(double ServerOptions::*field, const char* name) {
  return [field, name](ServerOptions& o, const std::string& v) -> Status {
    auto parsed = parseDouble(v, name);
    if (!parsed.isOk()) return parsed.status();
    o.*field = *parsed;
    return okStatus();
  };
}

Setter stringSetter(std::string ServerOptions::*field) {
  return [field](ServerOptions& o, const std::string& v) -> Status {
    o.*field = v;
    return okStatus();
  };
}

constexpr const char* kInsecure = "insecure";

struct OptionSpec {
  const char* name;
  const char* placeholder;
  const char* help;
  Setter set;
};

const std::vector<OptionSpec>& optionSpecs() {
  using O = ServerOptions;
  static const std::vector<OptionSpec> specs = {
      {"listen", "HOST:PORT",
       "gRPC listen address (default 127.0.0.1:50051; port 0 = any free port)",
       stringSetter(&O::listen_address)},
      {"metrics-listen", "HOST:PORT",
       "Prometheus /metrics address (default 127.0.0.1:9464; 'off' disables)",
       [](O& o, const std::string& v) -> Status {
         o.metrics_address = (v == "off" || v == "none") ? "" : v;
         return okStatus();
       }},
      {"model-dir", "DIR", "directory whose model files are loaded at start and on reload",
       stringSetter(&O::model_dir)},
      {"model-extension", "EXT", "model file extension (default .forest)",
       stringSetter(&O::model_extension)},
      {"map-dir", "DIR", "directory SaveMap writes into (default: SaveMap disabled)",
       stringSetter(&O::map_dir)},
      {"data-dir", "DIR",
       "persist sessions here (journal + snapshots) and restore them at start (default: off)",
       stringSetter(&O::data_dir)},
      {"fsync", "POLICY", "when an acknowledged frame is on disk: always, everysec (default) or no",
       [](O& o, const std::string& v) -> Status {
         const auto policy = persist::parseFsyncPolicy(v);
         if (!policy) return bad("fsync", v, "use always, everysec or no");
         o.fsync_policy = *policy;
         return okStatus();
       }},
      {"snapshot-every-frames", "N", "snapshot a session after N frames (default 100; 0 = off)",
       intSetter(&O::snapshot_every_frames, "snapshot-every-frames")},
      {"snapshot-every-s", "S",
       "snapshot a session S seconds after its last snapshot if it changed (default 60; 0 = off)",
       doubleSetter(&O::snapshot_every_s, "snapshot-every-s")},
      {"snapshot-journal-mb", "MB", "snapshot when a journal passes MB MiB (default 256)",
       [](O& o, const std::string& v) -> Status {
         auto mb = parseInt(v, "snapshot-journal-mb");
         if (!mb.isOk()) return mb.status();
         if (*mb <= 0 || *mb > 1000000)
           return bad("snapshot-journal-mb", v, "must be in 1..1000000");
         o.snapshot_journal_bytes = static_cast<std::uint64_t>(*mb) << 20;
         return okStatus();
       }},
      {"retention", "DURATION",
       "delete files of unloaded sessions unused this long: 90s, 30m, 12h, 7d (default 7d)",
       [](O& o, const std::string& v) -> Status {
         SEMMAP_ASSIGN_OR_RETURN(o.retention_s, parseDurationS(v, "retention"));
         return okStatus();
       }},
      {"max-message-mb", "MB", "largest gRPC message in MiB (default 64)",
       [](O& o, const std::string& v) -> Status {
         auto mb = parseInt(v, "max-message-mb");
         if (!mb.isOk()) return mb.status();
         if (*mb <= 0 || *mb > 2000) return bad("max-message-mb", v, "must be in 1..2000");
         o.max_message_bytes = static_cast<std::size_t>(*mb) << 20;
         return okStatus();
       }},
      {"max-sessions", "N", "sessions open at once (default 16)",
       intSetter(&O::max_sessions, "max-sessions")},
      {"max-session-memory-mb", "MB", "map memory per session in MiB (default 1024)",
       [](O& o, const std::string& v) -> Status {
         auto mb = parseInt(v, "max-session-memory-mb");
         if (!mb.isOk()) return mb.status();
         if (*mb <= 0) return bad("max-session-memory-mb", v, "must be positive");
         o.max_session_memory_bytes = static_cast<std::size_t>(*mb) << 20;
         return okStatus();
       }},
      {"max-stream-inflight", "N",
       "unacknowledged frames per stream before back-pressure (default 4)",
       intSetter(&O::max_stream_inflight, "max-stream-inflight")},
      {"max-session-queue", "N",
       "queued frames per session before RESOURCE_EXHAUSTED (default 16; keep it at least "
       "max-stream-inflight)",
       intSetter(&O::max_session_queue, "max-session-queue")},
      {"overlap-label-fuse", "on|off",
       "label a session's next frame while the previous one is fused (default on)",
       [](O& o, const std::string& v) -> Status {
         if (v != "on" && v != "off") return bad("overlap-label-fuse", v, "must be on or off");
         o.overlap_label_fuse = v == "on";
         return okStatus();
       }},
      {"session-idle-timeout-s", "S", "close sessions idle this long (default 600; 0 = never)",
       doubleSetter(&O::session_idle_timeout_s, "session-idle-timeout-s")},
      {"max-batch-frames", "N", "frames per LabelBatch call (default 256)",
       intSetter(&O::max_batch_frames, "max-batch-frames")},
      {"threads", "N", "worker threads (default 0 = all cores)", intSetter(&O::threads, "threads")},
      {"shutdown-grace-s", "S", "seconds streams get to finish at shutdown (default 5)",
       doubleSetter(&O::shutdown_grace_s, "shutdown-grace-s")},
      {"etcd", "URL",
       "etcd client URL http://HOST:PORT: be one replica of a cluster sharing --data-dir "
       "(session ownership by lease; docs/operations.md)",
       stringSetter(&O::etcd_endpoint)},
      {"advertise", "HOST:PORT", "this replica's gRPC address as peers and clients reach it",
       stringSetter(&O::advertise_address)},
      {"lease-ttl-s", "S",
       "seconds a replica's session ownership lasts without keep-alive "
       "(default 10)",
       intSetter(&O::lease_ttl_s, "lease-ttl-s")},
      {"drain-delay-s", "S",
       "at shutdown, seconds of NOT_SERVING (/readyz 503) before new calls are refused, so a "
       "proxy's checks move traffic first (default 0)",
       doubleSetter(&O::drain_delay_s, "drain-delay-s")},
      {"log-level", "LEVEL", "trace, debug, info, warn, error (default info)",
       stringSetter(&O::log_level)},
      {"min-depth-m", "M", "valid depth lower bound (default 0.1)",
       doubleSetter(&O::min_depth_m, "min-depth-m")},
      {"max-depth-m", "M", "valid depth upper bound (default 10)",
       doubleSetter(&O::max_depth_m, "max-depth-m")},
      {"tls-cert", "FILE", "PEM certificate chain: TLS on gRPC and metrics (with --tls-key)",
       stringSetter(&O::tls_cert_file)},
      {"tls-key", "FILE", "PEM private key of --tls-cert", stringSetter(&O::tls_key_file)},
      {"tls-client-ca", "FILE", "PEM CA bundle: require client certificates it signed (mTLS)",
       stringSetter(&O::tls_client_ca_file)},
      {"tls-reload-interval-s", "S", "how often certificate files are checked (default 10)",
       doubleSetter(&O::tls_reload_interval_s, "tls-reload-interval-s")},
      {"auth-tokens", "FILE",
       "bearer tokens, 'token tenant [role]' per line (role admin or client); re-read on SIGHUP",
       stringSetter(&O::auth_tokens_file)},
      {"tenant-requests-per-s", "R",
       "calls per second per tenant, token bucket (default 200; 0 = unlimited)",
       doubleSetter(&O::tenant_requests_per_s, "tenant-requests-per-s")},
      {"tenant-burst", "N", "calls a tenant may make at once above the rate (default 400)",
       intSetter(&O::tenant_burst, "tenant-burst")},
      {"max-streams-per-session", "N",
       "open StreamFrames calls per session (default 4; 0 = unlimited)",
       intSetter(&O::max_streams_per_session, "max-streams-per-session")},
      {"max-streams-per-tenant", "N", "open streaming calls per tenant (default 16; 0 = unlimited)",
       intSetter(&O::max_streams_per_tenant, "max-streams-per-tenant")},
      {"max-sessions-per-tenant", "N", "sessions one tenant may hold (default 8; 0 = unlimited)",
       intSetter(&O::max_sessions_per_tenant, "max-sessions-per-tenant")},
      {kInsecure, "BOOL", "allow a non-loopback address without TLS and tokens",
       [](O& o, const std::string& v) -> Status {
         if (v == "true" || v == "1" || v == "yes") {
           o.insecure = true;
         } else if (v == "false" || v == "0" || v == "no") {
           o.insecure = false;
         } else {
           return bad("insecure", v, "must be true or false");
         }
         return okStatus();
       }},
  };
  return specs;
}

const OptionSpec* findSpec(std::string_view name) {
  for (const auto& spec : optionSpecs()) {
    if (name == spec.name) return &spec;
  }
  return nullptr;
}

}  // namespace

Status applyConfigFile(const std::string& path, ServerOptions& options) {
  std::ifstream in(path);
  if (!in) return notFoundError("config file " + path + " cannot be opened");
  std::ostringstream contents;
  contents << in.rdbuf();
  const std::string file = contents.str();
  for (const ContentLine& line : contentLines(file)) {
    const std::string_view text = line.text;
    const auto eq = text.find('=');
    const std::string where = path + ":" + std::to_string(line.number);
    if (eq == std::string_view::npos)
      return invalidArgumentError(where + ": expected 'name = value'");
    const std::string key(trim(text.substr(0, eq)));
    const std::string value(trim(text.substr(eq + 1)));
    const OptionSpec* spec = findSpec(key);
    if (spec == nullptr) return invalidArgumentError(where + ": unknown option '" + key + "'");
    const Status s = spec->set(options, value);
    if (!s.isOk()) return s.withContext(where);
  }
  return okStatus();
}

Result<ParsedServerArgs> parseServerArgs(const std::vector<std::string>& args) {
  ArgParser parser("semmap-server", "The semmap mapping service (gRPC).");
  parser.option("config", "FILE",
                "read 'name = value' options from FILE first (flags override it)");
  for (const auto& spec : optionSpecs()) {
    if (std::string_view(spec.name) != kInsecure)
      parser.option(spec.name, spec.placeholder, spec.help);
  }
  parser.flag(kInsecure,
              "listen beyond loopback without TLS and tokens (logged as a warning; config file: "
              "insecure = true)");
  parser.flag("version", "print the version and exit");
  SEMMAP_RETURN_IF_ERROR(parser.parse(args));
  ParsedServerArgs out;
  out.help = parser.helpRequested();
  out.version = parser.flagSet("version");
  out.help_text = parser.helpText();
  if (out.help || out.version) return out;
  if (parser.has("config"))
    SEMMAP_RETURN_IF_ERROR(applyConfigFile(parser.get("config"), out.options));
  if (parser.flagSet(kInsecure)) out.options.insecure = true;
  for (const auto& spec : optionSpecs()) {
    if (std::string_view(spec.name) == kInsecure || !parser.has(spec.name)) continue;
    const Status s = spec.set(out.options, parser.get(spec.name));
    if (!s.isOk()) return s.withContext(std::string("--") + spec.name);
  }
  SEMMAP_RETURN_IF_ERROR(out.options.validate());
  return out;
}

}  // namespace semmap::server
