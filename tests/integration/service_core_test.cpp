// The service core without gRPC: the services are called directly, as the
// gRPC layer calls them, on the tiny test forest and synthetic frames.

#include "semmap/server/service_core.h"

#include <algorithm>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include "convert/frames.h"
#include "convert/labellings.h"
#include "convert/status.h"
#include "semmap/map/semantic_map.h"
#include "service_data.h"
#include "testing/test_util.h"

namespace semmap::testing {
namespace {

using server::CallerIdentity;
const CallerIdentity kLocal = CallerIdentity::local();

class ServiceCoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<TempDir>();
    options_.model_dir = dir_->file("models");
    options_.map_dir = dir_->file("maps");
    std::filesystem::create_directories(options_.model_dir);
    std::filesystem::create_directories(options_.map_dir);
    ASSERT_OK(writeTinyForest(options_.model_dir + "/tiny.forest"));
    options_.threads = 2;
  }

  void startCore() {
    auto core = server::ServiceCore::create(options_);
    ASSERT_OK(core.status());
    core_ = std::move(core).value();
  }

  std::string createSession(const std::string& id) {
    v1::CreateSessionRequest request;
    request.set_session_id(id);
    request.set_model("tiny");
    request.mutable_map_options()->set_voxel_size_m(0.02);
    v1::SessionInfo info;
    EXPECT_OK(core_->sessionService().createSession(kLocal, request, &info));
    return info.session_id();
  }

  // Submits one frame and waits for its ack, as a stream reactor would.
  v1::FrameAck fuse(const std::string& session_id, const v1::FrameRequest& request) {
    auto session = core_->sessions().get(session_id);
    EXPECT_OK(session.status());
    std::promise<v1::FrameAck> ack;
    core_->frameService().submitFrame(*session, std::make_shared<const v1::FrameRequest>(request),
                                      [&](v1::FrameAck a) { ack.set_value(std::move(a)); });
    return ack.get_future().get();
  }

  static v1::FrameRequest frameRequest(const RgbdFrame& frame, std::uint64_t sequence) {
    v1::FrameRequest request;
    request.set_sequence(sequence);
    EXPECT_OK(convert::frameToProto(frame, v1::ColorImage::RAW_RGB8, v1::DepthImage::RAW_U16,
                                    1000.0, request.mutable_frame()));
    return request;
  }

  server::ServerOptions options_;
  std::unique_ptr<TempDir> dir_;
  std::unique_ptr<server::ServiceCore> core_;
};

TEST_F(ServiceCoreTest, FramesAreFusedAndTheMapAnswersQueries) {
  startCore();
  const std::string id = createSession("direct");
  auto seq = testSequence(kFullStreamSeed, 6);
  ASSERT_OK(seq.status());
  for (std::size_t i = 0; i < seq->frames.size(); ++i) {
    v1::FrameRequest request = frameRequest(seq->frames[i], i);
    if (i == 0) request.set_labelling(v1::LABELLING_ARGMAX);
    const v1::FrameAck ack = fuse(id, request);
    EXPECT_EQ(ack.sequence(), i);
    EXPECT_EQ(ack.code(), 0) << ack.message();
    EXPECT_TRUE(ack.fused());
    EXPECT_GT(ack.points_fused(), 0u);
    EXPECT_EQ(ack.session_frames_fused(), i + 1);
    EXPECT_EQ(ack.labelling().width(), i == 0 ? static_cast<std::uint32_t>(kTestWidth) : 0u);
  }
  v1::SessionInfo info;
  ASSERT_OK(core_->sessionService().getSession(kLocal, id, &info));
  EXPECT_EQ(info.frames_fused(), seq->frames.size());
  EXPECT_EQ(info.model(), "tiny");
  EXPECT_GT(info.voxels(), 0u);

  v1::QueryObjectsRequest query;
  query.set_session_id(id);
  query.mutable_by_class()->set_class_name(seq->sequence.groundTruth().front().class_name);
  v1::QueryObjectsResponse objects;
  ASSERT_OK(core_->queryService().queryObjects(kLocal, query, &objects));
  EXPECT_GT(objects.objects_size(), 0);

  v1::Stats stats;
  ASSERT_OK(core_->getStats(kLocal, &stats));
  EXPECT_EQ(stats.frames_fused(), seq->frames.size());
  EXPECT_EQ(stats.frames_labelled(), seq->frames.size());
  EXPECT_EQ(stats.sessions(), 1u);
}

