// Durable sessions end to end: a real semmap-server process with --data-dir
// is killed with SIGKILL right after the acknowledgement of a random frame,
// restarted, and its restored map must equal a clean run over the frames it
// kept (every acknowledged one, voxel for voxel), for every fsync policy (a
// process crash loses nothing in any of them); 16 sessions come back; disk
// faults make one session read-only while queries and other sessions go
// on; folders are checked at start. 160x120 frames and the tiny forest.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <condition_variable>
#include <fstream>
#include <mutex>
#include <random>
#include <regex>
#include <thread>

#include "semmap/map/semantic_map.h"
#include "semmap/persist/fault_file_system.h"
#include "semmap/server/service_core.h"
#include "service_fixture.h"

namespace semmap::testing {
namespace {

namespace fs = std::filesystem;

/// A semmap-server child process on a free loopback port.
class ServerProcess {
 public:
  ServerProcess(const TempDir& dir, const std::vector<std::string>& extra, int generation) {
    const std::string exe = SEMMAP_SERVER_EXECUTABLE;
    std::vector<std::string> args = {exe,   "--listen",    "127.0.0.1:0", "--metrics-listen",
                                     "off", "--log-level", "info",        "--threads",
                                     "2"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    log_ = dir.file("server-" + std::to_string(generation) + ".log");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    spawned_ = posix_spawn(&pid_, exe.c_str(), &actions, nullptr, argv.data(), environ) == 0;
    posix_spawn_file_actions_destroy(&actions);
  }
  ~ServerProcess() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }

