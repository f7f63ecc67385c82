#pragma once

/// @file
/// Everything semmap-server can be configured with, its defaults and its
/// validation. Parsing (flags, config file) lives in server_options.cpp and
/// is used only by the executable and tests; the library takes the struct.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/persist/journal.h"

namespace semmap::server {

struct ServerOptions {
  /// Loopback by default: beyond the machine the server requires TLS and
  /// tokens (or --insecure), see validate() and docs/security.md.
  static constexpr const char* kDefaultListenAddress = "127.0.0.1:50051";
  static constexpr const char* kDefaultMetricsAddress = "127.0.0.1:9464";
  static constexpr const char* kDefaultModelExtension = ".forest";
  /// 64 MiB: a raw 1280x720 frame with float depth is 6.4 MB, and a float
  /// labelling of 640x480 with 8 classes is 9.8 MB; leave room for both.
  static constexpr std::size_t kDefaultMaxMessageBytes = 64u << 20;
  static constexpr int kDefaultMaxSessions = 16;
  static constexpr std::size_t kDefaultMaxSessionMemoryBytes = std::size_t{1} << 30;  // 1 GiB
  /// Frames read from one stream but not yet acknowledged; beyond it the
  /// server stops reading (gRPC flow control pushes back on the client).
  static constexpr int kDefaultMaxStreamInflight = 4;
  /// Frames waiting for one session from all its streams; beyond it a frame
  /// is acknowledged with RESOURCE_EXHAUSTED instead of queued.
  static constexpr int kDefaultMaxSessionQueue = 16;
  static constexpr double kDefaultSessionIdleTimeoutS = 600.0;
  static constexpr int kDefaultMaxBatchFrames = 256;
  static constexpr double kDefaultShutdownGraceS = 5.0;
  static constexpr std::uint64_t kDefaultSnapshotEveryFrames = 100;
  static constexpr double kDefaultSnapshotEveryS = 60.0;
  static constexpr std::uint64_t kDefaultSnapshotJournalBytes = std::uint64_t{256} << 20;
  static constexpr double kDefaultRetentionS = 7 * 24 * 3600.0;
  static constexpr double kDefaultTlsReloadIntervalS = 10.0;

  std::string listen_address = kDefaultListenAddress;
  /// Prometheus text endpoint (GET /metrics); empty = disabled. Port 0 picks
  /// a free port (reported by Server::metricsPort()).
  std::string metrics_address = kDefaultMetricsAddress;
  std::string model_dir;  ///< every *<model_extension> file in it is loaded
  std::string model_extension = kDefaultModelExtension;
  /// Where SaveMap writes (file names only, no directories). Empty = SaveMap
  /// returns FAILED_PRECONDITION.
  std::string map_dir;

  /// Durable sessions (docs/operations.md "Durability"): every session is
  /// journaled and snapshotted here and restored at start. Empty = sessions
  /// live in memory only (they die with the process).
  std::string data_dir;
  /// When a journaled frame is acknowledged (see persist::FsyncPolicy).
  persist::FsyncPolicy fsync_policy = persist::FsyncPolicy::kEverySecond;
  /// A session is snapshotted (and its journal emptied) after this many
  /// frames, this many seconds with new frames, or a journal this large,
  /// whichever comes first; also on SaveMap, when it goes idle and at a
  /// clean shutdown. 0 disables the frame or time trigger. The frame
  /// trigger bounds the replay at start: ~40 ms a 640x480 frame on the
  /// loaded 2-core machine, so 100 frames keep 16 sessions under ~30 s
  /// (docs/operations.md "Durability").
  std::uint64_t snapshot_every_frames = kDefaultSnapshotEveryFrames;
  double snapshot_every_s = kDefaultSnapshotEveryS;
  std::uint64_t snapshot_journal_bytes = kDefaultSnapshotJournalBytes;
  /// Files of a session that is not loaded (idle, unloaded) are deleted
  /// after this long without use.
  double retention_s = kDefaultRetentionS;

  std::size_t max_message_bytes = kDefaultMaxMessageBytes;
  int max_sessions = kDefaultMaxSessions;
  std::size_t max_session_memory_bytes = kDefaultMaxSessionMemoryBytes;
  int max_stream_inflight = kDefaultMaxStreamInflight;
  int max_session_queue = kDefaultMaxSessionQueue;
  /// Label a session's frame N+1 while frame N is fused (two stages in two
  /// lanes; acks stay in order). Off: both stages in one task per frame.
  bool overlap_label_fuse = true;
  /// Sessions idle this long are closed, or with data_dir snapshotted and
  /// unloaded from memory (the next call loads them back). 0 = never.
  double session_idle_timeout_s = kDefaultSessionIdleTimeoutS;
  int max_batch_frames = kDefaultMaxBatchFrames;
  /// Worker threads for labelling and fusion; 0 = all cores.
  int threads = 0;
  double shutdown_grace_s = kDefaultShutdownGraceS;
  /// At shutdown (SIGTERM), how long health and /readyz say NOT_SERVING
  /// while calls are still taken, before new frames are refused: one or two
  /// proxy check intervals let the proxy move new calls first. 0 = refuse
  /// at once (a single server).
  double drain_delay_s = 0.0;