TEST_F(ServiceCoreTest, BadFramesAreAcknowledgedWithTheirCode) {
  startCore();
  const std::string id = createSession("bad");
  auto seq = testSequence(kFullStreamSeed, 1);
  ASSERT_OK(seq.status());
  v1::FrameRequest unposed = frameRequest(seq->frames[0], 7);
  unposed.mutable_frame()->clear_t_w_c();
  const v1::FrameAck ack = fuse(id, unposed);
  EXPECT_EQ(ack.sequence(), 7u);
  EXPECT_EQ(ack.code(), convert::codeToProto(StatusCode::kInvalidArgument));
  EXPECT_NE(ack.message().find("frame.T_W_C"), std::string::npos) << ack.message();
  EXPECT_FALSE(ack.fused());
  v1::SessionInfo info;
  ASSERT_OK(core_->sessionService().getSession(kLocal, id, &info));
  EXPECT_EQ(info.frames_rejected(), 1u);
  EXPECT_EQ(info.frames_fused(), 0u);

  // Labelling only needs no pose.
  unposed.set_skip_fusion(true);
  unposed.set_labelling(v1::LABELLING_ARGMAX);
  const v1::FrameAck labelled = fuse(id, unposed);
  EXPECT_EQ(labelled.code(), 0) << labelled.message();
  EXPECT_FALSE(labelled.fused());
  EXPECT_EQ(labelled.labelling().form(), v1::LABELLING_ARGMAX);
}

TEST_F(ServiceCoreTest, ExportedMapsImportIntoANewSession) {
  startCore();
  const std::string id = createSession("source");
  auto seq = testSequence(kFullStreamSeed, 3);
  ASSERT_OK(seq.status());
  for (std::size_t i = 0; i < seq->frames.size(); ++i) {
    ASSERT_TRUE(fuse(id, frameRequest(seq->frames[i], i)).fused());
  }
  auto smap = core_->sessionService().exportMap(kLocal, id, "");
  ASSERT_OK(smap.status());
  v1::SessionInfo imported;
  ASSERT_OK(core_->sessionService().importMap(kLocal, "copy", "tiny", {}, *smap, &imported));
  v1::SessionInfo source;
  ASSERT_OK(core_->sessionService().getSession(kLocal, id, &source));
  EXPECT_TRUE(imported.imported());
  EXPECT_EQ(imported.voxels(), source.voxels());
  // The file carries the frame count and the label stride (map format 5).
  EXPECT_EQ(imported.frames_fused(), seq->frames.size());
  EXPECT_EQ(imported.label_stride(), source.label_stride());
  for (const char* format : {"ot", "bt", "semantic-ot", "ply", "npz", "json", "png"}) {
    auto bytes = core_->sessionService().exportMap(kLocal, id, format);
    ASSERT_OK(bytes.status());
    EXPECT_FALSE(bytes->empty()) << format;
  }
  // ot is the ColorOcTree stock OctoMap opens, bt its binary tree; the
  // semantic tree is served under its own name (issue 21).
  EXPECT_NE(core_->sessionService().exportMap(kLocal, id, "ot")->find("\nid ColorOcTree\n"),
            std::string::npos);
  EXPECT_EQ(
      core_->sessionService().exportMap(kLocal, id, "bt")->rfind("# Octomap OcTree binary file", 0),
      0u);
  // One of the node-size tree types (SemanticOcTree4_v2 … SemanticOcTree32_v2).
  const std::string semantic_ot = *core_->sessionService().exportMap(kLocal, id, "semantic-ot");
  const std::size_t id_line = semantic_ot.find("\nid SemanticOcTree");
  ASSERT_NE(id_line, std::string::npos);
  EXPECT_EQ(semantic_ot.substr(semantic_ot.find('\n', id_line + 1) - 3, 3), "_v2");
  EXPECT_STATUS_CODE(core_->sessionService().exportMap(kLocal, id, "xyz").status(),
                     StatusCode::kInvalidArgument);
  v1::CloseSessionResponse closed;
  ASSERT_OK(core_->sessionService().closeSession(kLocal, id, &closed));
  EXPECT_EQ(closed.final_info().frames_fused(), seq->frames.size());
  EXPECT_STATUS_CODE(core_->sessionService().getSession(kLocal, id, &source),
                     StatusCode::kNotFound);
}

