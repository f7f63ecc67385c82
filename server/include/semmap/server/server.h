#pragma once

/// @file
/// The running service: gRPC server (MappingService, the standard health
/// service, reflection), the Prometheus HTTP endpoint, and an orderly
/// shutdown. No gRPC types in this header (pimpl), so main() and tests that
/// only start and stop a server stay cheap to compile.
///
/// Shutdown order: health NOT_SERVING, new frames refused (UNAVAILABLE),
/// open streams are told to finish (queued frames still get their acks, then
/// the stream ends with UNAVAILABLE), gRPC stops accepting and gives calls
/// `shutdown_grace_s` before cancelling them, the worker pool drains, every
/// persisted session that changed is snapshotted, the HTTP endpoint stops. Thread safe: shutdown()
/// may be called from any thread (main calls it after SIGINT/SIGTERM) and more than once.

#include <memory>
#include <string>

#include "semmap/core/result.h"
#include "semmap/server/server_options.h"
#include "semmap/server/service_environment.h"

namespace semmap::server {

class ServiceCore;

class Server {
 public:
  /// Builds and starts everything; kInvalidArgument for bad options,
  /// kUnavailable when a port cannot be bound, the folder's error when
  /// --map-dir or --data-dir is missing or unwritable. With --data-dir the
  /// persisted sessions are restored before this returns; meanwhile the
  /// server already listens and health reports NOT_SERVING (session calls
  /// are UNAVAILABLE), then SERVING.
  static Result<std::unique_ptr<Server>> start(const ServerOptions& options,
                                               ServiceEnvironment environment = {});
  ~Server();  ///< shutdown() if not done yet
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The bound gRPC port (the real one when the address asked for port 0).
  int port() const;
  /// "127.0.0.1:<port>" style address clients can dial.
  std::string address() const;
  /// The bound metrics port, 0 when the endpoint is disabled.
  int metricsPort() const;

  /// Rescans the model directory (SIGHUP).
  void reloadModels();
  /// Re-reads --auth-tokens (SIGHUP); on error the previous tokens stay
  /// (logged and returned). OK without tokens.
  Status reloadTokens();
  void shutdown();
  /// Blocks until shutdown() has completed.
  void wait();

  ServiceCore& core();

 private:
  struct Impl;
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace semmap::server
