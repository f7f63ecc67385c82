#include "semmap/server/server.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include "mapping_service.h"
#include "semmap/core/strings.h"
#include "semmap/server/service_core.h"
#include "tls.h"

// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen headers
// included after it.
#include <httplib.h>

namespace semmap::server {
namespace {

constexpr const char* kServiceName = "semmap.v1.MappingService";

struct HostPort {
  std::string host;
  int port = 0;
};

Result<HostPort> splitHostPort(const std::string& address) {
  const auto colon = address.rfind(':');
  if (colon == std::string::npos)
    return invalidArgumentError("address '" + address + "' has no port");
  SEMMAP_ASSIGN_OR_RETURN(const long long port, parseInt(address.substr(colon + 1), "port"));
  std::string host = address.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  return HostPort{host, static_cast<int>(port)};
}

enum class Readiness { kRestoring, kServing, kDraining };

const char* readinessName(Readiness r) {
  switch (r) {
    case Readiness::kRestoring:
      return "restoring";
    case Readiness::kServing:
      return "serving";
    case Readiness::kDraining:
      return "draining";
  }
  return "unknown";
}

}  // namespace

struct Server::Impl {
  ServerOptions options;
  std::unique_ptr<ServiceCore> core;
  std::unique_ptr<MappingServiceImpl> service;
  std::unique_ptr<grpc::Server> grpc_server;
  int port = 0;
  std::string host;

  std::unique_ptr<MetricsTls> metrics_tls;  // before http: the server's SSL_CTX refers to it
  std::unique_ptr<httplib::Server> http;
  std::thread http_thread;
  int metrics_port = 0;

  std::atomic<Readiness> readiness{Readiness::kRestoring};

  std::mutex mutex;
  std::condition_variable cv;
  bool shut_down = false;
  bool shutting_down = false;

  /// The gRPC health service (the server and kServiceName) and /readyz
  /// together, so the two can never disagree.
  void setReadiness(Readiness r) {
    readiness.store(r);
    const bool serving = r == Readiness::kServing;
    grpc_server->GetHealthCheckService()->SetServingStatus(kServiceName, serving);
    grpc_server->GetHealthCheckService()->SetServingStatus("", serving);
  }
};

Server::Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Server::~Server() {
  shutdown();
}

Result<std::unique_ptr<Server>> Server::start(const ServerOptions& options,
                                              ServiceEnvironment environment) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_RETURN_IF_ERROR(checkTlsFiles(options));
  for (const std::string& warning : options.warnings()) spdlog::warn("{}", warning);
  if (options.insecure && (!options.tlsEnabled() || !options.authEnabled())) {
    spdlog::warn("--insecure: listening on {}{}{}", options.listen_address,
                 options.tlsEnabled() ? "" : " without TLS (anyone on the path reads the traffic)",
                 options.authEnabled() ? ""
                                       : " without tokens (anyone who reaches the port may use, "
                                         "read and close every session)");
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  SEMMAP_ASSIGN_OR_RETURN(impl->core, ServiceCore::create(options, std::move(environment)));
  impl->service = std::make_unique<MappingServiceImpl>(*impl->core);
  SEMMAP_ASSIGN_OR_RETURN(const HostPort hp, splitHostPort(options.listen_address));
  impl->host = hp.host;

  // Both must happen before the builder is created (TOOLCHAIN.md pitfall 5).
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();

  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.listen_address, grpcServerCredentials(options), &impl->port);
  builder.SetMaxReceiveMessageSize(static_cast<int>(options.max_message_bytes));
  builder.SetMaxSendMessageSize(static_cast<int>(options.max_message_bytes));
  builder.RegisterService(impl->service.get());
  impl->grpc_server = builder.BuildAndStart();
  if (!impl->grpc_server || impl->port == 0) {
    return unavailableError("cannot listen on " + options.listen_address +
                            " (address in use or not local?)");
  }
  // NOT_SERVING while the persisted sessions come back, so a load balancer
  // or a client waiting for health does not send frames into a half
  // restored server.
  impl->setReadiness(Readiness::kRestoring);

