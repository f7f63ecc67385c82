#include "tls.h"

#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <grpcpp/security/server_credentials.h>
#include <grpcpp/security/tls_certificate_provider.h>
#include <grpcpp/security/tls_credentials_options.h>
#include <spdlog/spdlog.h>

namespace semmap::server {

// One certificate chain and its key, owned (freed with the last user).
struct MetricsTls::Pair {
  std::vector<X509*> chain;  // leaf first
  EVP_PKEY* key = nullptr;
  ~Pair() {
    for (X509* c : chain) X509_free(c);
    EVP_PKEY_free(key);
  }
};

namespace {

Result<std::string> readFile(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return notFoundError(std::string(what) + " " + path + " cannot be read");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

std::string opensslError() {
  const unsigned long e = ERR_get_error();
  char buf[256];
  ERR_error_string_n(e, buf, sizeof(buf));
  ERR_clear_error();
  return buf;
}

// Loads and checks a certificate chain and the key that belongs to it.
Result<std::shared_ptr<const MetricsTls::Pair>> loadPair(const std::string& cert_file,
                                                         const std::string& key_file) {
  SEMMAP_ASSIGN_OR_RETURN(const std::string cert_pem, readFile(cert_file, "--tls-cert"));
  SEMMAP_ASSIGN_OR_RETURN(const std::string key_pem, readFile(key_file, "--tls-key"));
  auto pair = std::make_shared<MetricsTls::Pair>();
  {
    BIO* bio = BIO_new_mem_buf(cert_pem.data(), static_cast<int>(cert_pem.size()));
    while (X509* c = PEM_read_bio_X509(bio, nullptr, nullptr, nullptr)) pair->chain.push_back(c);
    BIO_free(bio);
    ERR_clear_error();  // the end of the PEM stream is reported as an error
  }
  if (pair->chain.empty()) {
    return invalidArgumentError("--tls-cert " + cert_file + " holds no PEM certificate");
  }
  {
    BIO* bio = BIO_new_mem_buf(key_pem.data(), static_cast<int>(key_pem.size()));
    pair->key = PEM_read_bio_PrivateKey(bio, nullptr, nullptr, nullptr);
    BIO_free(bio);
  }
  if (pair->key == nullptr) {
    ERR_clear_error();
    return invalidArgumentError("--tls-key " + key_file + " holds no PEM private key");
  }
  if (X509_check_private_key(pair->chain.front(), pair->key) != 1) {
    ERR_clear_error();
    return invalidArgumentError("--tls-key " + key_file +
                                " does not belong to the certificate in " + cert_file);
  }
  return std::shared_ptr<const MetricsTls::Pair>(std::move(pair));
}

std::string fileStamp(const std::string& path) {
  std::error_code ec;
  const auto t = std::filesystem::last_write_time(path, ec);
  const auto size = std::filesystem::file_size(path, ec);
  return std::to_string(t.time_since_epoch().count()) + "/" + std::to_string(size);
}

}  // namespace

Status checkTlsFiles(const ServerOptions& options) {
  if (!options.tlsEnabled()) return okStatus();
  SEMMAP_RETURN_IF_ERROR(loadPair(options.tls_cert_file, options.tls_key_file).status());
  if (!options.tls_client_ca_file.empty()) {
    SEMMAP_ASSIGN_OR_RETURN(const std::string ca,
                            readFile(options.tls_client_ca_file, "--tls-client-ca"));
    BIO* bio = BIO_new_mem_buf(ca.data(), static_cast<int>(ca.size()));
    X509* c = PEM_read_bio_X509(bio, nullptr, nullptr, nullptr);
    BIO_free(bio);
    ERR_clear_error();
    if (c == nullptr) {
      return invalidArgumentError("--tls-client-ca " + options.tls_client_ca_file +
                                  " holds no PEM certificate");
    }
    X509_free(c);
  }
  return okStatus();
}

std::shared_ptr<grpc::ServerCredentials> grpcServerCredentials(const ServerOptions& options) {
  if (!options.tlsEnabled()) return grpc::InsecureServerCredentials();
  const auto interval = static_cast<unsigned>(options.tls_reload_interval_s);
  auto provider = std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
      options.tls_key_file, options.tls_cert_file, options.tls_client_ca_file, interval);
  grpc::experimental::TlsServerCredentialsOptions tls(provider);
  tls.watch_identity_key_cert_pairs();
  if (options.tls_client_ca_file.empty()) {
    tls.set_cert_request_type(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  } else {
    tls.watch_root_certs();
    tls.set_cert_request_type(GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  }
  return grpc::experimental::TlsServerCredentials(tls);
}

Result<std::unique_ptr<MetricsTls>> MetricsTls::create(const ServerOptions& options) {
  std::unique_ptr<MetricsTls> tls(new MetricsTls());
  tls->cert_file_ = options.tls_cert_file;
  tls->key_file_ = options.tls_key_file;
  tls->client_ca_file_ = options.tls_client_ca_file;
  tls->interval_s_ = options.tls_reload_interval_s;
  SEMMAP_ASSIGN_OR_RETURN(tls->pair_, loadPair(tls->cert_file_, tls->key_file_));
  tls->watcher_ = std::thread([t = tls.get()] { t->watch(); });
  return tls;
}

MetricsTls::~MetricsTls() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (watcher_.joinable()) watcher_.join();
}

void MetricsTls::watch() {
  std::string stamp = fileStamp(cert_file_) + "|" + fileStamp(key_file_);
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    cv_.wait_for(lock, std::chrono::duration<double>(interval_s_), [this] { return stop_; });
    if (stop_) break;
    const std::string now = fileStamp(cert_file_) + "|" + fileStamp(key_file_);
    if (now == stamp) continue;
    lock.unlock();
    auto fresh = loadPair(cert_file_, key_file_);
    lock.lock();
    if (!fresh.isOk()) {
      // Half-written files (cert renewed, key not yet): try again next time.
      spdlog::warn("[tls] metrics certificate not reloaded: {}", fresh.status().toString());
      continue;
    }
    stamp = now;
    pair_ = std::move(fresh).value();
    reloads_.fetch_add(1);
    spdlog::info("[tls] metrics certificate reloaded from {}", cert_file_);
  }
}

int MetricsTls::certCallback(SSL* ssl, void* self_ptr) {
  auto* self = static_cast<MetricsTls*>(self_ptr);
  std::shared_ptr<const Pair> pair;
  {
    std::lock_guard<std::mutex> lock(self->mutex_);
    pair = self->pair_;
  }
  if (!pair || SSL_use_certificate(ssl, pair->chain.front()) != 1 ||
      SSL_use_PrivateKey(ssl, pair->key) != 1) {
    return 0;
  }
  SSL_clear_chain_certs(ssl);
  for (std::size_t i = 1; i < pair->chain.size(); ++i) {
    if (SSL_add1_chain_cert(ssl, pair->chain[i]) != 1) return 0;
  }
  return 1;
}

bool MetricsTls::setup(SSL_CTX& ctx) {
  SSL_CTX_set_min_proto_version(&ctx, TLS1_2_VERSION);
  SSL_CTX_set_cert_cb(&ctx, &MetricsTls::certCallback, this);
  if (!client_ca_file_.empty()) {
    if (SSL_CTX_load_verify_locations(&ctx, client_ca_file_.c_str(), nullptr) != 1) {
      spdlog::error("[tls] cannot load --tls-client-ca {}: {}", client_ca_file_, opensslError());
      return false;
    }
    SSL_CTX_set_verify(&ctx, SSL_VERIFY_PEER | SSL_VERIFY_FAIL_IF_NO_PEER_CERT, nullptr);
  }
  return true;
}

}  // namespace semmap::server
