// What a proxy in front of replicas relies on (docs/operations.md, "Replicas
// behind a proxy"): /readyz on the metrics port says what the gRPC health
// service says (503 while restoring and while draining), and the routing key
// x-semmap-session names the session of every call that has one, the
// creation included. A real server on loopback, reached through the client
// library, a raw stub for what the library never sends, and HTTP.
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <regex>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "semmap/persist/restore_policy.h"
#include "semmap/v1/mapping_service.grpc.pb.h"
#include "service_fixture.h"
#include "testing/free_port.h"

// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen.
#include <httplib.h>

namespace semmap::testing {
namespace {

struct Probe {
  int status = 0;  ///< HTTP status, 0 = no answer
  std::string body;
};

Probe getReadyz(int port) {
  httplib::Client http("127.0.0.1", port);
  http.set_connection_timeout(2);
  auto res = http.Get("/readyz");
  if (!res) return {};
  return {res->status, res->body};
}

TEST_F(ServiceTest, ReadyzSaysServingAndHealthzStaysLiveness) {
  startServer();
  const Probe ready = getReadyz(server_->metricsPort());
  EXPECT_EQ(ready.status, 200);
  EXPECT_EQ(ready.body, "serving\n");
  auto health = client_->checkHealth("semmap.v1.MappingService");
  ASSERT_OK(health.status());
  EXPECT_TRUE(*health);
  httplib::Client http("127.0.0.1", server_->metricsPort());
  auto live = http.Get("/healthz");
  ASSERT_TRUE(live);
  EXPECT_EQ(live->status, 200);
}

TEST_F(ServiceTest, DrainingReportsNotServingWhileCallsAreStillTaken) {
  options_.drain_delay_s = 1.5;
  startServer();
  const int metrics_port = server_->metricsPort();
  ASSERT_OK(client_->createSession("tiny", "before").status());
  std::thread stopper([this] { server_->shutdown(); });
  // Within the drain delay: /readyz and the health service both say no,
  // yet a call still gets an answer (the proxy has not moved yet).
  Probe probe;
  for (int i = 0; i < 100 && probe.status != 503; ++i) {
    probe = getReadyz(metrics_port);
    if (probe.status != 503) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(probe.status, 503);
  EXPECT_EQ(probe.body, "draining\n");
  auto health = client_->checkHealth("semmap.v1.MappingService");
  ASSERT_OK(health.status());
  EXPECT_FALSE(*health);
  EXPECT_OK(client_->getSession("before").status());
  stopper.join();
  EXPECT_EQ(getReadyz(metrics_port).status, 0) << "the endpoint must be down after shutdown";
}

/// Holds the restore until released, so the test can look at a restoring
/// server.
class GatedRestore final : public persist::RestorePolicy {
 public:
  bool shouldRestore(const std::string&) override {
    std::unique_lock<std::mutex> lock(mutex_);
    asked_ = true;
    cv_.notify_all();
    cv_.wait(lock, [this] { return open_; });
    return true;
  }
  std::string_view name() const override { return "gated"; }
  void waitAsked() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return asked_; });
  }
  void open() {
    std::lock_guard<std::mutex> lock(mutex_);
    open_ = true;
    cv_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool asked_ = false;
  bool open_ = false;
};

TEST_F(ServiceTest, RestoringReportsNotServingUntilTheSessionsAreBack) {
  options_.data_dir = dir_->file("data");
  std::filesystem::create_directories(options_.data_dir);
  startServer();
  ASSERT_OK(client_->createSession("tiny", "persisted").status());
  client_.reset();
  server_->shutdown();
  server_.reset();

  const int metrics_port = freeLoopbackPort();
  ASSERT_GT(metrics_port, 0);
  options_.metrics_address = "127.0.0.1:" + std::to_string(metrics_port);
  auto gate = std::make_shared<GatedRestore>();
  server::ServiceEnvironment env;
  env.restore_policy = gate;
  auto started =
      std::async(std::launch::async, [&] { return server::Server::start(options_, env); });
  gate->waitAsked();
  Probe probe;
  for (int i = 0; i < 200 && probe.status == 0; ++i) {
    probe = getReadyz(metrics_port);
    if (probe.status == 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(probe.status, 503);
  EXPECT_EQ(probe.body, "restoring\n");
  gate->open();
  auto server = started.get();
  ASSERT_OK(server.status());
  server_ = std::move(server).value();
  EXPECT_EQ(getReadyz(metrics_port).status, 200);
}

// ------------------------------------------------------------ routing key

/// A raw stub call with the given routing key.
grpc::Status rawCreate(const std::string& address, const std::string& key,
                       const std::string& session_id, v1::SessionInfo* info) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = v1::MappingService::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  if (!key.empty()) ctx.AddMetadata("x-semmap-session", key);
  v1::CreateSessionRequest request;
  request.set_model("tiny");
  request.set_session_id(session_id);
  return stub->CreateSession(&ctx, request, info);
}

TEST_F(ServiceTest, TheClientNamesANewSessionBeforeCreatingIt) {
  startServer();
  auto a = client_->createSession("tiny");
  auto b = client_->createSession("tiny");
  ASSERT_OK(a.status());
  ASSERT_OK(b.status());
  EXPECT_TRUE(std::regex_match(a->session_id(), std::regex("s[0-9a-f]{32}"))) << a->session_id();
  EXPECT_NE(a->session_id(), b->session_id());
  EXPECT_TRUE(client::newSessionId() != client::newSessionId());
}

TEST_F(ServiceTest, TheRoutingKeyNamesAnUnnamedSessionAndMustMatchANamedOne) {
  startServer();
  v1::SessionInfo info;
  ASSERT_TRUE(rawCreate(server_->address(), "by-key", "", &info).ok());
  EXPECT_EQ(info.session_id(), "by-key");
  const grpc::Status mismatch = rawCreate(server_->address(), "key-a", "body-b", &info);
  EXPECT_EQ(mismatch.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(mismatch.error_message().find("x-semmap-session"), std::string::npos)
      << mismatch.error_message();
  // Without a key, as before: the server picks the id.
  ASSERT_TRUE(rawCreate(server_->address(), "", "", &info).ok());
  EXPECT_TRUE(std::regex_match(info.session_id(), std::regex("s[0-9a-f]{32}")));

  // A stream whose first frame names another session than its key.
  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  auto stub = v1::MappingService::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.AddMetadata("x-semmap-session", "some-other");
  auto stream = stub->StreamFrames(&ctx);
  v1::FrameRequest frame;
  frame.set_session_id("by-key");
  stream->Write(frame);
  stream->WritesDone();
  v1::FrameAck ack;
  while (stream->Read(&ack)) {}
  const grpc::Status streamed = stream->Finish();
  EXPECT_EQ(streamed.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << streamed.error_message();
  // The server is still fine.
  EXPECT_OK(client_->getSession("by-key").status());
}

TEST_F(ServiceTest, ImportWithoutAnIdIsNamedBeforeTheCall) {
  startServer();
  ASSERT_OK(client_->createSession("tiny", "source").status());
  auto bytes = client_->exportMap("source", "smap");
  ASSERT_OK(bytes.status());
  auto imported = client_->importMap(*bytes, "", "tiny");
  ASSERT_OK(imported.status());
  EXPECT_TRUE(std::regex_match(imported->session_id(), std::regex("s[0-9a-f]{32}")));
}

}  // namespace
}  // namespace semmap::testing
