// TLS, mutual TLS and certificate reloading on both ports, and the safe
// listening defaults (docs/security.md). Certificates come from a throwaway
// CA made with openssl at test time (tests/testing/make_test_certs.sh).
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include <sys/wait.h>

#include <gtest/gtest.h>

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

TEST(SafeDefaults, NonLoopbackNeedsTlsOrInsecure) {
  server::ServerOptions o;
  o.listen_address = "0.0.0.0:0";
  o.metrics_address = "";
  Status s = o.validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("--tls-cert"), std::string::npos) << s;
  EXPECT_NE(s.message().find("--insecure"), std::string::npos) << s;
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
  const std::string cmd = std::string(SEMMAP_SERVER_EXECUTABLE) +
                          " --listen 0.0.0.0:0 --metrics-listen off > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(rc)) << rc;
  EXPECT_EQ(WEXITSTATUS(rc), 2);
}

}  // namespace
}  // namespace semmap::testing
