// TLS, mutual TLS and certificate reloading on both ports, and the safe
// listening defaults (docs/security.md). Certificates come from a throwaway
// CA made with openssl at test time (tests/testing/make_test_certs.sh).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include <sys/wait.h>

#include <gtest/gtest.h>

#include "semmap/server/auth.h"
#include "service_fixture.h"

// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen headers
// included after it.
#include <httplib.h>

namespace semmap::testing {
namespace {

namespace fs = std::filesystem;

class TlsTest : public ServiceTest {
 protected:
  void SetUp() override {
    ServiceTest::SetUp();
    certs_ = dir_->file("certs");
    makeCerts("");
    options_.tls_cert_file = certs_ + "/server.crt";
    options_.tls_key_file = certs_ + "/server.key";
    options_.tls_reload_interval_s = 1.0;
    client_options_.tls_ca_file = certs_ + "/ca.crt";
  }
  void makeCerts(const std::string& prefix) {
    const std::string cmd = std::string(SEMMAP_SOURCE_DIR) + "/tests/testing/make_test_certs.sh " +
                            certs_ + " " + prefix;
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  Result<std::unique_ptr<client::MappingClient>> connect(client::ClientOptions o) {
    o.address = server_->address();
    o.deadline_s = 5.0;
    SEMMAP_ASSIGN_OR_RETURN(auto c, client::MappingClient::connect(o));
    SEMMAP_RETURN_IF_ERROR(c->waitForReady(3.0));
    SEMMAP_RETURN_IF_ERROR(c->listModels().status());
    return c;
  }
  std::string certs_;
};

TEST_F(TlsTest, ClientsNeedTheCaAndMetricsUseTheSameCertificate) {
  startServer();
  ASSERT_OK(client_->listModels().status());
  // A plaintext client cannot talk to a TLS port.
  EXPECT_FALSE(connect({}).isOk());
  // Nor one that trusts another CA.
  makeCerts("other-");
  client::ClientOptions wrong;
  wrong.tls_ca_file = certs_ + "/other-ca.crt";
  EXPECT_FALSE(connect(wrong).isOk());

  httplib::SSLClient https("127.0.0.1", server_->metricsPort());
  https.set_ca_cert_path((certs_ + "/ca.crt").c_str());
  https.enable_server_certificate_verification(true);
  auto res = https.Get("/healthz");
  ASSERT_TRUE(res) << "HTTPS to the metrics endpoint failed: " << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 200);
  httplib::Client plain("127.0.0.1", server_->metricsPort());
  EXPECT_FALSE(plain.Get("/healthz")) << "the metrics endpoint must not answer plain HTTP";
}

TEST_F(TlsTest, MutualTlsRequiresAClientCertificate) {
  options_.tls_client_ca_file = certs_ + "/ca.crt";
  client_options_.tls_cert_file = certs_ + "/client.crt";
  client_options_.tls_key_file = certs_ + "/client.key";
  startServer();
  ASSERT_OK(client_->listModels().status());
  client::ClientOptions no_cert;
  no_cert.tls_ca_file = certs_ + "/ca.crt";
  EXPECT_FALSE(connect(no_cert).isOk());
  // A certificate from another CA is refused too.
  makeCerts("other-");
  client::ClientOptions foreign = no_cert;
  foreign.tls_cert_file = certs_ + "/other-client.crt";
  foreign.tls_key_file = certs_ + "/other-client.key";
  EXPECT_FALSE(connect(foreign).isOk());

  httplib::SSLClient with_cert("127.0.0.1", server_->metricsPort(), certs_ + "/client.crt",
                               certs_ + "/client.key");
  with_cert.set_ca_cert_path((certs_ + "/ca.crt").c_str());
  with_cert.enable_server_certificate_verification(true);
  auto ok = with_cert.Get("/healthz");
  ASSERT_TRUE(ok) << httplib::to_string(ok.error());
  EXPECT_EQ(ok->status, 200);
  httplib::SSLClient without("127.0.0.1", server_->metricsPort());
  without.set_ca_cert_path((certs_ + "/ca.crt").c_str());
  without.enable_server_certificate_verification(true);
  EXPECT_FALSE(without.Get("/healthz"));
}

TEST_F(TlsTest, ChangedCertificatesAreUsedWithoutARestart) {
  startServer();
  // Renew: a new CA and a server certificate from it replace the files.
  makeCerts("renewed-");
  fs::copy_file(certs_ + "/renewed-server.crt", options_.tls_cert_file,
                fs::copy_options::overwrite_existing);
  fs::copy_file(certs_ + "/renewed-server.key", options_.tls_key_file,
                fs::copy_options::overwrite_existing);
  client::ClientOptions renewed;
  renewed.tls_ca_file = certs_ + "/renewed-ca.crt";
  // Both ports check every tls_reload_interval_s (1 s here).
  bool grpc_ok = false;
  bool https_ok = false;
  for (int i = 0; i < 100 && !(grpc_ok && https_ok); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!grpc_ok) grpc_ok = connect(renewed).isOk();
    if (!https_ok) {
      httplib::SSLClient https("127.0.0.1", server_->metricsPort());
      https.set_ca_cert_path((certs_ + "/renewed-ca.crt").c_str());
      https.enable_server_certificate_verification(true);
      auto res = https.Get("/healthz");
      https_ok = res && res->status == 200;
    }
  }
  EXPECT_TRUE(grpc_ok) << "the gRPC port still serves the old certificate";
  EXPECT_TRUE(https_ok) << "the metrics port still serves the old certificate";
}

TEST_F(TlsTest, BadCertificateFilesFailAtStart) {
  std::ofstream(dir_->file("garbage.pem")) << "not a certificate\n";
  options_.tls_cert_file = dir_->file("garbage.pem");
  EXPECT_STATUS_CODE(server::Server::start(options_).status(), StatusCode::kInvalidArgument);
  options_.tls_cert_file = certs_ + "/server.crt";
  options_.tls_key_file = certs_ + "/client.key";  // not the certificate's key
  EXPECT_STATUS_CODE(server::Server::start(options_).status(), StatusCode::kInvalidArgument);
  options_.tls_key_file = dir_->file("missing.key");
  EXPECT_STATUS_CODE(server::Server::start(options_).status(), StatusCode::kNotFound);
}

// ---------------------------------------------------------------- tokens

constexpr const char* kAliceToken = "alice-token-0123456789abcdef";
constexpr const char* kBobToken = "bob-token-0123456789abcdef00";
constexpr const char* kAdminToken = "admin-token-0123456789abcdef";

// A server with TLS and tokens, as the issue asks to check it: tenants
// alice and bob (clients) and ops (admin).
class AuthTest : public TlsTest {
 protected:
  void SetUp() override {
    TlsTest::SetUp();
    tokens_ = dir_->file("tokens.txt");
    writeTokens(std::string(kAliceToken) + " alice\n" + kBobToken + " bob client\n" + kAdminToken +
                " ops admin  # operators\n");
    options_.auth_tokens_file = tokens_;
    client_options_.token = kAliceToken;
  }
  void writeTokens(const std::string& text) { std::ofstream(tokens_) << text; }
  std::unique_ptr<client::MappingClient> as(const std::string& token) {
    client::ClientOptions o = client_options_;
    o.token = token;
    o.address = server_->address();
    o.deadline_s = 20.0;
    auto c = client::MappingClient::connect(o);
    EXPECT_OK(c.status());
    return std::move(c).value();
  }
  Status streamInto(client::MappingClient& c, const std::string& session_id) {
    auto seq = testSequence(kFullStreamSeed, 1);
    if (!seq.isOk()) return seq.status();
    auto acks = c.streamFrames(session_id, seq->frames);
    if (!acks.isOk()) return acks.status();
    for (const auto& ack : *acks) {
      if (ack.code() != 0) return Status(StatusCode::kUnknown, ack.message());
    }
    return okStatus();
  }
  Result<httplib::Result> scrape(const std::string& token) {
    httplib::SSLClient https("127.0.0.1", server_->metricsPort());
    https.set_ca_cert_path((certs_ + "/ca.crt").c_str());
    https.enable_server_certificate_verification(true);
    httplib::Headers headers;
    if (!token.empty()) headers.emplace("Authorization", "Bearer " + token);
    return https.Get("/metrics", headers);
  }
  std::string tokens_;
};

TEST_F(AuthTest, CallsWithoutAValidTokenAreUnauthenticated) {
  startServer();
  ASSERT_OK(client_->listModels().status());
  for (const std::string& token : {std::string(), std::string("not-a-listed-token-at-all")}) {
    auto anonymous = as(token);
    EXPECT_STATUS_CODE(anonymous->listModels().status(), StatusCode::kUnauthenticated);
    EXPECT_STATUS_CODE(anonymous->createSession("tiny").status(), StatusCode::kUnauthenticated);
    EXPECT_STATUS_CODE(anonymous->listSessions().status(), StatusCode::kUnauthenticated);
    EXPECT_STATUS_CODE(streamInto(*anonymous, "x"), StatusCode::kUnauthenticated);
    EXPECT_STATUS_CODE(anonymous->exportMap("x").status(), StatusCode::kUnauthenticated);
    // The standard health service stays open (container health checks).
    auto healthy = anonymous->checkHealth("");
    ASSERT_OK(healthy.status());
    EXPECT_TRUE(*healthy);
  }
  // Scraping needs a token too, and a tenant's scrape names no session.
  auto none = scrape("");
  ASSERT_TRUE(none.isOk() && *none);
  EXPECT_EQ((*none)->status, 401);
  ASSERT_OK(client_->createSession("tiny", "robot").status());
  auto mine = scrape(kAliceToken);
  ASSERT_TRUE(mine.isOk() && *mine);
  EXPECT_EQ((*mine)->status, 200);
  EXPECT_NE((*mine)->body.find("semmap_tenant_sessions{tenant=\"alice\"} 1"), std::string::npos)
      << (*mine)->body;
  EXPECT_EQ((*mine)->body.find("robot"), std::string::npos) << (*mine)->body;
  auto all = scrape(kAdminToken);
  ASSERT_TRUE(all.isOk() && *all);
  EXPECT_NE((*all)->body.find("session=\"robot\",tenant=\"alice\""), std::string::npos)
      << (*all)->body;
}

TEST_F(AuthTest, AnotherTenantCannotSeeOrTouchASession) {
  startServer();
  auto created = client_->createSession("tiny", "robot");
  ASSERT_OK(created.status());
  ASSERT_OK(streamInto(*client_, "robot"));
  auto bob = as(kBobToken);
  EXPECT_STATUS_CODE(bob->getSession("robot").status(), StatusCode::kNotFound);
  v1::QueryObjectsRequest query;
  query.set_session_id("robot");
  EXPECT_STATUS_CODE(bob->queryObjects(query).status(), StatusCode::kNotFound);
  v1::BackProjectRequest view;
  view.set_session_id("robot");
  EXPECT_STATUS_CODE(bob->backProject(view).status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(bob->exportMap("robot").status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(streamInto(*bob, "robot"), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(bob->saveMap("robot").status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(bob->closeSession("robot").status(), StatusCode::kNotFound);
  auto listed = bob->listSessions();
  ASSERT_OK(listed.status());
  EXPECT_TRUE(listed->empty());
  // Admin-only calls.
  EXPECT_STATUS_CODE(bob->reloadModels().status(), StatusCode::kPermissionDenied);
  EXPECT_STATUS_CODE(bob->getStats().status(), StatusCode::kPermissionDenied);
  // Bob's own "robot" does not collide with alice's.
  ASSERT_OK(bob->createSession("tiny", "robot").status());
  ASSERT_OK(streamInto(*bob, "robot"));
  auto alice_info = client_->getSession("robot");
  ASSERT_OK(alice_info.status());
  EXPECT_EQ(alice_info->frames_fused(), 1u) << "bob's frame went into alice's session";
  // The admin sees both tenants' sessions.
  auto admin = as(kAdminToken);
  auto every = admin->listSessions();
  ASSERT_OK(every.status());
  ASSERT_EQ(every->size(), 2u);
  // ... and whose each one is: both are called "robot".
  std::vector<std::string> tenants;
  for (const auto& info : *every) tenants.push_back(info.tenant());
  std::sort(tenants.begin(), tenants.end());
  EXPECT_EQ(tenants, (std::vector<std::string>{"alice", "bob"}));
  EXPECT_EQ(alice_info->tenant(), "alice");
  ASSERT_OK(admin->getStats().status());
  ASSERT_OK(admin->reloadModels().status());
  // Alice's session survived all of it.
  ASSERT_OK(client_->closeSession("robot").status());
}

TEST_F(AuthTest, TokensAreReReadAndStreamsAndCallsAreLimited) {
  options_.max_streams_per_session = 1;
  options_.tenant_requests_per_s = 0.5;
  options_.tenant_burst = 20;
  startServer();
  ASSERT_OK(client_->createSession("tiny", "robot").status());
  // A second stream on the same session is refused while the first is open.
  // Acks counted in the callback: polling GetSession would spend the
  // tenant's call budget this test measures below.
  std::atomic<int> acked{0};
  auto first = client_->openStream([&](const v1::FrameAck&) { acked.fetch_add(1); });
  ASSERT_OK(first.status());
  auto seq = testSequence(kFullStreamSeed, 1);
  ASSERT_OK(seq.status());
  auto request = client::makeFrameRequest(seq->frames[0], 1, v1::LABELLING_NONE, {});
  ASSERT_OK(request.status());
  request->set_session_id("robot");
  ASSERT_OK((*first)->write(*request));
  for (int i = 0; i < 600 && acked.load() == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_EQ(acked.load(), 1) << "the first stream's frame was not acknowledged";
  const Status second = streamInto(*client_, "robot");
  EXPECT_STATUS_CODE(second, StatusCode::kResourceExhausted);
  EXPECT_NE(second.message().find("max-streams-per-session"), std::string::npos) << second;
  ASSERT_OK((*first)->finish());
  // The bucket (20 calls, refilled at 0.5/s) runs dry.
  Status limited = okStatus();
  for (int i = 0; i < 40 && limited.isOk(); ++i) limited = client_->listModels().status();
  EXPECT_STATUS_CODE(limited, StatusCode::kResourceExhausted);
  EXPECT_NE(limited.message().find("tenant-requests-per-s"), std::string::npos) << limited;
  // Other tenants have their own bucket.
  auto bob = as(kBobToken);
  EXPECT_OK(bob->listModels().status());

  // SIGHUP re-reads the file: bob's token goes, carol's comes.
  writeTokens(std::string("carol-token-0123456789abcdef carol\n") + kAdminToken + " ops admin\n");
  ASSERT_OK(server_->reloadTokens());
  EXPECT_STATUS_CODE(bob->listModels().status(), StatusCode::kUnauthenticated);
  EXPECT_OK(as("carol-token-0123456789abcdef")->listModels().status());
  // A file that does not parse keeps the previous tokens.
  writeTokens("short carol\n");
  EXPECT_STATUS_CODE(server_->reloadTokens(), StatusCode::kInvalidArgument);
  EXPECT_OK(as("carol-token-0123456789abcdef")->listModels().status());
}

TEST_F(AuthTest, OwnershipSurvivesARestart) {
  options_.data_dir = dir_->file("data");
  fs::create_directories(options_.data_dir);
  startServer();
  ASSERT_OK(client_->createSession("tiny", "robot").status());
  ASSERT_OK(streamInto(*client_, "robot"));
  ASSERT_OK(as(kBobToken)->createSession("tiny", "robot").status());
  client_.reset();
  server_->shutdown();
  server_.reset();
  startServer();
  auto alice = client_->getSession("robot");
  ASSERT_OK(alice.status());
  EXPECT_EQ(alice->frames_fused(), 1u);
  auto bob = as(kBobToken)->getSession("robot");
  ASSERT_OK(bob.status());
  EXPECT_EQ(bob->frames_fused(), 0u);
  auto mallory_view = as(kBobToken)->listSessions();
  ASSERT_OK(mallory_view.status());
  EXPECT_EQ(mallory_view->size(), 1u);
  // A closed session's id is free again for its tenant only.
  ASSERT_OK(client_->closeSession("robot").status());
  EXPECT_OK(as(kBobToken)->getSession("robot").status());
}

TEST(TokenFile, ParsesAndNeverEchoesTokens) {
  using server::TokenTable;
  auto t = TokenTable::parse("# comment\n\nabcdefghijklmnop alice\nqrstuvwxyz012345 ops admin\n",
                             "tokens");
  ASSERT_OK(t.status());
  EXPECT_EQ(t->size(), 2u);
  auto alice = t->lookup("abcdefghijklmnop");
  ASSERT_OK(alice.status());
  EXPECT_EQ(alice->tenant, "alice");
  EXPECT_FALSE(alice->isAdmin());
  auto ops = t->lookup("qrstuvwxyz012345");
  ASSERT_OK(ops.status());
  EXPECT_TRUE(ops->isAdmin());
  EXPECT_STATUS_CODE(t->lookup("abcdefghijklmno").status(), StatusCode::kUnauthenticated);
  for (const char* bad : {"shorttoken alice\n", "abcdefghijklmnop\n", "abcdefghijklmnop al/ice\n",
                          "abcdefghijklmnop alice root\n",
                          "abcdefghijklmnop alice\nabcdefghijklmnop bob\n", "# nothing\n"}) {
    auto parsed = TokenTable::parse(bad, "tokens");
    EXPECT_EQ(parsed.status().code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_EQ(parsed.status().message().find("abcdefghijklmnop"), std::string::npos)
        << parsed.status();
    EXPECT_EQ(parsed.status().message().find("shorttoken"), std::string::npos) << parsed.status();
  }
}

TEST(SafeDefaults, NonLoopbackNeedsTlsOrInsecure) {
  server::ServerOptions o;
  o.listen_address = "0.0.0.0:0";
  o.metrics_address = "";
  Status s = o.validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("--tls-cert"), std::string::npos) << s;
  EXPECT_NE(s.message().find("--auth-tokens"), std::string::npos) << s;
  EXPECT_NE(s.message().find("--insecure"), std::string::npos) << s;
  // TLS alone is not enough: anyone could still use every session.
  o.tls_cert_file = "server.crt";
  o.tls_key_file = "server.key";
  s = o.validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message().find("--tls-cert"), std::string::npos) << s;
  EXPECT_NE(s.message().find("--auth-tokens"), std::string::npos) << s;
  o.auth_tokens_file = "tokens.txt";
  EXPECT_OK(o.validate());
  o = server::ServerOptions();
  o.listen_address = "0.0.0.0:0";
  o.metrics_address = "";
  o.insecure = true;
  EXPECT_OK(o.validate());
  o.insecure = false;
  o.listen_address = "127.0.0.1:0";
  o.metrics_address = "0.0.0.0:9464";
  EXPECT_STATUS_CODE(o.validate(), StatusCode::kInvalidArgument);
  o.metrics_address = "[::1]:9464";
  EXPECT_OK(o.validate());
  o.listen_address = "localhost:0";
  EXPECT_OK(o.validate());
}

TEST(SafeDefaults, TheServerExecutableRefusesToStart) {
  const std::string cmd =
      std::string(SEMMAP_SERVER_EXECUTABLE) + " --listen 0.0.0.0:0 --metrics-listen off 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buf[512];
  while (std::fgets(buf, sizeof(buf), pipe) != nullptr) output += buf;
  const int rc = pclose(pipe);
  ASSERT_TRUE(WIFEXITED(rc)) << rc;
  EXPECT_EQ(WEXITSTATUS(rc), 2) << output;
  EXPECT_NE(output.find("--tls-cert FILE --tls-key FILE and --auth-tokens FILE"), std::string::npos)
      << output;
  EXPECT_NE(output.find("--insecure"), std::string::npos) << output;
}

}  // namespace
}  // namespace semmap::testing
