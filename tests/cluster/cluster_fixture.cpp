#include "cluster_fixture.h"
#include "testing/free_port.h"

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include "semmap/server/etcd_client.h"
#include "service_data.h"

// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen.
#include <httplib.h>

extern char** environ;

namespace semmap::testing {
namespace {

namespace fs = std::filesystem;

/// The binary on PATH (or in /usr/sbin, where Debian puts haproxy), empty
/// when there is none.
std::string findBinary(const std::string& name) {
  std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  path += ":/usr/sbin:/usr/bin:/sbin";
  std::stringstream dirs(path);
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    const std::string candidate = dir + "/" + name;
    if (access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return "";
}

bool waitFor(double timeout_s, const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000));
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return done();
}

}  // namespace

Child::Child(std::vector<std::string> args, std::string log) : log_(std::move(log)) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  if (posix_spawn(&pid, args[0].c_str(), &actions, nullptr, argv.data(), environ) == 0) pid_ = pid;
  posix_spawn_file_actions_destroy(&actions);
}

Child::~Child() {
  if (pid_ > 0 && !reaped_) {
    ::kill(pid_, SIGCONT);
    ::kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
}

bool Child::running() {
  if (pid_ <= 0 || reaped_) return false;
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) == pid_) {
    reaped_ = true;
    return false;
  }
  return true;
}

void Child::signal(int sig) {
  if (pid_ > 0 && !reaped_) ::kill(pid_, sig);
}

void Child::kill() {
  if (pid_ <= 0 || reaped_) return;
  ::kill(pid_, SIGKILL);
  waitpid(pid_, nullptr, 0);
  reaped_ = true;
}