  if (!options.metrics_address.empty()) {
    SEMMAP_ASSIGN_OR_RETURN(const HostPort mp, splitHostPort(options.metrics_address));
    if (options.tlsEnabled()) {
      Result<std::unique_ptr<MetricsTls>> tls_or = MetricsTls::create(options);
      if (!tls_or.isOk()) {
        impl->grpc_server->Shutdown();
        return tls_or.status();
      }
      impl->metrics_tls = std::move(tls_or).value();
      MetricsTls* tls = impl->metrics_tls.get();
      auto https =
          std::make_unique<httplib::SSLServer>([tls](SSL_CTX& ctx) { return tls->setup(ctx); });
      if (!https->is_valid()) {
        impl->grpc_server->Shutdown();
        return internalError("cannot set up TLS for the metrics endpoint");
      }
      impl->http = std::move(https);
    } else {
      impl->http = std::make_unique<httplib::Server>();
    }
    ServiceCore* core = impl->core.get();
    impl->http->Get("/metrics", [core](const httplib::Request& req, httplib::Response& res) {
      try {
        // With tokens a scrape needs one too ("Authorization: Bearer ..."),
        // and sees what its tenant may see.
        const bool has = req.has_header("Authorization");
        const std::string header = has ? req.get_header_value("Authorization") : std::string();
        const std::string_view view(header);
        Result<CallerIdentity> caller = core->context().auth->authenticate(has ? &view : nullptr);
        if (!caller.isOk()) {
          res.status = 401;
          res.set_header("WWW-Authenticate", "Bearer");
          res.set_content(caller.status().message() + "\n", "text/plain");
          return;
        }
        res.set_content(core->renderPrometheus(*caller), "text/plain; version=0.0.4");
      } catch (const std::exception& e) {
        spdlog::error("[metrics] rendering failed: {}", e.what());
        res.status = 500;
      }
    });
    impl->http->Get("/healthz", [](const httplib::Request&, httplib::Response& res) {
      res.set_content("ok\n", "text/plain");
    });
    // Readiness for proxies that cannot speak gRPC health (HAProxy's and
    // Kubernetes' HTTP checks): the same state the health service reports,
    // 503 while restoring or draining. No token, like /healthz: it tells
    // nothing but the state.
    Impl* state = impl.get();
    impl->http->Get("/readyz", [state](const httplib::Request&, httplib::Response& res) {
      const Readiness r = state->readiness.load();
      res.status = r == Readiness::kServing ? 200 : 503;
      res.set_content(std::string(readinessName(r)) + "\n", "text/plain");
    });
    int bound = 0;
    try {
      bound = mp.port == 0 ? impl->http->bind_to_any_port(mp.host)
                           : (impl->http->bind_to_port(mp.host, mp.port) ? mp.port : -1);
    } catch (const std::exception&) {
      bound = -1;
    }
    if (bound <= 0) {
      impl->grpc_server->Shutdown();
      return unavailableError("cannot listen for metrics on " + options.metrics_address);
    }
    impl->metrics_port = bound;
    httplib::Server* http = impl->http.get();
    impl->http_thread = std::thread([http] { http->listen_after_bind(); });
  }
  // After the metrics endpoint is up, so /readyz answers "restoring" to a
  // proxy's checks while the sessions load.
  if (!options.etcd_endpoint.empty()) {
    // Peers and clients are told this address for the sessions this
    // replica owns.
    const std::string advertise =
        !options.advertise_address.empty()
            ? options.advertise_address
            : (impl->host == "0.0.0.0" || impl->host == "::" || impl->host.empty()
                   ? std::string()
                   : impl->host + ":" + std::to_string(impl->port));
    if (advertise.empty()) {
      impl->grpc_server->Shutdown();
      return invalidArgumentError("--etcd with a wildcard --listen needs --advertise HOST:PORT");
    }
    if (const Status joined = impl->core->joinCluster(advertise); !joined.isOk()) {
      impl->grpc_server->Shutdown();
      return joined;
    }
  }
  impl->core->restoreSessions();
  impl->setReadiness(Readiness::kServing);
  spdlog::info(
      "semmap-server listening on {}:{}{}{} ({} models, {} worker threads{}{})", impl->host,
      impl->port,
      options.tlsEnabled() ? (options.tls_client_ca_file.empty() ? " with TLS" : " with mTLS") : "",
      options.authEnabled()
          ? ", " + std::to_string(impl->core->context().auth->tokens()) + " tokens"
          : std::string(),
      impl->core->models().size(), impl->core->pool().threads(),
      impl->metrics_port ? ", metrics on port " : "",
      impl->metrics_port ? std::to_string(impl->metrics_port) : "");
  return std::unique_ptr<Server>(new Server(std::move(impl)));
}

int Server::port() const {
  return impl_->port;
}
int Server::metricsPort() const {
  return impl_->metrics_port;
}

std::string Server::address() const {
  const std::string host =
      impl_->host == "0.0.0.0" || impl_->host.empty() ? "127.0.0.1" : impl_->host;
  return host + ":" + std::to_string(impl_->port);
}

ServiceCore& Server::core() {
  return *impl_->core;
}

void Server::reloadModels() {
  v1::ReloadModelsResponse response;
  const Status s = impl_->core->sessionService().reloadModels(CallerIdentity::local(), &response);
  if (!s.isOk()) spdlog::error("model reload failed: {}", s.toString());
}

Status Server::reloadTokens() {
  Authenticator& auth = *impl_->core->context().auth;
  if (!auth.enabled()) return okStatus();
  const Status s = auth.reload();
  if (s.isOk()) {
    spdlog::info("--auth-tokens {} re-read: {} tokens", impl_->options.auth_tokens_file,
                 auth.tokens());
  } else {
    spdlog::error("--auth-tokens not re-read, the previous tokens stay: {}", s.toString());
  }
  return s;
}

void Server::shutdown() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (impl_->shutting_down) {
      return;
    }
    impl_->shutting_down = true;
  }
  spdlog::info("semmap-server shutting down");
  impl_->setReadiness(Readiness::kDraining);
  if (impl_->options.drain_delay_s > 0) {
    // Still taking calls while the proxy's checks see "draining" and move
    // new ones elsewhere; streams already open go on meanwhile.
    std::this_thread::sleep_for(
        std::chrono::milliseconds(static_cast<long long>(impl_->options.drain_delay_s * 1000.0)));
  }
  impl_->core->beginShutdown();
  impl_->service->stopStreams();
  const auto deadline =
      std::chrono::system_clock::now() +
      std::chrono::milliseconds(static_cast<long long>(impl_->options.shutdown_grace_s * 1000.0));
  impl_->grpc_server->Shutdown(deadline);
  impl_->grpc_server->Wait();
  impl_->core->pool().shutdown();
  // No fusion runs any more: what every session acknowledged goes into its
  // snapshot, so the next start replays no journal.
  impl_->core->snapshotAll();
  // Every session is on disk: a peer may take them at once instead of
  // waiting for the lease to expire.
  impl_->core->leaveCluster();
  if (impl_->http) {
    impl_->http->stop();
    if (impl_->http_thread.joinable()) impl_->http_thread.join();
  }
  impl_->core->sessions().closeAll();
  spdlog::info("semmap-server stopped");
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->shut_down = true;
  }
  impl_->cv.notify_all();
}

void Server::wait() {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  impl_->cv.wait(lock, [this] { return impl_->shut_down; });
}

}  // namespace semmap::server
