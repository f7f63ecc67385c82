#pragma once

// A semmap cluster on loopback for the tests: a real etcd, three real
// semmap-server replicas sharing one data folder, and a real HAProxy
// configured by scripts/cluster/haproxy-cfg.sh (the generator
// scripts/cluster.sh uses), all on free ports, in a temporary folder.
// Without the etcd or haproxy binaries the tests skip, saying which is
// missing; under CI=true (.ci/run, which installs both) they fail instead.

#include <sys/types.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "lib/mapping_client.h"
#include "testing/test_util.h"

namespace semmap::testing {

/// A child process with its output in a log file.
class Child {
 public:
  Child(std::vector<std::string> args, std::string log);
  ~Child();  ///< SIGKILL if still running
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  bool spawned() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  bool running();
  void signal(int sig);
  /// SIGKILL and reap.
  void kill();
  /// Waits for the exit; the exit code, -1 when killed by a signal or timed out.
  int waitExit(double timeout_s);
  std::string log() const;
  const std::string& logPath() const { return log_; }

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
  std::string log_;
};

struct Replica {
  std::string name;
  std::unique_ptr<Child> process;
  std::string address;  ///< gRPC, 127.0.0.1:port
  int metrics_port = 0;
};

class ClusterTest : public ::testing::Test {
 protected:
  static constexpr int kReplicas = 3;
  static constexpr int kLeaseTtlS = 3;

  void SetUp() override;
  void TearDown() override;

  /// etcd, the replicas, the proxy; fails the test on error.
  void startCluster();
  /// Starts replica i (0-based) again after it stopped (same name, new port).
  void startReplica(int i);
  /// A client through the proxy.
  std::unique_ptr<client::MappingClient> proxyClient(double deadline_s = 30.0);
  /// A client straight to one replica.
  std::unique_ptr<client::MappingClient> directClient(const std::string& address);
  /// The address of the replica owning `session_id` in etcd, empty if none.
  std::string ownerOf(const std::string& session_id);
  /// Index of the replica at `address`, -1 if none.
  int replicaAt(const std::string& address) const;
  /// GET /readyz of a replica: the HTTP status, 0 without an answer.
  int readyz(int i);
  /// Replica i's open sessions (its semmap_sessions gauge), -1 without an answer.
  int openSessions(int i);

  std::unique_ptr<TempDir> dir_;
  std::string model_dir_;
  std::string data_dir_;
  std::string etcd_url_;
  std::unique_ptr<Child> etcd_;
  std::vector<Replica> replicas_;
  std::unique_ptr<Child> proxy_;
  std::string proxy_address_;
  int starts_ = 0;  ///< replica starts, for distinct log names
};

}  // namespace semmap::testing
