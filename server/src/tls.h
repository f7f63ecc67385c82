#pragma once

// TLS for both listening ports (docs/security.md). The gRPC port uses
// gRPC's experimental TlsServerCredentials with a FileWatcherCertificateProvider,
// which re-reads the certificate files when they change (SslServerCredentials
// in gRPC 1.51 cannot). The metrics endpoint (cpp-httplib over OpenSSL) gets
// the same certificate through MetricsTls, which watches the same files and
// hands each new handshake the current pair.

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "semmap/core/result.h"
#include "semmap/server/server_options.h"

namespace grpc {
class ServerCredentials;
}
struct ssl_ctx_st;
struct ssl_st;

namespace semmap::server {

/// Checks that the configured PEM files can be read and hold what they
/// should (a certificate, a key that matches it, CA certificates), so a
/// typo fails at start instead of at the first handshake.
Status checkTlsFiles(const ServerOptions& options);

/// Insecure credentials without TLS; else TLS with the files watched every
/// tls_reload_interval_s, requiring and verifying client certificates when
/// tls_client_ca_file is set.
std::shared_ptr<grpc::ServerCredentials> grpcServerCredentials(const ServerOptions& options);

/// The metrics endpoint's certificate: loaded at start, reloaded by a
/// watcher thread when either file changes (a pair that does not load or
/// match is logged and the previous one kept). Thread safe.
class MetricsTls {
 public:
  static Result<std::unique_ptr<MetricsTls>> create(const ServerOptions& options);
  ~MetricsTls();
  MetricsTls(const MetricsTls&) = delete;
  MetricsTls& operator=(const MetricsTls&) = delete;

  /// Configures the server's SSL_CTX (cpp-httplib's setup callback): TLS
  /// 1.2 or later, the certificate callback, client verification for mTLS.
  bool setup(::ssl_ctx_st& ctx);
  /// How many times a changed pair was loaded (for tests).
  int reloads() const { return reloads_.load(); }

  struct Pair;

 private:
  MetricsTls() = default;
  void watch();
  static int certCallback(::ssl_st* ssl, void* self);

  std::string cert_file_, key_file_, client_ca_file_;
  double interval_s_ = 10.0;
  mutable std::mutex mutex_;
  std::shared_ptr<const Pair> pair_;
  std::atomic<int> reloads_{0};
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread watcher_;
};

}  // namespace semmap::server