int Child::waitExit(double timeout_s) {
  if (pid_ <= 0) return -1;
  int status = 0;
  const bool exited = waitFor(timeout_s, [&] {
    if (reaped_) return true;
    if (waitpid(pid_, &status, WNOHANG) == pid_) reaped_ = true;
    return reaped_;
  });
  if (!exited) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string Child::log() const {
  return readFileText(log_);
}

void ClusterTest::SetUp() {
  const std::string etcd = findBinary("etcd");
  const std::string haproxy = findBinary("haproxy");
  if (etcd.empty() || haproxy.empty()) {
    // .ci/run installs both: there a missing binary is a broken install,
    // not a reason to skip.
    const char* ci = std::getenv("CI");
    if (ci != nullptr && std::string(ci) == "true") {
      FAIL() << "CI=true but etcd or haproxy is missing: scripts/install-deps.sh must install "
                "etcd-server and haproxy";
    }
    GTEST_SKIP() << "the cluster tests need " << (etcd.empty() ? "etcd (etcd-server) " : "")
                 << (haproxy.empty() ? "haproxy " : "")
                 << "on PATH; scripts/install-deps.sh installs them";
  }
  dir_ = std::make_unique<TempDir>();
  model_dir_ = dir_->file("models");
  data_dir_ = dir_->file("data");
  fs::create_directories(model_dir_);
  fs::create_directories(data_dir_);
  ASSERT_OK(writeTinyForest(model_dir_ + "/tiny.forest"));
}

void ClusterTest::TearDown() {
  proxy_.reset();
  replicas_.clear();
  etcd_.reset();
  dir_.reset();
}

void ClusterTest::startCluster() {
  const int client_port = freeLoopbackPort();
  const int peer_port = freeLoopbackPort();
  etcd_url_ = std::string("http://127.0.0.1:").append(std::to_string(client_port));
  const std::string peer_url = std::string("http://127.0.0.1:").append(std::to_string(peer_port));
  etcd_ = std::make_unique<Child>(
      std::vector<std::string>{findBinary("etcd"), "--name", "test", "--data-dir",
                               dir_->file("etcd"), "--listen-client-urls", etcd_url_,
                               "--advertise-client-urls", etcd_url_, "--listen-peer-urls", peer_url,
                               "--initial-advertise-peer-urls", peer_url, "--initial-cluster",
                               "test=" + peer_url, "--log-level", "warn"},
      dir_->file("etcd.log"));
  ASSERT_TRUE(etcd_->spawned());
  auto etcd_client = server::EtcdClient::create({etcd_url_, 1.0});
  ASSERT_OK(etcd_client.status());
  ASSERT_TRUE(waitFor(20.0, [&] { return (*etcd_client)->get("/ping").isOk(); }))
      << "etcd did not answer: " << etcd_->log();

  replicas_.resize(kReplicas);
  for (int i = 0; i < kReplicas; ++i) startReplica(i);

  const int proxy_port = freeLoopbackPort();
  proxy_address_ = std::string("127.0.0.1:").append(std::to_string(proxy_port));
  std::string command = std::string("SEMMAP_PROXY_CHECK_MS=200 ") + SEMMAP_SOURCE_DIR +
                        "/scripts/cluster/haproxy-cfg.sh " + proxy_address_;
  for (const Replica& r : replicas_)
    command.append(" ").append(r.name).append("=").append(r.address).append(",").append(
        std::to_string(r.metrics_port));
  const std::string cfg = dir_->file("haproxy.cfg");
  command += " > " + cfg;
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  proxy_ = std::make_unique<Child>(
      std::vector<std::string>{findBinary("haproxy"), "-db", "-f", cfg}, dir_->file("haproxy.log"));
  ASSERT_TRUE(proxy_->spawned());
  auto c = proxyClient(5.0);
  ASSERT_TRUE(waitFor(20.0, [&] { return c->listModels().isOk(); }))
      << "the proxy does not answer: " << proxy_->log();
}

void ClusterTest::startReplica(int i) {
  Replica& r = replicas_[static_cast<std::size_t>(i)];
  r.name = std::string("r").append(std::to_string(i + 1));
  r.process = std::make_unique<Child>(
      std::vector<std::string>{SEMMAP_SERVER_EXECUTABLE,
                               "--listen",
                               "127.0.0.1:0",
                               "--metrics-listen",
                               "127.0.0.1:0",
                               "--model-dir",
                               model_dir_,
                               "--data-dir",
                               data_dir_,
                               "--etcd",
                               etcd_url_,
                               "--lease-ttl-s",
                               std::to_string(kLeaseTtlS),
                               "--threads",
                               "1",
                               "--drain-delay-s",
                               "0.5",
                               "--shutdown-grace-s",
                               "3",
                               "--fsync",
                               "no",
                               "--max-sessions",
                               "40"},
      dir_->file(std::string(r.name).append("-").append(std::to_string(++starts_)).append(".log")));
  ASSERT_TRUE(r.process->spawned());
  const std::regex serving("serving on ([0-9.]+:[0-9]+)");
  const std::regex metrics("metrics on port ([0-9]+)");
  std::smatch m;
  ASSERT_TRUE(waitFor(
      60.0, [&] { return std::regex_search(r.process->log(), serving) || !r.process->running(); }));
  const std::string log = r.process->log();
  ASSERT_TRUE(std::regex_search(log, m, serving)) << log;
  r.address = m[1];
  ASSERT_TRUE(std::regex_search(log, m, metrics)) << log;
  r.metrics_port = std::stoi(m[1]);
}

std::unique_ptr<client::MappingClient> ClusterTest::proxyClient(double deadline_s) {
  client::ClientOptions o;
  o.address = proxy_address_;
  o.deadline_s = deadline_s;
  auto c = client::MappingClient::connect(o);
  EXPECT_OK(c.status());
  return c.isOk() ? std::move(c).value() : nullptr;
}

std::unique_ptr<client::MappingClient> ClusterTest::directClient(const std::string& address) {
  client::ClientOptions o;
  o.address = address;
  o.deadline_s = 30.0;
  auto c = client::MappingClient::connect(o);
  EXPECT_OK(c.status());
  return c.isOk() ? std::move(c).value() : nullptr;
}

std::string ClusterTest::ownerOf(const std::string& session_id) {
  auto etcd = server::EtcdClient::create({etcd_url_, 2.0});
  if (!etcd.isOk()) return "";
  auto kv = (*etcd)->get("/semmap/sessions/" + session_id);
  if (!kv.isOk() || !kv->has_value()) return "";
  return (*kv)->value;
}

int ClusterTest::replicaAt(const std::string& address) const {
  for (std::size_t i = 0; i < replicas_.size(); ++i)
    if (replicas_[i].address == address) return static_cast<int>(i);
  return -1;
}

int ClusterTest::readyz(int i) {
  httplib::Client http("127.0.0.1", replicas_[static_cast<std::size_t>(i)].metrics_port);
  http.set_connection_timeout(1);
  http.set_read_timeout(1);
  auto res = http.Get("/readyz");
  return res ? res->status : 0;
}

int ClusterTest::openSessions(int i) {
  httplib::Client http("127.0.0.1", replicas_[static_cast<std::size_t>(i)].metrics_port);
  http.set_connection_timeout(1);
  http.set_read_timeout(1);
  auto res = http.Get("/metrics");
  if (!res || res->status != 200) return -1;
  // The gauge scripts/cluster.sh status prints: "semmap_sessions N".
  std::istringstream lines(res->body);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("semmap_sessions ", 0) == 0) return std::atoi(line.c_str() + 16);
  }
  return -1;
}

}  // namespace semmap::testing