  /// Waits for "serving on HOST:PORT" (after the restore) and connects.
  Result<std::unique_ptr<client::MappingClient>> connect() {
    if (!spawned_) return internalError("posix_spawn failed");
    const std::regex serving("serving on ([0-9.]+:[0-9]+)");
    std::smatch m;
    for (int i = 0; i < 1200; ++i) {
      const std::string text = readFileText(log_);
      if (std::regex_search(text, m, serving)) {
        client::ClientOptions co;
        co.address = m[1];
        co.deadline_s = 60.0;
        SEMMAP_ASSIGN_OR_RETURN(auto c, client::MappingClient::connect(co));
        SEMMAP_RETURN_IF_ERROR(c->waitForReady(10.0));
        return c;
      }
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        reaped_ = true;
        return internalError("server exited: " + text);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return internalError("no 'serving on' line within 60 s: " + readFileText(log_));
  }
  void killNow() {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    reaped_ = true;
  }
  /// Exit code after SIGTERM (or of a server that stopped by itself).
  int terminate() {
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    reaped_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  int waitExit() {
    int status = 0;
    waitpid(pid_, &status, 0);
    reaped_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string log() const { return readFileText(log_); }

 private:
  pid_t pid_ = 0;
  bool spawned_ = false;
  bool reaped_ = false;
  std::string log_;
};

class DurabilityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model_dir_ = dir_.file("models");
    data_dir_ = dir_.file("data");
    fs::create_directories(model_dir_);
    fs::create_directories(data_dir_);
    ASSERT_OK(writeTinyForest(model_dir_ + "/tiny.forest"));
  }
  std::vector<std::string> flags(const std::string& policy) const {
    return {"--model-dir", model_dir_, "--data-dir", data_dir_, "--fsync", policy};
  }

  TempDir dir_;
  std::string model_dir_;
  std::string data_dir_;
  int generation_ = 0;
};

Result<SemanticMap> exportedMap(client::MappingClient& c, const std::string& id) {
  SEMMAP_ASSIGN_OR_RETURN(const std::string bytes, c.exportMap(id, "smap"));
  return SemanticMap::deserialize(bytes, id);
}

v1::FrameRequest requestFor(const RgbdFrame& frame, std::size_t k, const std::string& id) {
  Result<v1::FrameRequest> r = client::makeFrameRequest(frame, k);
  EXPECT_TRUE(r.isOk()) << r.status();
  r->set_session_id(id);
  r->set_session_sequence(k + 1);
  return *r;
}

// kill -9 right after the ack of a random frame k, restart, compare.
TEST_F(DurabilityTest, KillAfterAckRestoresEveryAcknowledgedFrameExactly) {
  constexpr int kFrames = 10;
  auto seq = testSequence(411, kFrames);
  ASSERT_OK(seq.status());
  std::mt19937 rng(std::random_device{}());
  for (const std::string policy : {"always", "everysec", "no"}) {
    for (int repeat = 0; repeat < 2; ++repeat) {
      const std::size_t k = std::uniform_int_distribution<std::size_t>(1, kFrames - 1)(rng);
      SCOPED_TRACE("fsync " + policy + ", kill after the ack of frame " + std::to_string(k));
      fs::remove_all(data_dir_);
      fs::create_directories(data_dir_);
      std::size_t acked = 0;
      {
        ServerProcess server(dir_, flags(policy), ++generation_);
        auto c = server.connect();
        ASSERT_OK(c.status());
        ASSERT_OK((*c)->createSession("tiny", "s1").status());
        std::mutex mutex;
        std::condition_variable cv;
        bool killed = false;
        auto stream = (*c)->openStream([&](const v1::FrameAck& ack) {
          std::lock_guard<std::mutex> lock(mutex);
          if (killed) return;
          EXPECT_EQ(ack.code(), 0) << ack.message();
          ++acked;
          if (acked == k) {
            server.killNow();  // from the ack callback: frames after k are in flight
            killed = true;
            cv.notify_all();
          }
        });
        ASSERT_OK(stream.status());
        for (std::size_t i = 0; i < kFrames; ++i) {
          if (!(*stream)->write(requestFor(seq->frames[i], i, "s1")).isOk()) break;
          std::unique_lock<std::mutex> lock(mutex);
          if (killed) break;
        }
        std::unique_lock<std::mutex> lock(mutex);
        cv.wait_for(lock, std::chrono::seconds(120), [&] { return killed; });
        ASSERT_TRUE(killed);
        lock.unlock();
        (void)(*stream)->finish();
      }
      ServerProcess restarted(dir_, flags(policy), ++generation_);
      auto c = restarted.connect();
      ASSERT_OK(c.status());
      auto info = (*c)->getSession("s1");
      ASSERT_OK(info.status());
      // Every acknowledged frame is back; a frame in flight at the kill may
      // also be (journaled, not yet acknowledged), never half of one.
      const std::size_t kept = info->frames_fused();
      EXPECT_GE(kept, k);
      EXPECT_LE(kept, static_cast<std::size_t>(kFrames));
      EXPECT_EQ(info->last_sequence(), kept);
      EXPECT_EQ(info->model(), "tiny");
      // A clean run over the same frames, in the restarted server.
      ASSERT_OK((*c)->createSession("tiny", "clean").status());
      std::vector<RgbdFrame> prefix(seq->frames.begin(), seq->frames.begin() + kept);
      auto acks = (*c)->streamFrames("clean", prefix);
      ASSERT_OK(acks.status());
      auto restored = exportedMap(**c, "s1");
      auto clean = exportedMap(**c, "clean");
      ASSERT_OK(restored.status());
      ASSERT_OK(clean.status());
      EXPECT_GT(clean->counts().leaf_voxels, 0u);
      EXPECT_TRUE(restored->sameTree(*clean)) << "restored " << restored->counts().leaf_voxels
                                              << " leaves, clean " << clean->counts().leaf_voxels;
      // Resending everything is idempotent: the kept frames are duplicates.
      std::vector<v1::FrameAck> resent;
      {
        std::mutex mutex;
        auto stream = (*c)->openStream([&](const v1::FrameAck& ack) {
          std::lock_guard<std::mutex> lock(mutex);
          resent.push_back(ack);
        });
        ASSERT_OK(stream.status());
        for (std::size_t i = 0; i < kFrames; ++i)
          ASSERT_OK((*stream)->write(requestFor(seq->frames[i], i, "s1")));
        ASSERT_OK((*stream)->finish());
      }
      ASSERT_EQ(resent.size(), static_cast<std::size_t>(kFrames));
      for (std::size_t i = 0; i < kFrames; ++i) {
        EXPECT_EQ(resent[i].duplicate(), i < kept) << "frame " << i;
        EXPECT_EQ(resent[i].fused(), i >= kept) << "frame " << i;
      }
      auto after = (*c)->getSession("s1");
      ASSERT_OK(after.status());
      EXPECT_EQ(after->frames_fused(), static_cast<std::uint64_t>(kFrames));
      restarted.killNow();
    }
  }
}

TEST_F(DurabilityTest, SixteenSessionsComeBackAfterAKill) {
  auto seq = testSequence(412, 3);
  ASSERT_OK(seq.status());
  {
    ServerProcess server(dir_, flags("everysec"), ++generation_);
    auto c = server.connect();
    ASSERT_OK(c.status());
    for (int i = 0; i < 16; ++i) {
      const std::string id = "robot-" + std::to_string(i);
      ASSERT_OK((*c)->createSession("tiny", id, {}, 1 + i % 2).status());
      std::vector<RgbdFrame> frames(seq->frames.begin(), seq->frames.begin() + 1 + i % 3);
      ASSERT_OK((*c)->streamFrames(id, frames).status());
    }
    server.killNow();
  }
  ServerProcess restarted(dir_, flags("everysec"), ++generation_);
  auto c = restarted.connect();
  ASSERT_OK(c.status());
  auto sessions = (*c)->listSessions();
  ASSERT_OK(sessions.status());
  ASSERT_EQ(sessions->size(), 16u);
  for (const v1::SessionInfo& s : *sessions) {
    const int i = std::stoi(s.session_id().substr(6));
    EXPECT_EQ(s.frames_fused(), static_cast<std::uint64_t>(1 + i % 3)) << s.session_id();
    EXPECT_EQ(s.label_stride(), static_cast<std::uint32_t>(1 + i % 2)) << s.session_id();
    EXPECT_TRUE(s.persisted());
    EXPECT_GT(s.voxels(), 0u);
  }
  EXPECT_NE(restarted.log().find("restore: 16 of 16 sessions"), std::string::npos)
      << restarted.log();
  // A clean shutdown snapshots everything; the next start replays nothing.
  EXPECT_EQ(restarted.terminate(), 0);
  ServerProcess third(dir_, flags("everysec"), ++generation_);
  ASSERT_OK(third.connect().status());
  EXPECT_NE(third.log().find("0 replayed from the journal"), std::string::npos) << third.log();
  EXPECT_EQ(third.log().find("1 replayed from the journal"), std::string::npos) << third.log();
}

TEST_F(DurabilityTest, MissingFoldersAreStartUpErrorsNamingThePath) {
  for (const std::string flag : {"--map-dir", "--data-dir"}) {
    const std::string missing = dir_.file("no-such-" + flag.substr(2));
    ServerProcess server(dir_, {"--model-dir", model_dir_, flag, missing}, ++generation_);
    EXPECT_EQ(server.waitExit(), 1) << flag;
    EXPECT_NE(server.log().find(missing), std::string::npos) << server.log();
    EXPECT_NE(server.log().find("does not exist"), std::string::npos) << server.log();
  }
}

// In-process, through the fault-injecting file layer.
class DiskFaultTest : public ServiceTest {
 protected:
  void SetUp() override {
    ServiceTest::SetUp();
    options_.data_dir = dir_->file("data");
    fs::create_directories(options_.data_dir);
    options_.fsync_policy = persist::FsyncPolicy::kAlways;
  }
  void startWith(std::shared_ptr<persist::FaultInjectingFileSystem> fs) {
    server::ServiceEnvironment env;
    env.file_system = std::move(fs);
    auto server = server::Server::start(options_, env);
    ASSERT_OK(server.status());
    server_ = std::move(server).value();
    client::ClientOptions co;
    co.address = server_->address();
    co.deadline_s = 60.0;
    auto c = client::MappingClient::connect(co);
    ASSERT_OK(c.status());
    client_ = std::move(c).value();
  }
};

TEST_F(DiskFaultTest, AFullDiskMakesOneSessionReadOnlyAndNothingAcknowledgedIsLost) {
  auto fault_fs = std::make_shared<persist::FaultInjectingFileSystem>();
  startWith(fault_fs);
  auto seq = testSequence(413, 4);
  ASSERT_OK(seq.status());
  ASSERT_OK(client_->createSession("tiny", "victim").status());
  ASSERT_OK(client_->createSession("tiny", "bystander").status());
  std::vector<RgbdFrame> first(seq->frames.begin(), seq->frames.begin() + 2);
  ASSERT_OK(client_->streamFrames("victim", first).status());

  persist::FaultPlan plan;
  plan.write_budget_bytes = 100;  // the next record does not fit
  plan.path_contains = "/victim/";
  fault_fs->setFaults(plan);
  std::vector<RgbdFrame> rest(seq->frames.begin() + 2, seq->frames.end());
  auto acks = client_->streamFrames("victim", rest);
  ASSERT_OK(acks.status());
  ASSERT_EQ(acks->size(), 2u);
  for (const v1::FrameAck& ack : *acks) {
    EXPECT_EQ(ack.code(), static_cast<int>(StatusCode::kResourceExhausted)) << ack.message();
    EXPECT_FALSE(ack.fused());
    EXPECT_NE(ack.message().find("journal.smj"), std::string::npos) << ack.message();
    EXPECT_NE(ack.message().find("No space left on device"), std::string::npos) << ack.message();
  }
  auto info = client_->getSession("victim");
  ASSERT_OK(info.status());
  EXPECT_TRUE(info->read_only());
  EXPECT_EQ(info->frames_fused(), 2u);
  EXPECT_NE(info->persistence_error().find("No space left"), std::string::npos);
  // Queries still work; the other session carries on.
  v1::QueryObjectsRequest q;
  q.set_session_id("victim");
  q.mutable_histogram()->mutable_box_w()->mutable_min()->set_x(-10);
  q.mutable_histogram()->mutable_box_w()->mutable_min()->set_y(-10);
  q.mutable_histogram()->mutable_box_w()->mutable_min()->set_z(-10);
  q.mutable_histogram()->mutable_box_w()->mutable_max()->set_x(10);
  q.mutable_histogram()->mutable_box_w()->mutable_max()->set_y(10);
  q.mutable_histogram()->mutable_box_w()->mutable_max()->set_z(10);
  EXPECT_OK(client_->queryObjects(q).status());
  auto other = client_->streamFrames("bystander", first);
  ASSERT_OK(other.status());
  for (const v1::FrameAck& ack : *other) EXPECT_TRUE(ack.fused()) << ack.message();

  // An I/O error on the other session: UNAVAILABLE with the errno text.
  persist::FaultPlan io;
  io.fail_sync = true;
  io.path_contains = "/bystander/";
  fault_fs->setFaults(io);
  auto failed = client_->streamFrames("bystander", rest);
  ASSERT_OK(failed.status());
  EXPECT_EQ(failed->front().code(), static_cast<int>(StatusCode::kUnavailable));
  EXPECT_NE(failed->front().message().find("Input/output error"), std::string::npos);

  // Space back: SaveMap's snapshot makes the session writable again.
  fault_fs->clearFaults();
  ASSERT_OK(client_->saveMap("victim", "victim.smap").status());
  auto healed = client_->getSession("victim");
  EXPECT_FALSE(healed->read_only());
  ASSERT_OK(client_->streamFrames("victim", rest).status());
  EXPECT_EQ(client_->getSession("victim")->frames_fused(), 4u);

  // Everything acknowledged survives a restart.
  client_.reset();
  server_->shutdown();
  server_.reset();
  startServer();
  EXPECT_EQ(client_->getSession("victim")->frames_fused(), 4u);
  EXPECT_EQ(client_->getSession("bystander")->frames_fused(), 2u);
}

TEST_F(DiskFaultTest, IdleSessionsAreUnloadedAndComeBackOnTheNextCall) {
  options_.session_idle_timeout_s = 0.3;
  startServer();
  auto seq = testSequence(414, 2);
  ASSERT_OK(seq.status());
  ASSERT_OK(client_->createSession("tiny", "sleepy").status());
  ASSERT_OK(client_->streamFrames("sleepy", seq->frames).status());
  const std::string before = *client_->exportMap("sleepy", "smap");
  bool unloaded = false;
  for (int i = 0; i < 200 && !unloaded; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    unloaded = client_->listSessions()->empty();
  }
  ASSERT_TRUE(unloaded);
  EXPECT_TRUE(fs::exists(options_.data_dir + "/sessions/sleepy/snapshot.smsnap"));
  auto info = client_->getSession("sleepy");  // loads it back
  ASSERT_OK(info.status());
  EXPECT_EQ(info->frames_fused(), 2u);
  EXPECT_EQ(*client_->exportMap("sleepy", "smap"), before);
  // Closing deletes its files.
  ASSERT_OK(client_->closeSession("sleepy").status());
  EXPECT_FALSE(fs::exists(options_.data_dir + "/sessions/sleepy"));
  EXPECT_EQ(client_->getSession("sleepy").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace semmap::testing