// Issue 21: a broken model is warned about once at start (the registry and
// the core each used to, in two wordings), and versions count per model.
TEST_F(ServiceCoreTest, ABrokenModelIsWarnedAboutOnceAndVersionsCountPerModel) {
  std::ofstream(options_.model_dir + "/broken.forest") << "not a forest";
  std::ostringstream log;
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(log);
  spdlog::default_logger()->sinks().push_back(sink);
  startCore();
  auto& sinks = spdlog::default_logger()->sinks();
  sinks.erase(std::remove(sinks.begin(), sinks.end(), sink), sinks.end());
  const std::string text = log.str();
  std::size_t mentions = 0;  // log lines naming the file
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    mentions += line.find("broken.forest") != std::string::npos ? 1 : 0;
  }
  EXPECT_EQ(mentions, 1u) << text;
  EXPECT_NE(text.find("model file broken.forest skipped: "), std::string::npos) << text;

  ASSERT_OK(writeTinyForest(options_.model_dir + "/other.forest", 1));
  core_->models().rescan();
  auto tiny = core_->models().find("tiny");
  auto other = core_->models().find("other");
  ASSERT_OK(tiny.status());
  ASSERT_OK(other.status());
  EXPECT_EQ((*tiny)->version, 1u);
  EXPECT_EQ((*other)->version, 1u) << "its first load, whatever loaded before";
  ASSERT_OK(writeTinyForest(options_.model_dir + "/tiny.forest", 1));
  core_->models().rescan();
  tiny = core_->models().find("tiny");
  ASSERT_OK(tiny.status());
  EXPECT_EQ((*tiny)->version, 2u);
  EXPECT_EQ((*core_->models().find("other"))->version, 1u);
}

// Issue 21: polling GetSession must not keep a session alive.
TEST_F(ServiceCoreTest, GetSessionDoesNotResetTheIdleTimer) {
  startCore();
  const std::string id = createSession("polled");
  v1::SessionInfo first, second;
  ASSERT_OK(core_->sessionService().getSession(kLocal, id, &first));
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  ASSERT_OK(core_->sessionService().getSession(kLocal, id, &second));
  EXPECT_GE(second.idle_s(), first.idle_s() + 0.1) << first.idle_s() << " then " << second.idle_s();
}

TEST_F(ServiceCoreTest, ShutdownRejectsNewWork) {
  startCore();
  const std::string id = createSession("late");
  core_->beginShutdown();
  auto seq = testSequence(kFullStreamSeed, 1);
  ASSERT_OK(seq.status());
  const v1::FrameAck ack = fuse(id, frameRequest(seq->frames[0], 0));
  EXPECT_EQ(ack.code(), convert::codeToProto(StatusCode::kUnavailable));
  v1::CreateSessionRequest request;
  request.set_model("tiny");
  v1::SessionInfo info;
  EXPECT_STATUS_CODE(core_->sessionService().createSession(kLocal, request, &info),
                     StatusCode::kUnavailable);
}

TEST_F(ServiceCoreTest, SessionCallsWaitForTheRestore) {
  options_.data_dir = dir_->file("data");
  std::filesystem::create_directories(options_.data_dir);
  startCore();
  // Until restoreSessions() ran (the server's health is NOT_SERVING then),
  // nothing may create or look up a session that a restore could clash with.
  EXPECT_TRUE(core_->restoring());
  v1::CreateSessionRequest request;
  request.set_session_id("early");
  request.set_model("tiny");
  v1::SessionInfo info;
  EXPECT_STATUS_CODE(core_->sessionService().createSession(kLocal, request, &info),
                     StatusCode::kUnavailable);
  EXPECT_STATUS_CODE(core_->sessionService().getSession(kLocal, "early", &info),
                     StatusCode::kUnavailable);
  v1::CloseSessionResponse closed;
  EXPECT_STATUS_CODE(core_->sessionService().closeSession(kLocal, "early", &closed),
                     StatusCode::kUnavailable);
  core_->restoreSessions();
  EXPECT_FALSE(core_->restoring());
  ASSERT_OK(core_->sessionService().createSession(kLocal, request, &info));
  EXPECT_TRUE(info.persisted());
}

