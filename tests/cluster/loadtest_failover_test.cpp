// The check by hand, as an operator runs it (docs/operations.md,
// "Replicas behind a proxy"): `semmap loadtest --resume` with 30 sessions
// through the proxy spreads them over all three replicas; one replica is
// SIGKILLed mid-run; the load test resumes the cut streams on the new
// owners, reports no error and checks that no acknowledged frame is missing
// from its session.
#include <algorithm>
#include <chrono>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "cluster_fixture.h"

namespace semmap::testing {
namespace {

TEST_F(ClusterTest, LoadtestResumesThroughAKilledReplicaAndLosesNoAcknowledgedFrame) {
  startCluster();
  if (HasFatalFailure() || IsSkipped()) return;
  constexpr int kSessions = 30;
  Child load({SEMMAP_CLI_EXECUTABLE, "loadtest", "--server", proxy_address_, "--sessions",
              std::to_string(kSessions), "--rate", "4", "--warmup", "1", "--duration", "10",
              "--synth-size", "160x120", "--preload", "8", "--resume"},
             dir_->file("loadtest.log"));
  ASSERT_TRUE(load.spawned());

  // The sessions are created before the streams start: wait until all 30
  // are open, and look where they are.
  std::vector<int> open(kReplicas, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline) {
    int total = 0;
    for (int i = 0; i < kReplicas; ++i) {
      open[static_cast<std::size_t>(i)] = std::max(0, openSessions(i));
      total += open[static_cast<std::size_t>(i)];
    }
    if (total == kSessions) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  int total = 0;
  for (int n : open) total += n;
  ASSERT_EQ(total, kSessions) << "sessions per replica " << open[0] << " " << open[1] << " "
                              << open[2] << "\n"
                              << load.log();
  for (int i = 0; i < kReplicas; ++i)
    EXPECT_GT(open[static_cast<std::size_t>(i)], 0) << "replica " << i << " has no session";

  // Mid-stream: the replica with the most sessions dies.
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const int victim = static_cast<int>(std::max_element(open.begin(), open.end()) - open.begin());
  replicas_[static_cast<std::size_t>(victim)].process->kill();

  const int rc = load.waitExit(90);
  const std::string log = load.log();
  EXPECT_EQ(rc, 0) << log;
  EXPECT_NE(log.find("errors: none"), std::string::npos) << log;
  EXPECT_NE(log.find("acknowledged frames lost: 0\n"), std::string::npos) << log;
  // Every stream of the dead replica came back (a stream may be cut more
  // than once while its session moves).
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log, m, std::regex("resume: ([0-9]+) streams? resumed"))) << log;
  EXPECT_GE(std::stoi(m[1].str()), open[static_cast<std::size_t>(victim)]) << log;
}

}  // namespace
}  // namespace semmap::testing
