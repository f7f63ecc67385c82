// The cluster end to end on loopback (docs/operations.md, "Replicas behind
// a proxy"): etcd, HAProxy and three semmap-server replicas sharing one data
// folder, 160x120 frames and the tiny forest.
//
//   SIGKILL  30 sessions stream through the proxy; the replica owning most
//            of them is killed mid-stream; every session resumes from its
//            last fused frame on the new owner, loses no acknowledged frame,
//            counts none twice, and its map equals a single server's run of
//            the same frames; LabelBatch keeps answering meanwhile
//   SIGTERM  a replica drains: NOT_SERVING, its streams end, its sessions
//            are snapshotted and their leases released, exit 0; the
//            sessions go on elsewhere without waiting for a lease to expire
//   SIGSTOP  a replica stalls past its lease; another takes its session
//            over; woken up (SIGCONT) it writes the session no more and
//            answers UNAVAILABLE naming the new owner (status details too)
#include <signal.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "cluster_fixture.h"
#include "semmap/map/semantic_map.h"
#include "semmap/persist/journal.h"
#include "semmap/server/server.h"
#include "semmap/v1/cluster.pb.h"
#include "semmap/v1/mapping_service.grpc.pb.h"
#include "service_data.h"

namespace semmap::testing {
namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

v1::FrameRequest frameRequest(const RgbdFrame& frame, std::size_t k, const std::string& id) {
  auto r = client::makeFrameRequest(frame, k);
  EXPECT_OK(r.status());
  v1::FrameRequest out = r.isOk() ? *r : v1::FrameRequest();
  out.set_session_id(id);
  out.set_session_sequence(k + 1);
  return out;
}

/// One session's run through the proxy, resumed after every failure.
struct SessionRun {
  std::string id;
  std::uint64_t max_acked = 0;  ///< highest session sequence acknowledged OK
  int resumes = 0;
  /// Sequences acknowledged OK that a later owner did not have (must stay 0).
  std::uint64_t lost = 0;
  std::string error;
  std::string first_ack_after_resume_from;  ///< unused marker for the log
  Clock::time_point first_ack_after_resume{};
};

/// Streams `frames` into `run.id` (session sequence k+1 for frame k) until
/// the session has all of them. After a failure it asks the session where
/// it is (the new owner restores it on that first call) and resends from
/// there. `on_ack` sees every OK ack.
void streamResumable(client::MappingClient& c, const std::vector<RgbdFrame>& frames,
                     SessionRun& run, const std::function<void(const v1::FrameAck&)>& on_ack,
                     double budget_s,
                     std::chrono::milliseconds pace = std::chrono::milliseconds(0)) {
  const auto start = Clock::now();
  bool resuming = false;
  while (secondsSince(start) < budget_s) {
    auto info = c.getSession(run.id);
    if (!info.isOk()) {
      if (info.status().code() != StatusCode::kUnavailable &&
          info.status().code() != StatusCode::kDeadlineExceeded) {
        run.error = info.status().toString();
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    const std::uint64_t fused = info->last_sequence();
    if (fused < run.max_acked) run.lost += run.max_acked - fused;
    if (fused >= frames.size()) return;
    std::mutex mutex;
    bool first = true;
    auto stream = c.openStream(
        [&](const v1::FrameAck& ack) {
          if (ack.code() != 0) return;
          std::lock_guard<std::mutex> lock(mutex);
          if (first && resuming) run.first_ack_after_resume = Clock::now();
          first = false;
          run.max_acked = std::max(run.max_acked, ack.session_sequence());
          if (on_ack) on_ack(ack);
        },
        run.id);
    if (!stream.isOk()) continue;
    for (std::size_t k = fused; k < frames.size(); ++k) {
      if (!(*stream)->write(frameRequest(frames[k], k, run.id)).isOk()) break;
      if (pace.count() > 0) std::this_thread::sleep_for(pace);
    }
    const Status finished = (*stream)->finish();
    if (!finished.isOk()) {
      ++run.resumes;
      resuming = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  run.error = std::string("not finished within ").append(std::to_string(budget_s)).append(" s");
}

/// The map a single server builds from `frames`, as SemanticMap.
Result<SemanticMap> singleServerMap(const std::string& model_dir,
                                    const std::vector<RgbdFrame>& frames) {
  server::ServerOptions o;
  o.listen_address = "127.0.0.1:0";
  o.metrics_address = "";
  o.model_dir = model_dir;
  o.threads = 1;
  o.log_level = "warn";
  SEMMAP_ASSIGN_OR_RETURN(auto server, server::Server::start(o));
  client::ClientOptions co;
  co.address = server->address();
  SEMMAP_ASSIGN_OR_RETURN(auto c, client::MappingClient::connect(co));
  SEMMAP_RETURN_IF_ERROR(c->createSession("tiny", "reference").status());
  SEMMAP_RETURN_IF_ERROR(c->streamFrames("reference", frames).status());
  SEMMAP_ASSIGN_OR_RETURN(const std::string bytes, c->exportMap("reference", "smap"));
  server->shutdown();
  return SemanticMap::deserialize(bytes, "reference");
}

/// Scene `seed`'s `frames` frames (testSequence) and the map a single server
/// builds from them: what a session streaming them must end with.
struct ReferenceRun {
  TestSequence seq;
  SemanticMap map;
};
Result<ReferenceRun> referenceRun(const std::string& model_dir, std::uint64_t seed, int frames) {
  SEMMAP_ASSIGN_OR_RETURN(TestSequence seq, testSequence(seed, frames));
  SEMMAP_ASSIGN_OR_RETURN(SemanticMap map, singleServerMap(model_dir, seq.frames));
  return ReferenceRun{std::move(seq), std::move(map)};
}

/// `call()` again while it is UNAVAILABLE (a session on its way to the
/// replica the proxy now routes it to: lease expiry, hand-over), up to 20 s.
template <typename F>
auto retrying(F&& call) {
  const auto start = Clock::now();
  auto result = call();
  while (!result.isOk() && result.status().code() == StatusCode::kUnavailable &&
         secondsSince(start) < 20.0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    result = call();
  }
  return result;
}

Result<SemanticMap> exported(client::MappingClient& c, const std::string& id) {
  SEMMAP_ASSIGN_OR_RETURN(const std::string bytes,
                          retrying([&] { return c.exportMap(id, "smap"); }));
  return SemanticMap::deserialize(bytes, id);
}

/// `n` sessions of the tiny model, created through `c`.
Result<std::vector<SessionRun>> createSessions(client::MappingClient& c, int n) {
  std::vector<SessionRun> runs(static_cast<std::size_t>(n));
  for (SessionRun& run : runs) {
    SEMMAP_ASSIGN_OR_RETURN(const auto created, c.createSession("tiny"));
    run.id = created.session_id();
  }
  return runs;
}

/// Which replica owned each session in etcd when the test looked (-1: no
/// owner), in the order of the runs.
struct Placement {
  std::vector<std::pair<std::string, int>> owners;  ///< (session id, replica)
  std::map<int, int> sessions_per_replica;

  /// The replica owning the most sessions; the lowest index among equals, 0
  /// when none owns any.
  int busiest() const {
    int busiest = 0, most = 0;
    if (const auto it = sessions_per_replica.find(0); it != sessions_per_replica.end())
      most = it->second;
    for (const auto& [replica, n] : sessions_per_replica) {
      if (replica >= 0 && n > most) {
        busiest = replica;
        most = n;
      }
    }
    return busiest;
  }
  int sessionsOn(int replica) const {
    const auto it = sessions_per_replica.find(replica);
    return it == sessions_per_replica.end() ? 0 : it->second;
  }
  std::vector<std::string> idsOn(int replica) const {
    std::vector<std::string> ids;
    for (const auto& [id, owner] : owners)
      if (owner == replica) ids.push_back(id);
    return ids;
  }
};

/// The placement of `runs`, with `replica_of` the replica owning a session.
Placement placementOf(const std::vector<SessionRun>& runs,
                      const std::function<int(const std::string&)>& replica_of) {
  Placement placement;
  for (const SessionRun& run : runs) {
    const int replica = replica_of(run.id);
    placement.owners.emplace_back(run.id, replica);
    ++placement.sessions_per_replica[replica];
  }
  return placement;
}

/// One thread per run, each streaming `frames` into its session through a
/// client of its own from `connect` (streamResumable); the caller joins
/// them. `on_ack` is called from every thread.
std::vector<std::thread> startStreams(
    std::vector<SessionRun>& runs, const std::vector<RgbdFrame>& frames,
    std::function<void(const v1::FrameAck&)> on_ack, double budget_s,
    std::chrono::milliseconds pace,
    std::function<std::unique_ptr<client::MappingClient>()> connect) {
  std::vector<std::thread> streams;
  for (SessionRun& run : runs) {
    streams.emplace_back([&frames, on_ack, connect, budget_s, pace, run_ptr = &run] {
      auto sc = connect();
      streamResumable(*sc, frames, *run_ptr, on_ack, budget_s, pace);
    });
  }
  return streams;
}

/// An on_ack for startStreams and streamResumable: sends `sig` to `target`
/// when the `at`-th ack over all streams arrives, and records when. Safe to
/// call from every stream thread; it must outlive the streams.
class SignalAtAck {
 public:
  SignalAtAck(Child& target, int sig, int at) : target_(target), sig_(sig), at_(at) {}

  std::function<void(const v1::FrameAck&)> callback() {
    return [this](const v1::FrameAck&) {
      if (acks_.fetch_add(1) + 1 == at_) {
        target_.signal(sig_);
        time_ = Clock::now();
        sent_.store(true);
      }
    };
  }
  bool sent() const { return sent_.load(); }
  /// When the signal was sent; read it once sent() (or after the streams).
  Clock::time_point time() const { return time_; }

 private:
  Child& target_;
  const int sig_;
  const int at_;
  std::atomic<int> acks_{0};
  std::atomic<bool> sent_{false};
  Clock::time_point time_{};
};

/// Sessions created through the proxy, where etcd placed them, and the
/// replica owning the most of them (the one a test stops) with its sessions.
struct PlacedSessions {
  std::vector<SessionRun> runs;
  Placement placement;
  int victim = 0;  ///< placement.busiest()
  std::vector<std::string> victims;
};

/// `n` sessions of the tiny model created through `c`, placed by
/// `replica_of` (the replica owning a session).
Result<PlacedSessions> createPlacedSessions(
    client::MappingClient& c, int n, const std::function<int(const std::string&)>& replica_of) {
  PlacedSessions placed;
  SEMMAP_ASSIGN_OR_RETURN(placed.runs, createSessions(c, n));
  placed.placement = placementOf(placed.runs, replica_of);
  placed.victim = placed.placement.busiest();
  placed.victims = placed.placement.idsOn(placed.victim);
  return placed;
}

/// `run`'s session, asked through `c` (retrying) once its stream is done.
/// Expects the stream to have ended without an error or a lost acknowledged
/// frame, and the session to have fused its `frames` frames, each once.
Result<v1::SessionInfo> finishedSession(client::MappingClient& c, const SessionRun& run,
                                        int frames) {
  EXPECT_TRUE(run.error.empty()) << run.error;
  EXPECT_EQ(run.lost, 0u) << "acknowledged frames lost";
  auto info = retrying([&] { return c.getSession(run.id); });
  if (info.isOk()) {
    EXPECT_EQ(info->frames_fused(), static_cast<std::uint64_t>(frames)) << "a frame counted twice";
  }
  return info;
}

/// Expects session `id`'s map, exported through `c`, to be `reference`.
void expectSameMap(client::MappingClient& c, const std::string& id, const SemanticMap& reference) {
  auto map = exported(c, id);
  ASSERT_OK(map.status());
  EXPECT_TRUE(map->sameTree(reference))
      << map->counts().leaf_voxels << " leaves against " << reference.counts().leaf_voxels;
}

/// The longest time from `since` to the first ack after a resume among the
/// runs of the sessions `ids`, seconds (0 when none of them resumed).
double slowestResume(const std::vector<SessionRun>& runs, const std::vector<std::string>& ids,
                     Clock::time_point since) {
  double slowest = 0;
  for (const SessionRun& run : runs) {
    if (run.first_ack_after_resume.time_since_epoch().count() != 0 &&
        std::find(ids.begin(), ids.end(), run.id) != ids.end()) {
      slowest = std::max(slowest,
                         std::chrono::duration<double>(run.first_ack_after_resume - since).count());
    }
  }
  return slowest;
}

TEST_F(ClusterTest, AKilledReplicaLosesNoAcknowledgedFrame) {
  constexpr int kSessions = 30;
  constexpr int kFrames = 8;
  startCluster();
  auto reference = referenceRun(model_dir_, 421, kFrames);
  ASSERT_OK(reference.status());

  auto c = proxyClient();
  auto placed = createPlacedSessions(
      *c, kSessions, [this](const std::string& id) { return replicaAt(ownerOf(id)); });
  ASSERT_OK(placed.status());
  auto& [runs, placement, victim, victims] = *placed;
  // Consistent hashing spread the sessions: each replica owns some.
  EXPECT_EQ(placement.sessionsOn(-1), 0) << "every session has an owner in etcd";
  for (int i = 0; i < kReplicas; ++i)
    EXPECT_GT(placement.sessionsOn(i), 0) << "replica " << i << " owns none";

  // Batch labelling throughout, round-robin through the proxy.
  std::atomic<bool> stop_batches{false};
  std::atomic<int> batches_ok_after_kill{0};
  std::atomic<int> batch_other_errors{0};
  // The victim is killed once a third of all frames are acknowledged.
  SignalAtAck kill(*replicas_[static_cast<std::size_t>(victim)].process, SIGKILL,
                   kSessions * kFrames / 3);
  std::string batch_error;
  std::thread batches([&] {
    auto bc = proxyClient();
    v1::LabelBatchRequest request;
    request.set_model("tiny");
    for (int k = 0; k < 2; ++k) {
      auto r = client::makeFrameRequest(reference->seq.frames[static_cast<std::size_t>(k)], k);
      ASSERT_OK(r.status());
      *request.add_frames() = r->frame();
    }
    while (!stop_batches.load()) {
      const bool after = kill.sent();
      auto labelled = bc->labelBatch(request);
      // A call on the killed replica fails as a transport failure: UNAVAILABLE,
      // or, when HAProxy resets the stream it was relaying, UNKNOWN "Stream
      // removed" (gRPC's status for a reset stream). A client retries
      // either; anything else is an error of the service.
      const bool transport =
          !labelled.isOk() &&
          (labelled.status().code() == StatusCode::kUnavailable ||
           (labelled.status().code() == StatusCode::kUnknown &&
            labelled.status().message().find("Stream removed") != std::string::npos));
      if (labelled.isOk()) {
        if (after) batches_ok_after_kill.fetch_add(1);
      } else if (!transport) {
        batch_other_errors.fetch_add(1);
        batch_error = labelled.status().toString();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });

  const auto started = Clock::now();
  std::vector<std::thread> streams =
      startStreams(runs, reference->seq.frames, kill.callback(), 90.0,
                   std::chrono::milliseconds(20), [this] { return proxyClient(); });
  for (std::thread& t : streams) t.join();
  ASSERT_TRUE(kill.sent()) << "the kill never happened";
  // A little more batch traffic after the streams, then stop.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  stop_batches.store(true);
  batches.join();
  const double total_s = secondsSince(started);

  for (const SessionRun& run : runs) {
    SCOPED_TRACE("session " + run.id);
    auto info = finishedSession(*c, run, kFrames);
    ASSERT_OK(info.status());
    EXPECT_EQ(info->last_sequence(), static_cast<std::uint64_t>(kFrames));
    expectSameMap(*c, run.id, reference->map);
  }
  const double failover_s = slowestResume(runs, victims, kill.time());
  // The victim's sessions moved to live replicas.
  for (const std::string& id : victims) {
    const int now = replicaAt(ownerOf(id));
    EXPECT_NE(now, victim) << id;
    EXPECT_GE(now, 0) << id;
  }
  EXPECT_GT(batches_ok_after_kill.load(), 0) << "no LabelBatch answered after the kill";
  EXPECT_EQ(batch_other_errors.load(), 0) << batch_error;
  std::printf(
      "[cluster] %d sessions x %d frames, %zu on the killed replica; all done in %.1f s; "
      "failover (kill to the first ack on the new owner, slowest session) %.2f s\n",
      kSessions, kFrames, victims.size(), total_s, failover_s);
}

TEST_F(ClusterTest, SigtermDrainsAndHandsTheSessionsOver) {
  constexpr int kSessions = 6;
  constexpr int kFrames = 10;
  startCluster();
  auto seq = testSequence(422, kFrames);
  ASSERT_OK(seq.status());
  auto c = proxyClient();
  auto placed = createPlacedSessions(
      *c, kSessions, [this](const std::string& id) { return replicaAt(ownerOf(id)); });
  ASSERT_OK(placed.status());
  auto& [runs, placement, victim, victims] = *placed;
  ASSERT_FALSE(victims.empty());

  SignalAtAck term(*replicas_[static_cast<std::size_t>(victim)].process, SIGTERM,
                   kSessions * kFrames / 3);
  std::vector<std::thread> streams =
      startStreams(runs, seq->frames, term.callback(), 60.0, std::chrono::milliseconds(40),
                   [this] { return proxyClient(); });
  // While it drains, its readiness says so.
  bool saw_draining = false;
  while (!term.sent()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  for (int i = 0; i < 40 && !saw_draining; ++i) {
    saw_draining = readyz(victim) == 503;
    if (!saw_draining) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (std::thread& t : streams) t.join();
  Child& drained = *replicas_[static_cast<std::size_t>(victim)].process;
  EXPECT_EQ(drained.waitExit(20.0), 0) << drained.log();
  EXPECT_TRUE(saw_draining) << "/readyz never said 503 during the drain";
  EXPECT_NE(drained.log().find("revoked"), std::string::npos)
      << "the drained replica did not release its lease: " << drained.log();
  for (const SessionRun& run : runs) {
    SCOPED_TRACE("session " + run.id);
    ASSERT_OK(finishedSession(*c, run, kFrames).status());
  }
  const double handover_s = slowestResume(runs, victims, term.time());
  std::printf("[cluster] drain: %zu sessions handed over, slowest resumed %.2f s after SIGTERM\n",
              victims.size(), handover_s);
}

TEST_F(ClusterTest, AStalledReplicaIsFencedAfterItsLeaseExpires) {
  constexpr int kFrames = 12;
  startCluster();
  auto reference = referenceRun(model_dir_, 423, kFrames);
  ASSERT_OK(reference.status());
  auto c = proxyClient();
  auto created = c->createSession("tiny");
  ASSERT_OK(created.status());
  SessionRun run;
  run.id = created->session_id();
  const int stalled = replicaAt(ownerOf(run.id));
  ASSERT_GE(stalled, 0);
  const std::string stalled_address = replicas_[static_cast<std::size_t>(stalled)].address;

  // The first frames on the owner, then it stalls mid-stream.
  SignalAtAck stop(*replicas_[static_cast<std::size_t>(stalled)].process, SIGSTOP, kFrames / 3);
  const auto started = Clock::now();
  streamResumable(*c, reference->seq.frames, run, stop.callback(), 60.0,
                  std::chrono::milliseconds(30));
  ASSERT_TRUE(stop.sent());
  EXPECT_TRUE(run.error.empty()) << run.error;
  EXPECT_EQ(run.lost, 0u);
  EXPECT_GT(secondsSince(started), kLeaseTtlS - 1.0) << "taken over before the lease expired?";
  const std::string new_owner = ownerOf(run.id);
  ASSERT_FALSE(new_owner.empty());
  EXPECT_NE(new_owner, stalled_address);

  // Woken up, the stalled replica must not write the session again.
  replicas_[static_cast<std::size_t>(stalled)].process->signal(SIGCONT);
  auto channel = grpc::CreateChannel(stalled_address, grpc::InsecureChannelCredentials());
  auto stub = v1::MappingService::NewStub(channel);
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    ctx.AddMetadata("x-semmap-session", run.id);
    auto stream = stub->StreamFrames(&ctx);
    stream->Write(frameRequest(reference->seq.frames[0], kFrames, run.id));  // a 13th frame
    stream->WritesDone();
    v1::FrameAck ack;
    int fused = 0;
    while (stream->Read(&ack)) fused += ack.fused() ? 1 : 0;
    const grpc::Status status = stream->Finish();
    EXPECT_EQ(fused, 0) << "the fenced replica fused a frame";
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
    EXPECT_NE(status.error_message().find(new_owner), std::string::npos) << status.error_message();
    v1::RpcStatus details;
    ASSERT_TRUE(details.ParseFromString(status.error_details())) << "no status details";
    ASSERT_EQ(details.details_size(), 1);
    v1::SessionOwner owner;
    ASSERT_TRUE(details.details(0).UnpackTo(&owner));
    EXPECT_EQ(owner.owner_address(), new_owner);
    EXPECT_EQ(owner.session_id(), run.id);
  }
  // The files carry the new owner's generation, and the map is complete.
  Result<std::uint64_t> generation =
      persist::readJournalGeneration(data_dir_ + "/sessions/" + run.id + "/journal.smj");
  ASSERT_OK(generation.status());
  EXPECT_GT(*generation, 0u);
  // The woken replica asked for the session (the proxy routes it there
  // again): the owner hands it over once idle, then it answers there.
  auto info = retrying([&] { return c->getSession(run.id); });
  ASSERT_OK(info.status());
  EXPECT_EQ(info->frames_fused(), static_cast<std::uint64_t>(kFrames));
  expectSameMap(*c, run.id, reference->map);
}

}  // namespace
}  // namespace semmap::testing