// Issue 23: a session labels with the floor it was created with, reports
// it, keeps it across a restart, and refuses a floor that is not one.
TEST_F(ServiceCoreTest, SessionsLabelWithTheirOwnFloorAndKeepItAcrossARestart) {
  ASSERT_OK(writeHeightForest(options_.model_dir + "/height.forest"));
  options_.data_dir = dir_->file("data");
  std::filesystem::create_directories(options_.data_dir);
  startCore();
  core_->restoreSessions();
  auto create = [&](const std::string& id, std::optional<Eigen::Vector3d> up,
                    std::optional<double> height, v1::SessionInfo* info) {
    v1::CreateSessionRequest request;
    request.set_session_id(id);
    request.set_model("height");
    if (up) {
      request.mutable_floor()->mutable_up_w()->set_x(up->x());
      request.mutable_floor()->mutable_up_w()->set_y(up->y());
      request.mutable_floor()->mutable_up_w()->set_z(up->z());
    }
    if (height) request.mutable_floor()->set_floor_height_m(*height);
    return core_->sessionService().createSession(kLocal, request, info);
  };
  v1::SessionInfo info;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_STATUS_CODE(create("zero", Eigen::Vector3d::Zero(), std::nullopt, &info),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(create("nan", Eigen::Vector3d(0, nan, 1), std::nullopt, &info),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(create("no-up", std::nullopt, 0.1, &info), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(create("inf", Eigen::Vector3d::UnitZ(), nan, &info),
                     StatusCode::kInvalidArgument);
  // The synthetic world's floor (z up, z = 0; the up axis need not be unit
  // length), the same up with the floor 25 cm higher, and none (estimated
  // on every frame from the dominant plane, the table top).
  ASSERT_OK(create("floor", Eigen::Vector3d(0, 0, 2), 0.0, &info));
  EXPECT_EQ(info.floor().up_w().z(), 2.0);
  ASSERT_TRUE(info.floor().has_floor_height_m());
  EXPECT_EQ(info.floor().floor_height_m(), 0.0);
  ASSERT_OK(create("raised", Eigen::Vector3d::UnitZ(), 0.25, &info));
  EXPECT_EQ(info.floor().floor_height_m(), 0.25);
  v1::SessionInfo estimated_info;
  ASSERT_OK(create("estimated", std::nullopt, std::nullopt, &estimated_info));
  EXPECT_FALSE(estimated_info.has_floor());

  auto seq = testSequence(kFullStreamSeed, 1);
  ASSERT_OK(seq.status());
  const RgbdFrame& frame = seq->frames[0];
  auto label = [&](const std::string& id) {
    auto session = core_->sessions().get(id);
    EXPECT_OK(session.status());
    auto labelled = (*session)->label(frame, 2);
    EXPECT_OK(labelled.status());
    return labelled->probabilities;
  };
  // What the model's labeller gives with each floor, called directly.
  auto direct = [&](const FloorOptions& floor) {
    auto session = core_->sessions().get("floor");
    EXPECT_OK(session.status());
    FastLabellerOptions o = (*session)->model()->labeller->options();
    o.threads = 2;
    o.floor = floor;
    auto labelled = (*session)->model()->labeller->label(frame, o);
    EXPECT_OK(labelled.status());
    return labelled->probabilities;
  };
  FloorOptions given;
  given.up_W = Eigen::Vector3d(0, 0, 2);
  given.floor_height_m = 0.0;
  FloorOptions raised;
  raised.up_W = Eigen::Vector3d::UnitZ();
  raised.floor_height_m = 0.25;
  const std::vector<float> at_floor = label("floor"), at_raised = label("raised"),
                           estimated = label("estimated");
  EXPECT_EQ(at_floor, direct(given));
  EXPECT_EQ(at_raised, direct(raised));
  EXPECT_EQ(estimated, direct(FloorOptions{}));
  // The floor reaches the features: 25 cm moves the forest's answers.
  EXPECT_NE(at_floor, at_raised);
  EXPECT_NE(at_floor, estimated);

  // Restarted from --data-dir: the snapshot's metadata brings the floor.
  core_.reset();
  startCore();
  core_->restoreSessions();
  ASSERT_OK(core_->sessionService().getSession(kLocal, "raised", &info));
  EXPECT_EQ(info.floor().up_w().z(), 1.0);
  EXPECT_EQ(info.floor().floor_height_m(), 0.25);
  v1::SessionInfo restored_estimated;
  ASSERT_OK(core_->sessionService().getSession(kLocal, "estimated", &restored_estimated));
  EXPECT_FALSE(restored_estimated.has_floor());
  EXPECT_EQ(label("raised"), at_raised);
}

// Streams `frames` into a new session without waiting for acks (as a
// stream with a deep window does) and returns the acks in callback order
// and the fused map.
struct StreamResult {
  std::vector<v1::FrameAck> acks;
  std::string smap;
};

TEST_F(ServiceCoreTest, OverlappedStagesKeepAcksInOrderAndFuseTheSameMap) {
  auto seq = testSequence(kFullStreamSeed, 8);
  ASSERT_OK(seq.status());
  options_.max_session_queue = 64;
  auto run = [&](bool overlap) {
    options_.overlap_label_fuse = overlap;
    startCore();
    const std::string id = createSession(overlap ? "on" : "off");
    auto session = core_->sessions().get(id);
    EXPECT_OK(session.status());
    StreamResult out;
    std::mutex mutex;
    std::condition_variable cv;
    const std::size_t total = seq->frames.size() + 1;
    auto submit = [&](const v1::FrameRequest& request) {
      core_->frameService().submitFrame(*session, std::make_shared<const v1::FrameRequest>(request),
                                        [&](v1::FrameAck a) {
                                          std::lock_guard<std::mutex> lock(mutex);
                                          out.acks.push_back(std::move(a));
                                          cv.notify_all();
                                        });
    };
    for (std::size_t i = 0; i < seq->frames.size(); ++i) {
      if (i == 3) {
        // A bad frame between good ones: its error ack keeps its place.
        v1::FrameRequest bad = frameRequest(seq->frames[i], 2 * i - 1);
        bad.mutable_frame()->clear_t_w_c();
        submit(bad);
      }
      submit(frameRequest(seq->frames[i], 2 * i));
    }
    {
      std::unique_lock<std::mutex> lock(mutex);
      cv.wait(lock, [&] { return out.acks.size() == total; });
    }
    auto smap = core_->sessionService().exportMap(kLocal, id, "");
    EXPECT_OK(smap.status());
    out.smap = smap.isOk() ? *smap : "";
    core_.reset();
    return out;
  };
  const StreamResult serial = run(false);
  const StreamResult overlapped = run(true);
  for (const StreamResult* r : {&serial, &overlapped}) {
    ASSERT_EQ(r->acks.size(), seq->frames.size() + 1);
    std::uint64_t last = 0;
    for (std::size_t i = 0; i < r->acks.size(); ++i) {
      const v1::FrameAck& ack = r->acks[i];
      if (i > 0) {
        EXPECT_GT(ack.sequence(), last) << "ack " << i << " out of order";
      }
      last = ack.sequence();
      const bool bad = ack.sequence() == 5;
      EXPECT_EQ(ack.fused(), !bad) << ack.sequence() << ": " << ack.message();
      EXPECT_EQ(ack.code() != 0, bad) << ack.sequence();
    }
  }
  auto a = SemanticMap::deserialize(serial.smap, "serial");
  auto b = SemanticMap::deserialize(overlapped.smap, "overlapped");
  ASSERT_OK(a.status());
  ASSERT_OK(b.status());
  EXPECT_TRUE(a->sameTree(*b));
  EXPECT_GT(a->counts().occupied_voxels, 0u);
}

// Ownership in the services (the gRPC layer only supplies the identity):
// ids are scoped per tenant, another tenant's session is NOT_FOUND exactly
// like an unused id, admins see every tenant.
TEST_F(ServiceCoreTest, SessionsBelongToTheirTenant) {
  options_.max_sessions_per_tenant = 2;
  startCore();
  const CallerIdentity alice = CallerIdentity::client("alice");
  const CallerIdentity bob = CallerIdentity::client("bob");
  const CallerIdentity root = CallerIdentity::admin("ops");
  v1::CreateSessionRequest request;
  request.set_model("tiny");
  request.set_session_id("robot");
  v1::SessionInfo info;
  ASSERT_OK(core_->sessionService().createSession(alice, request, &info));
  EXPECT_EQ(info.session_id(), "robot");
  EXPECT_STATUS_CODE(core_->sessionService().createSession(alice, request, &info),
                     StatusCode::kAlreadyExists);
  // Bob's "robot" is his own: ALREADY_EXISTS said nothing about alice's.
  ASSERT_OK(core_->sessionService().createSession(bob, request, &info));

  v1::SessionInfo got;
  const Status unknown = core_->sessionService().getSession(bob, "nobody", &got);
  EXPECT_STATUS_CODE(unknown, StatusCode::kNotFound);
  v1::QueryObjectsRequest query;
  query.set_session_id("nobody");
  v1::QueryObjectsResponse objects;
  const Status queried = core_->queryService().queryObjects(bob, query, &objects);
  EXPECT_STATUS_CODE(queried, StatusCode::kNotFound);
  EXPECT_EQ(queried.message(), unknown.message());

  v1::ListSessionsResponse mine;
  ASSERT_OK(core_->sessionService().listSessions(alice, &mine));
  ASSERT_EQ(mine.sessions_size(), 1);
  v1::ListSessionsResponse all;
  ASSERT_OK(core_->sessionService().listSessions(root, &all));
  EXPECT_EQ(all.sessions_size(), 2);
  // Two tenants use "robot": an admin is told it is ambiguous, not given one.
  EXPECT_STATUS_CODE(core_->sessionService().getSession(root, "robot", &got),
                     StatusCode::kFailedPrecondition);

  // Server-made ids: "s" and 32 hex digits (128 bits from getrandom).
  request.clear_session_id();
  ASSERT_OK(core_->sessionService().createSession(alice, request, &info));
  EXPECT_EQ(info.session_id().size(), 33u) << info.session_id();
  EXPECT_EQ(info.session_id().find_first_not_of("0123456789abcdef", 1), std::string::npos);
  const std::string made = info.session_id();
  // The tenant limit names itself.
  const Status third = core_->sessionService().createSession(alice, request, &info);
  EXPECT_STATUS_CODE(third, StatusCode::kResourceExhausted);
  EXPECT_NE(third.message().find("max-sessions-per-tenant"), std::string::npos) << third;
  EXPECT_STATUS_CODE(core_->sessionService().getSession(bob, made, &got), StatusCode::kNotFound);
  ASSERT_OK(core_->sessionService().getSession(root, made, &got));
  EXPECT_STATUS_CODE(core_->sessionService().exportMap(bob, made, "").status(),
                     StatusCode::kNotFound);
  v1::CloseSessionResponse closed;
  EXPECT_STATUS_CODE(core_->sessionService().closeSession(bob, made, &closed),
                     StatusCode::kNotFound);
  ASSERT_OK(core_->sessionService().closeSession(root, made, &closed));

  // Admin-only calls.
  v1::ReloadModelsResponse reloaded;
  EXPECT_STATUS_CODE(core_->sessionService().reloadModels(alice, &reloaded),
                     StatusCode::kPermissionDenied);
  EXPECT_OK(core_->sessionService().reloadModels(root, &reloaded));
  v1::Stats stats;
  EXPECT_STATUS_CODE(core_->getStats(alice, &stats), StatusCode::kPermissionDenied);
  ASSERT_OK(core_->getStats(root, &stats));
  EXPECT_EQ(stats.sessions(), 2u);

  // Metrics: a tenant sees its own sums and no session id; an admin all.
  const std::string for_alice = core_->renderPrometheus(alice);
  EXPECT_NE(for_alice.find("semmap_tenant_sessions{tenant=\"alice\"} 1"), std::string::npos)
      << for_alice;
  EXPECT_EQ(for_alice.find("bob"), std::string::npos) << for_alice;
  EXPECT_EQ(for_alice.find("session=\""), std::string::npos) << for_alice;
  EXPECT_EQ(for_alice.find("semmap_rpc_calls_total"), std::string::npos) << for_alice;
  const std::string for_root = core_->renderPrometheus(root);
  EXPECT_NE(for_root.find("session=\"robot\",tenant=\"bob\""), std::string::npos) << for_root;

  // SaveMap: each tenant's file in its own folder.
  v1::SaveMapRequest save;
  save.set_session_id("robot");
  save.set_file_name("kitchen.smap");
  v1::SaveMapResponse saved_a, saved_b;
  ASSERT_OK(core_->sessionService().saveMap(alice, save, &saved_a));
  ASSERT_OK(core_->sessionService().saveMap(bob, save, &saved_b));
  EXPECT_NE(saved_a.path(), saved_b.path());
  EXPECT_TRUE(std::filesystem::exists(options_.map_dir + "/alice/kitchen.smap"));
  EXPECT_TRUE(std::filesystem::exists(options_.map_dir + "/bob/kitchen.smap"));
}

}  // namespace
}  // namespace semmap::testing