  // ---- cluster (docs/operations.md "Replicas behind a proxy")
  /// etcd client URL (http://HOST:PORT): set = this server is one replica of
  /// a cluster sharing --data-dir; each session is owned through an etcd
  /// lease, restored on its first call, and fenced by a generation. Empty =
  /// a single server that owns its data folder.
  std::string etcd_endpoint;
  /// The address peers and clients reach this replica's gRPC port at, told
  /// to callers of sessions it owns. Empty = the listen address (with the
  /// real port) when that is not a wildcard.
  std::string advertise_address;
  /// Seconds a replica's ownership survives without a keep-alive (a crash,
  /// a stall, a partition): how long its sessions wait before another
  /// replica takes them over.
  int lease_ttl_s = 10;
  std::string log_level = "info";  ///< spdlog level name

  /// Valid depth range applied to incoming frames.
  double min_depth_m = 0.1;
  double max_depth_m = 10.0;

  // ---- security (docs/security.md)
  /// PEM certificate chain and private key: both set = TLS on the gRPC port
  /// and the metrics endpoint. The files are watched and a changed pair is
  /// used for new connections without a restart.
  std::string tls_cert_file;
  std::string tls_key_file;
  /// PEM CA bundle: set = mutual TLS, clients must present a certificate it
  /// signed (gRPC and metrics alike). Needs tls_cert_file.
  std::string tls_client_ca_file;
  /// How often the certificate files are checked for changes.
  double tls_reload_interval_s = kDefaultTlsReloadIntervalS;
  /// Bearer tokens (`token tenant [role]` per line, see auth.h); set = every
  /// call needs one, sessions belong to tenants, /metrics needs a token.
  /// Re-read on SIGHUP. Empty = no authentication (loopback only, or
  /// --insecure).
  std::string auth_tokens_file;
  /// Allow a non-loopback listen address without TLS and tokens.
  bool insecure = false;

  // ---- per-tenant limits (with auth_tokens_file; 0 = off). Each refusal is
  // RESOURCE_EXHAUSTED naming the limit.
  static constexpr double kDefaultTenantRequestsPerS = 200.0;
  static constexpr int kDefaultMaxStreamsPerSession = 4;
  static constexpr int kDefaultMaxStreamsPerTenant = 16;
  static constexpr int kDefaultMaxSessionsPerTenant = 8;
  /// Calls (unary calls, stream openings and streamed frames) a tenant may
  /// make per second on average: a token bucket refilled at this rate,
  /// holding up to `tenant_burst` calls.
  double tenant_requests_per_s = kDefaultTenantRequestsPerS;
  int tenant_burst = 400;
  /// Open StreamFrames calls on one session (every caller, tokens or not).
  int max_streams_per_session = kDefaultMaxStreamsPerSession;
  /// Open streaming calls (StreamFrames, LabelBatch, ExportMap, ImportMap)
  /// of one tenant.
  int max_streams_per_tenant = kDefaultMaxStreamsPerTenant;
  /// Sessions one tenant may hold open (max_sessions bounds all tenants).
  int max_sessions_per_tenant = kDefaultMaxSessionsPerTenant;

  bool tlsEnabled() const { return !tls_cert_file.empty(); }
  bool authEnabled() const { return !auth_tokens_file.empty(); }

  /// OK, or kInvalidArgument naming the first bad field and its value.
  /// Refuses a non-loopback listen or metrics address without TLS and
  /// tokens unless `insecure`, naming the flags to add.
  Status validate() const;
  /// Valid but probably unintended combinations, one sentence each, logged
  /// as warnings at start: a max_session_queue below max_stream_inflight
  /// means one ordinary stream (its window full) gets frames refused with
  /// RESOURCE_EXHAUSTED (docs/service.md, "Back-pressure").
  std::vector<std::string> warnings() const;
};

/// Parses command-line arguments (without argv[0]). `--config FILE` reads
/// `key = value` lines (the flag names without dashes, `#` comments) first;
/// flags given on the command line override the file. `--help` and
/// `--version` set the matching fields and skip validation. kInvalidArgument
/// naming the flag or file:line and the bad value.
struct ParsedServerArgs {
  ServerOptions options;
  bool help = false;
  bool version = false;
  std::string help_text;
};
Result<ParsedServerArgs> parseServerArgs(const std::vector<std::string>& args);

/// Reads a config file into `options` (used by parseServerArgs; exposed for
/// tests). kNotFound when unreadable, kInvalidArgument naming file:line.
Status applyConfigFile(const std::string& path, ServerOptions& options);

}  // namespace semmap::server
