// End-to-end tests of semmap-server through the client library, against a
// real server on 127.0.0.1 port 0 (one process per test, so ports never
// clash). Assertions are on status codes, not message text.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <thread>
#include <tuple>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "convert/convert.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/map/semantic_map.h"
#include "semmap/synth/scene.h"
#include "service_fixture.h"

// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen headers
// included after it.
#include <httplib.h>

extern char** environ;

namespace semmap::testing {
namespace {

using client::makeFrameRequest;

v1::MapOptions mapOptions(double voxel_m) {
  v1::MapOptions o;
  o.set_voxel_size_m(voxel_m);
  return o;
}

// Pixel accuracy of `predicted` against the frame's ground truth on the
// pixels in `mask` (both predicted and labelled).
struct Tally {
  std::uint64_t correct = 0;
  std::uint64_t total = 0;
  double accuracy() const {
    return total ? static_cast<double>(correct) / static_cast<double>(total) : 0.0;
  }
};

cv::Mat argmaxOf(const v1::Labelling& l) {
  auto decoded = convert::labellingFromProto(l);
  EXPECT_OK(decoded.status());
  return decoded.isOk() ? decoded->labels : cv::Mat();
}

v1::FrameRequest frameRequest(const RgbdFrame& f, std::uint64_t seq, const std::string& session,
                              v1::LabellingForm form = v1::LABELLING_NONE) {
  auto r = makeFrameRequest(f, seq, form);
  EXPECT_OK(r.status());
  v1::FrameRequest out = r.isOk() ? *r : v1::FrameRequest();
  out.set_session_id(session);
  return out;
}

// --------------------------------------------------------- health, reflection

TEST_F(ServiceTest, HealthAndReflectionAnswer) {
  startServer();
  auto overall = client_->checkHealth("");
  ASSERT_OK(overall.status());
  EXPECT_TRUE(*overall);
  auto service = client_->checkHealth("semmap.v1.MappingService");
  ASSERT_OK(service.status());
  EXPECT_TRUE(*service);

  // Reflection, as raw bytes through a generic stub (the v1alpha message
  // headers are not installed): ServerReflectionRequest{list_services: ""}
  // is field 7, wire type 2, length 0.
  grpc::GenericStub stub(client_->channel());
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto call =
      stub.PrepareCall(&ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  auto await = [&](std::intptr_t want) {
    void* tag = nullptr;
    bool ok = false;
    EXPECT_TRUE(cq.Next(&tag, &ok));
    EXPECT_EQ(reinterpret_cast<std::intptr_t>(tag), want);
    return ok;
  };
  call->StartCall(reinterpret_cast<void*>(1));
  ASSERT_TRUE(await(1));
  const char request_bytes[] = {0x3A, 0x00};
  grpc::Slice slice(request_bytes, sizeof(request_bytes));
  grpc::ByteBuffer request(&slice, 1);
  call->Write(request, reinterpret_cast<void*>(2));
  ASSERT_TRUE(await(2));
  grpc::ByteBuffer response;
  call->Read(&response, reinterpret_cast<void*>(3));
  ASSERT_TRUE(await(3));
  call->WritesDone(reinterpret_cast<void*>(4));
  await(4);
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  await(5);
  EXPECT_TRUE(status.ok()) << status.error_message();
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(response.Dump(&slices).ok());
  std::string bytes;
  for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  EXPECT_NE(bytes.find("semmap.v1.MappingService"), std::string::npos);
  EXPECT_NE(bytes.find("grpc.health.v1.Health"), std::string::npos);
}

// ------------------------------------------------------------- full stream

TEST_F(ServiceTest, FullSyntheticStreamFindsObjectsAndBackProjectionBeatsTheForest) {
  startServer();
  constexpr double kVoxelM = 0.02;
  auto info = client_->createSession("tiny", "", mapOptions(kVoxelM));
  ASSERT_OK(info.status());
  auto seq = testSequence(kFullStreamSeed, 24);
  ASSERT_OK(seq.status());
  auto acks = client_->streamFrames(info->session_id(), seq->frames, v1::LABELLING_ARGMAX);
  ASSERT_OK(acks.status());
  ASSERT_EQ(acks->size(), seq->frames.size());
  for (std::size_t i = 0; i < acks->size(); ++i) {
    EXPECT_EQ((*acks)[i].sequence(), i) << "acks come back in request order";
    EXPECT_EQ((*acks)[i].code(), 0) << (*acks)[i].message();
    EXPECT_TRUE((*acks)[i].fused());
    EXPECT_GT((*acks)[i].points_fused(), 0u);
  }
  auto after = client_->getSession(info->session_id());
  ASSERT_OK(after.status());
  EXPECT_EQ(after->frames_fused(), seq->frames.size());
  EXPECT_GT(after->voxels(), 0u);
  EXPECT_GT(after->memory_bytes(), 0u);

  // A size prior smaller than one voxel leaves no object (the same query
  // without it finds objects, below).
  {
    v1::QueryObjectsRequest q;
    q.set_session_id(info->session_id());
    q.mutable_by_class()->set_class_name(seq->sequence.groundTruth().front().class_name);
    q.mutable_by_class()->set_max_extent_m(0.5 * kVoxelM);
    auto none = client_->queryObjects(q);
    ASSERT_OK(none.status());
    EXPECT_EQ(none->objects_size(), 0);
  }
  // Every generated object is found near its true position.
  for (const auto& truth : seq->sequence.groundTruth()) {
    v1::QueryObjectsRequest q;
    q.set_session_id(info->session_id());
    q.mutable_by_class()->set_class_name(truth.class_name);
    // Confident voxels only, so an object is not merged with doubtful
    // neighbours of the table top.
    q.mutable_by_class()->set_min_belief(0.9f);
    auto found = client_->queryObjects(q);
    ASSERT_OK(found.status());
    // Found = an object of the class whose voxel centroid lies inside the
    // true object's box grown by two voxels. (The map sees only surfaces,
    // so its centroid is not the solid's box centre, but it is inside.)
    Eigen::AlignedBox3d grown = truth.box_W;
    grown.min().array() -= 2 * kVoxelM;
    grown.max().array() += 2 * kVoxelM;
    bool hit = false;
    for (const auto& o : found->objects()) {
      const Eigen::Vector3d c = convert::vecFromProto(o.centroid_w());
      if (grown.contains(c) && !hit) {
        std::printf(
            "%s #%d found: centroid (%.3f %.3f %.3f), %llu voxels; truth box centre (%.3f %.3f "
            "%.3f)\n",
            truth.class_name.c_str(), truth.instance_id, c.x(), c.y(), c.z(),
            static_cast<unsigned long long>(o.voxel_count()), truth.centroid_W.x(),
            truth.centroid_W.y(), truth.centroid_W.z());
        hit = true;
      }
    }
    if (truth.class_id == synth::kBowlClass && !hit) {
      // Known limit of the 160x120 test forest (see docs/service.md): it
      // labels the flat table top "bowl" with confidence, so the bowls join
      // one table-sized component. Then require that component's box to
      // hold the bowl, i.e. the query still points at it.
      for (const auto& o : found->objects()) {
        const Eigen::AlignedBox3d box(convert::vecFromProto(o.box_w().min()),
                                      convert::vecFromProto(o.box_w().max()));
        if (box.contains(truth.centroid_W)) {
          std::printf("bowl #%d inside a merged bowl component of %llu voxels\n", truth.instance_id,
                      static_cast<unsigned long long>(o.voxel_count()));
          hit = true;
          break;
        }
      }
    }
    EXPECT_TRUE(hit) << truth.class_name << " #" << truth.instance_id << " not found";
    if (!hit) {
      for (int k = 0; k < std::min(3, found->objects_size()); ++k) {
        const auto& o = found->objects(k);
        std::printf("  best %s objects: (%.3f %.3f %.3f) %llu voxels\n", truth.class_name.c_str(),
                    o.centroid_w().x(), o.centroid_w().y(), o.centroid_w().z(),
                    static_cast<unsigned long long>(o.voxel_count()));
      }
    }
  }

  // Back-projection of the fused map beats the forest alone, on the same
  // pixels (those with ground truth, a forest prediction and a fused value).
  Tally forest, fused;
  for (std::size_t i = 0; i < seq->frames.size(); i += 3) {
    const RgbdFrame& f = seq->frames[i];
    v1::BackProjectRequest bp;
    bp.set_session_id(info->session_id());
    convert::cameraToProto(f.camera, bp.mutable_intrinsics());
    convert::poseToProto(*f.T_W_C, bp.mutable_t_w_c());
    ASSERT_OK(convert::depthToProto(f.depth_m, v1::DepthImage::RAW_F32, 0, bp.mutable_depth()));
    auto view = client_->backProject(bp);
    ASSERT_OK(view.status());
    const cv::Mat fused_labels = argmaxOf(view->labelling());
    const cv::Mat forest_labels = argmaxOf((*acks)[i].labelling());
    ASSERT_FALSE(fused_labels.empty());
    ASSERT_FALSE(forest_labels.empty());
    for (int y = 0; y < f.labels.rows; ++y) {
      for (int x = 0; x < f.labels.cols; ++x) {
        const auto t = f.labels.at<std::uint16_t>(y, x);
        const auto a = forest_labels.at<std::uint16_t>(y, x);
        const auto b = fused_labels.at<std::uint16_t>(y, x);
        if (t == kIgnoreLabel || a == convert::kNoPrediction || b == convert::kNoPrediction)
          continue;
        ++forest.total;
        ++fused.total;
        forest.correct += a == t;
        fused.correct += b == t;
      }
    }
  }
  std::printf("pixel accuracy on %llu common pixels: forest %.3f, back-projected map %.3f\n",
              static_cast<unsigned long long>(forest.total), forest.accuracy(), fused.accuracy());
  ASSERT_GT(forest.total, 1000u);
  EXPECT_GT(fused.accuracy(), forest.accuracy());

  // A rendered view (no depth) sees the map too.
  v1::BackProjectRequest render;
  render.set_session_id(info->session_id());
  convert::cameraToProto(seq->frames[0].camera, render.mutable_intrinsics());
  convert::poseToProto(*seq->frames[0].T_W_C, render.mutable_t_w_c());
  auto rendered = client_->backProject(render);
  ASSERT_OK(rendered.status());
  EXPECT_GT(rendered->pixels_with_belief(), 0u);
  EXPECT_EQ(rendered->rendered_depth_f32().size(),
            static_cast<std::size_t>(kTestWidth * kTestHeight * 4));

  // A view whose reply cannot fit a message is refused before it is
  // rendered (an 8192x8192 view used to render 1.5 GB first).
  v1::BackProjectRequest huge = render;
  auto camera = PinholeCamera::create(8192, 8192, 4000, 4000, 4095.5, 4095.5);
  ASSERT_OK(camera.status());
  convert::cameraToProto(*camera, huge.mutable_intrinsics());
  const auto refused = client_->backProject(huge);
  EXPECT_EQ(refused.status().code(), StatusCode::kResourceExhausted) << refused.status();
  EXPECT_NE(refused.status().message().find("max-message-mb"), std::string::npos)
      << refused.status();
}

// ------------------------------------------------------- sessions, streams

TEST_F(ServiceTest, TwoSessionsStaySeparate) {
  startServer();
  auto a = client_->createSession("tiny", "alpha", mapOptions(0.03));
  auto b = client_->createSession("tiny", "beta", mapOptions(0.03));
  ASSERT_OK(a.status());
  ASSERT_OK(b.status());
  auto seq = testSequence(402, 6);
  ASSERT_OK(seq.status());
  std::thread other([&] {
    auto acks = client_->streamFrames("beta", {seq->frames.begin(), seq->frames.begin() + 2});
    EXPECT_OK(acks.status());
  });
  auto acks = client_->streamFrames("alpha", seq->frames);
  other.join();
  ASSERT_OK(acks.status());
  auto ia = client_->getSession("alpha");
  auto ib = client_->getSession("beta");
  ASSERT_OK(ia.status());
  ASSERT_OK(ib.status());
  EXPECT_EQ(ia->frames_fused(), 6u);
  EXPECT_EQ(ib->frames_fused(), 2u);
  EXPECT_GT(ia->voxels(), ib->voxels());
  auto list = client_->listSessions();
  ASSERT_OK(list.status());
  EXPECT_EQ(list->size(), 2u);
  auto closed = client_->closeSession("beta");
  ASSERT_OK(closed.status());
  EXPECT_STATUS_CODE(client_->getSession("beta").status(), StatusCode::kNotFound);
  auto still = client_->getSession("alpha");
  ASSERT_OK(still.status());
  EXPECT_EQ(still->frames_fused(), 6u);
}

// QueryOccupancy through a real server: a full_ray_cast session tells the
// free space in front of the first camera from the unknown space, a
// clear_seen_surface session of the same frames calls that space unknown,
// and every answer says its map's mode.
TEST_F(ServiceTest, OccupancyQueriesTellFreeFromUnknownInAFullRayCastMap) {
  startServer();
  v1::MapOptions full = mapOptions(0.05);
  full.set_free_space(true);
  full.set_free_space_mode("full_ray_cast");
  v1::MapOptions clear = mapOptions(0.05);
  clear.set_free_space(true);
  auto full_info = client_->createSession("tiny", "full", full);
  ASSERT_OK(full_info.status());
  EXPECT_EQ(full_info->free_space_mode(), v1::FREE_SPACE_FULL_RAY_CAST);
  auto clear_info = client_->createSession("tiny", "clear", clear);
  ASSERT_OK(clear_info.status());
  EXPECT_EQ(clear_info->free_space_mode(), v1::FREE_SPACE_CLEAR_SEEN_SURFACE);
  v1::MapOptions bogus = full;
  bogus.set_free_space_mode("everything");
  EXPECT_STATUS_CODE(client_->createSession("tiny", "bogus", bogus).status(),
                     StatusCode::kInvalidArgument);
  auto seq = testSequence(403, 4);
  ASSERT_OK(seq.status());
  ASSERT_OK(client_->streamFrames("full", seq->frames).status());
  ASSERT_OK(client_->streamFrames("clear", seq->frames).status());

  // Along a ray the map itself cast, from the first camera to the centre
  // of a surface voxel of that frame, every cell before the voxel is free,
  // so a query ray started a quarter of the way along it must stop there.
  // (An arbitrary ray may pass a cell between the cast rays that no ray
  // crossed: unknown, as in OctoMap; and the camera's own cell is keyed
  // from its centre in float, so the query starts clear of it.)
  const RgbdFrame& first = seq->frames[0];
  const Eigen::Isometry3d T_W_C = *first.T_W_C;
  const Eigen::Vector3d camera = T_W_C.translation();
  Eigen::Vector3d origin = camera;
  std::vector<Eigen::Vector3d> targets;
  for (int u = 0; u < first.width(); u += 7) {
    const int v = first.height() / 2;
    const float depth = first.depth_m.at<float>(v, u);
    if (!isValidDepth(depth) || depth < 0.3f) continue;
    const Eigen::Vector3d p_W = T_W_C * first.camera.backProject(u, v, depth);
    targets.push_back(((p_W / 0.05).array().floor() + 0.5) * 0.05);
  }
  ASSERT_GT(targets.size(), 5u);
  auto ask = [&](const std::string& session, auto&& fill) {
    v1::QueryOccupancyRequest q;
    q.set_session_id(session);
    fill(q);
    return client_->queryOccupancy(q);
  };
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  auto ray = [&](const std::string& session, bool ignore_unknown) {
    return ask(session, [&](v1::QueryOccupancyRequest& q) {
      convert::vecToProto(origin, q.mutable_ray()->mutable_origin_w());
      convert::vecToProto(axis, q.mutable_ray()->mutable_direction_w());
      q.mutable_ray()->set_ignore_unknown(ignore_unknown);
    });
  };
  auto point = [&](const std::string& session, const Eigen::Vector3d& p) {
    return ask(session, [&](v1::QueryOccupancyRequest& q) {
      convert::vecToProto(p, q.mutable_point()->mutable_point_w());
    });
  };

  // The first target the map holds as occupied (float keys may put a point
  // near a voxel border into its neighbour).
  bool aimed = false;
  for (const Eigen::Vector3d& target : targets) {
    auto at = point("full", target);
    ASSERT_OK(at.status());
    if (at->point().state() != v1::CELL_OCCUPIED) continue;
    origin = camera + 0.25 * (target - camera);
    axis = target - origin;
    aimed = true;
    break;
  }
  ASSERT_TRUE(aimed);
  auto hit = ray("full", false);
  ASSERT_OK(hit.status());
  EXPECT_EQ(hit->free_space_mode(), v1::FREE_SPACE_FULL_RAY_CAST);
  EXPECT_DOUBLE_EQ(hit->voxel_size_m(), 0.05);
  ASSERT_TRUE(hit->has_ray());
  ASSERT_EQ(hit->ray().outcome(), v1::RAY_OCCUPIED)
      << "distance " << hit->ray().distance_m() << " of " << axis.norm() << ", "
      << hit->ray().cells_traversed() << " cells, stopped in " << hit->ray().cell_center_w().x()
      << " " << hit->ray().cell_center_w().y() << " " << hit->ray().cell_center_w().z() << " from "
      << origin.transpose();
  const double d = hit->ray().distance_m();
  ASSERT_GT(d, 0.3);
  auto surface = point("full", convert::vecFromProto(hit->ray().cell_center_w()));
  ASSERT_OK(surface.status());
  EXPECT_EQ(surface->point().state(), v1::CELL_OCCUPIED);
  EXPECT_TRUE(surface->point().has_class());
  EXPECT_FALSE(surface->point().class_name().empty());

  const Eigen::Vector3d midway = origin + 0.5 * d * axis.normalized();
  auto free_answer = point("full", midway);
  ASSERT_OK(free_answer.status());
  EXPECT_EQ(free_answer->point().state(), v1::CELL_FREE);
  EXPECT_LT(free_answer->point().occupancy_probability(), 0.5);
  EXPECT_FALSE(free_answer->point().has_class());
  auto unknown_answer = point("clear", midway);
  ASSERT_OK(unknown_answer.status());
  EXPECT_EQ(unknown_answer->free_space_mode(), v1::FREE_SPACE_CLEAR_SEEN_SURFACE);
  EXPECT_EQ(unknown_answer->point().state(), v1::CELL_UNKNOWN);
  EXPECT_DOUBLE_EQ(unknown_answer->point().occupancy_probability(), 0.5);

  // The clear map's ray stops at once on unknown, unless told to look
  // through it; then it finds the same surface.
  auto stopped = ray("clear", false);
  ASSERT_OK(stopped.status());
  EXPECT_EQ(stopped->ray().outcome(), v1::RAY_UNKNOWN);
  auto through = ray("clear", true);
  ASSERT_OK(through.status());
  EXPECT_EQ(through->ray().outcome(), v1::RAY_OCCUPIED);
  EXPECT_NEAR(through->ray().distance_m(), d, 0.1);

  auto box = ask("full", [&](v1::QueryOccupancyRequest& q) {
    convert::vecToProto(midway - Eigen::Vector3d::Constant(0.2),
                        q.mutable_box()->mutable_box_w()->mutable_min());
    convert::vecToProto(midway + Eigen::Vector3d::Constant(0.2),
                        q.mutable_box()->mutable_box_w()->mutable_max());
  });
  ASSERT_OK(box.status());
  ASSERT_TRUE(box->has_box());
  EXPECT_EQ(box->box().total(), 8u * 8u * 8u);
  EXPECT_EQ(box->box().occupied() + box->box().free() + box->box().unknown(), box->box().total());
  EXPECT_GT(box->box().free(), 0u);

  // Bad questions get their codes, and the server keeps answering.
  EXPECT_STATUS_CODE(ask("full", [](v1::QueryOccupancyRequest&) {}).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(ask("full",
                         [&](v1::QueryOccupancyRequest& q) {
                           convert::vecToProto(origin, q.mutable_ray()->mutable_origin_w());
                           convert::vecToProto(Eigen::Vector3d::Zero(),
                                               q.mutable_ray()->mutable_direction_w());
                         })
                         .status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(ask("full",
                         [&](v1::QueryOccupancyRequest& q) {
                           convert::vecToProto(origin, q.mutable_ray()->mutable_origin_w());
                           convert::vecToProto(axis, q.mutable_ray()->mutable_direction_w());
                           q.mutable_ray()->set_max_range_m(-1.0);
                         })
                         .status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(point("nobody", midway).status(), StatusCode::kNotFound);
  EXPECT_OK(point("full", midway).status());
}

TEST_F(ServiceTest, TwoStreamsIntoOneSessionBothCount) {
  startServer();
  auto s = client_->createSession("tiny", "shared", mapOptions(0.03));
  ASSERT_OK(s.status());
  auto seq = testSequence(403, 8);
  ASSERT_OK(seq.status());
  const std::vector<RgbdFrame> first(seq->frames.begin(), seq->frames.begin() + 4);
  const std::vector<RgbdFrame> second(seq->frames.begin() + 4, seq->frames.end());
  Result<std::vector<v1::FrameAck>> r1 = internalError("not run"), r2 = internalError("not run");
  std::thread t1([&] { r1 = client_->streamFrames("shared", first); });
  std::thread t2([&] { r2 = client_->streamFrames("shared", second); });
  t1.join();
  t2.join();
  ASSERT_OK(r1.status());
  ASSERT_OK(r2.status());
  for (const auto& ack : *r1) EXPECT_EQ(ack.code(), 0) << ack.message();
  for (const auto& ack : *r2) EXPECT_EQ(ack.code(), 0) << ack.message();
  auto info = client_->getSession("shared");
  ASSERT_OK(info.status());
  EXPECT_EQ(info->frames_fused(), 8u);
  // The last ack of either stream saw the other stream's frames too.
  EXPECT_EQ(std::max(r1->back().session_frames_fused(), r2->back().session_frames_fused()), 8u);
}

// ------------------------------------------------------------------ batch

TEST_F(ServiceTest, BatchLabellingEqualsOfflineLabelling) {
  startServer();
  auto seq = testSequence(404, 4);
  ASSERT_OK(seq.status());
  v1::LabelBatchRequest batch;
  batch.set_model("tiny");
  batch.set_labelling(v1::LABELLING_FLOAT);
  for (const auto& f : seq->frames) {
    auto r = makeFrameRequest(f, 0);
    ASSERT_OK(r.status());
    *batch.add_frames() = r->frame();
  }
  auto results = client_->labelBatch(batch);
  ASSERT_OK(results.status());
  ASSERT_EQ(results->size(), seq->frames.size());

  auto forest = tinyForest();
  ASSERT_OK(forest.status());
  auto offline = FastLabeller::create(*forest);
  ASSERT_OK(offline.status());
  for (std::size_t i = 0; i < results->size(); ++i) {
    const auto& r = (*results)[i];
    EXPECT_EQ(r.index(), i);
    ASSERT_EQ(r.code(), 0) << r.message();
    // The frame as the server decoded it (uint16 mm depth on the wire).
    auto wire = convert::frameFromProto(batch.frames(static_cast<int>(i)),
                                        {.depth_range = {}, .require_pose = false});
    ASSERT_OK(wire.status());
    auto expected = offline->label(*wire);
    ASSERT_OK(expected.status());
    auto got = convert::labellingFromProto(r.labelling());
    ASSERT_OK(got.status());
    ASSERT_EQ(got->probabilities.size(), expected->probabilities.size());
    EXPECT_EQ(got->probabilities, expected->probabilities) << "frame " << i;
    EXPECT_EQ(cv::countNonZero(got->labels != expected->labels), 0) << "frame " << i;
  }
}

// -------------------------------------------------------------- bad input

TEST_F(ServiceTest, BadInputGetsItsCodeAndTheServerKeepsServing) {
  startServer();
  EXPECT_STATUS_CODE(client_->createSession("no-such-model").status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(client_->createSession("").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(client_->createSession("tiny", "bad id!").status(),
                     StatusCode::kInvalidArgument);
  v1::MapOptions silly;
  silly.set_voxel_size_m(-1);
  EXPECT_STATUS_CODE(client_->createSession("tiny", "", silly).status(),
                     StatusCode::kInvalidArgument);
  v1::MapOptions big_cap;
  big_cap.set_evidence_cap(70000);
  const Status cap_status = client_->createSession("tiny", "", big_cap).status();
  EXPECT_STATUS_CODE(cap_status, StatusCode::kInvalidArgument);
  EXPECT_NE(cap_status.message().find("evidence_cap"), std::string::npos) << cap_status;
  v1::MapOptions bad_prior;
  bad_prior.set_voxel_prior("dataset");
  const Status prior_status = client_->createSession("tiny", "", bad_prior).status();
  EXPECT_STATUS_CODE(prior_status, StatusCode::kInvalidArgument);
  EXPECT_NE(prior_status.message().find("voxel_prior"), std::string::npos) << prior_status;
  ASSERT_OK(client_->createSession("tiny", "taken", mapOptions(0.03)).status());
  EXPECT_STATUS_CODE(client_->createSession("tiny", "taken").status(), StatusCode::kAlreadyExists);
  // The map options reach the session's map: its file carries them.
  v1::MapOptions plain = mapOptions(0.03);
  plain.set_evidence_cap(0);
  plain.set_voxel_prior("uniform");
  ASSERT_OK(client_->createSession("tiny", "plain", plain).status());
  for (const auto& [id, cap, prior] :
       {std::tuple{"taken", MapOptions::kDefaultEvidenceCap, VoxelPrior::kLabeller},
        std::tuple{"plain", 0, VoxelPrior::kUniform}}) {
    auto bytes = client_->exportMap(id, "smap");
    ASSERT_TRUE(bytes.isOk()) << bytes.status();
    auto map = SemanticMap::deserialize(*bytes);
    ASSERT_TRUE(map.isOk()) << map.status();
    EXPECT_EQ(map->options().evidence_cap, cap) << id;
    EXPECT_EQ(map->options().voxel_prior, prior) << id;
  }
  EXPECT_STATUS_CODE(client_->getSession("nobody").status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(client_->exportMap("nobody").status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(client_->exportMap("taken", "docx").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(client_->importMap("garbage bytes, not a map").status(),
                     StatusCode::kInvalidArgument);
  v1::QueryObjectsRequest empty_query;
  empty_query.set_session_id("taken");
  EXPECT_STATUS_CODE(client_->queryObjects(empty_query).status(), StatusCode::kInvalidArgument);
  v1::QueryObjectsRequest unknown_class;
  unknown_class.set_session_id("taken");
  unknown_class.mutable_by_class()->set_class_name("giraffe");
  EXPECT_STATUS_CODE(client_->queryObjects(unknown_class).status(), StatusCode::kNotFound);
  // The object-query options reach the library's validation (before the
  // class is looked up): an empty size range is rejected.
  v1::QueryObjectsRequest bad_extent;
  bad_extent.set_session_id("taken");
  bad_extent.mutable_by_class()->set_class_name("giraffe");
  bad_extent.mutable_by_class()->set_min_extent_m(0.3);
  bad_extent.mutable_by_class()->set_max_extent_m(0.2);
  EXPECT_STATUS_CODE(client_->queryObjects(bad_extent).status(), StatusCode::kInvalidArgument);

  // Streams: an unknown session ends the stream with NOT_FOUND.
  auto seq = testSequence(405, 2);
  ASSERT_OK(seq.status());
  EXPECT_STATUS_CODE(client_->streamFrames("nobody", seq->frames).status(), StatusCode::kNotFound);

  // Bad frames get their code in the ack and the stream goes on.
  const RgbdFrame& good = seq->frames[0];
  std::vector<std::pair<std::string, v1::FrameRequest>> cases;
  auto add = [&](std::string name, auto mutate) {
    v1::FrameRequest r = frameRequest(good, cases.size(), "taken");
    mutate(r);
    cases.emplace_back(std::move(name), std::move(r));
  };
  add("short colour",
      [](v1::FrameRequest& r) { r.mutable_frame()->mutable_color()->mutable_data()->resize(100); });
  add("unknown encoding", [](v1::FrameRequest& r) {
    r.mutable_frame()->mutable_color()->set_encoding(v1::ColorImage::ENCODING_UNSPECIFIED);
  });
  add("garbage png", [](v1::FrameRequest& r) {
    r.mutable_frame()->mutable_color()->set_encoding(v1::ColorImage::PNG);
    r.mutable_frame()->mutable_color()->set_data("\x89PNG not really");
  });
  add("depth/colour size mismatch", [](v1::FrameRequest& r) {
    auto* d = r.mutable_frame()->mutable_depth();
    d->set_width(80);
    d->set_height(60);
    d->mutable_data()->resize(80 * 60 * 2);
  });
  add("intrinsics do not fit",
      [](v1::FrameRequest& r) { r.mutable_frame()->mutable_intrinsics()->set_width(320); });
  add("non-finite pose", [](v1::FrameRequest& r) {
    r.mutable_frame()->mutable_t_w_c()->mutable_translation()->set_x(std::nan(""));
  });
  add("non-unit quaternion", [](v1::FrameRequest& r) {
    r.mutable_frame()->mutable_t_w_c()->mutable_rotation()->set_w(3.0);
  });
  add("missing pose", [](v1::FrameRequest& r) { r.mutable_frame()->clear_t_w_c(); });
  add("zero depth scale",
      [](v1::FrameRequest& r) { r.mutable_frame()->mutable_depth()->set_units_per_m(0); });
  // Finite but absurd values (docs/security.md).
  add("absurd focal length",
      [](v1::FrameRequest& r) { r.mutable_frame()->mutable_intrinsics()->set_fx(1e-300); });
  add("absurd translation", [](v1::FrameRequest& r) {
    r.mutable_frame()->mutable_t_w_c()->mutable_translation()->set_z(1e300);
  });
  add("absurd depth scale",
      [](v1::FrameRequest& r) { r.mutable_frame()->mutable_depth()->set_units_per_m(1e300); });
  // A small JPEG whose header claims 30000x30000 is refused from its header
  // (before it was decoded into 2.7 GB); a truncated one is not grey rows.
  v1::ColorImage jpeg;
  ASSERT_OK(convert::colorToProto(good.color, v1::ColorImage::JPEG, &jpeg));
  std::string bomb = jpeg.data();
  const std::size_t sof = bomb.find("\xFF\xC0");
  ASSERT_NE(sof, std::string::npos);
  for (std::size_t i : {sof + 5, sof + 7}) {
    bomb[i] = static_cast<char>(30000 >> 8);
    bomb[i + 1] = static_cast<char>(30000 & 0xFF);
  }
  add("patched-header JPEG", [&](v1::FrameRequest& r) {
    auto* c = r.mutable_frame()->mutable_color();
    c->set_encoding(v1::ColorImage::JPEG);
    c->set_data(bomb);
  });
  add("truncated JPEG", [&](v1::FrameRequest& r) {
    auto* c = r.mutable_frame()->mutable_color();
    c->set_encoding(v1::ColorImage::JPEG);
    c->set_data(jpeg.data().substr(0, jpeg.data().size() / 2));
  });
  add("good frame after the bad ones", [](v1::FrameRequest&) {});

  std::vector<v1::FrameAck> acks;
  std::mutex mutex;
  auto stream = client_->openStream([&](const v1::FrameAck& a) {
    std::lock_guard<std::mutex> lock(mutex);
    acks.push_back(a);
  });
  ASSERT_OK(stream.status());
  for (const auto& [name, request] : cases) ASSERT_OK((*stream)->write(request));
  ASSERT_OK((*stream)->finish());
  ASSERT_EQ(acks.size(), cases.size());
  for (std::size_t i = 0; i + 1 < cases.size(); ++i) {
    EXPECT_EQ(acks[i].code(), static_cast<int>(StatusCode::kInvalidArgument))
        << cases[i].first << ": " << acks[i].message();
    EXPECT_FALSE(acks[i].fused()) << cases[i].first;
  }
  EXPECT_EQ(acks.back().code(), 0) << acks.back().message();
  EXPECT_TRUE(acks.back().fused());

  // A session change mid-stream ends the stream with INVALID_ARGUMENT.
  ASSERT_OK(client_->createSession("tiny", "other", mapOptions(0.03)).status());
  {
    auto s = client_->openStream(nullptr);
    ASSERT_OK(s.status());
    (void)(*s)->write(frameRequest(good, 0, "taken"));
    (void)(*s)->write(frameRequest(good, 1, "other"));
    EXPECT_STATUS_CODE((*s)->finish(), StatusCode::kInvalidArgument);
  }

  // The server still serves everyone.
  auto info = client_->getSession("taken");
  ASSERT_OK(info.status());
  // The good frame, and the first frame of the stream that switched sessions.
  EXPECT_EQ(info->frames_fused(), 2u);
  EXPECT_EQ(info->frames_rejected(), cases.size() - 1);
  EXPECT_OK(client_->listModels().status());
}

TEST_F(ServiceTest, OversizedMessageIsRejectedAndTheServerKeepsServing) {
  options_.max_message_bytes = 1u << 20;
  startServer();
  ASSERT_OK(client_->createSession("tiny", "s", mapOptions(0.03)).status());
  auto seq = testSequence(406, 1);
  ASSERT_OK(seq.status());
  v1::FrameRequest big = frameRequest(seq->frames[0], 0, "s");
  big.mutable_frame()->set_name(std::string(2u << 20, 'x'));
  auto stream = client_->openStream(nullptr);
  ASSERT_OK(stream.status());
  (void)(*stream)->write(big);
  EXPECT_STATUS_CODE((*stream)->finish(), StatusCode::kResourceExhausted);
  auto acks = client_->streamFrames("s", seq->frames);
  ASSERT_OK(acks.status());
  EXPECT_EQ(acks->at(0).code(), 0);
}

// ----------------------------------------------------------------- limits

TEST_F(ServiceTest, EachLimitTriggersResourceExhausted) {
  options_.max_sessions = 2;
  options_.max_batch_frames = 2;
  options_.max_session_memory_bytes = 64u << 10;
  startServer();
  ASSERT_OK(client_->createSession("tiny", "one", mapOptions(0.01)).status());
  ASSERT_OK(client_->createSession("tiny", "two", mapOptions(0.01)).status());
  EXPECT_STATUS_CODE(client_->createSession("tiny", "three").status(),
                     StatusCode::kResourceExhausted);

  auto seq = testSequence(407, 6);
  ASSERT_OK(seq.status());
  v1::LabelBatchRequest batch;
  batch.set_model("tiny");
  for (int i = 0; i < 3; ++i) *batch.add_frames() = frameRequest(seq->frames[i], 0, "").frame();
  EXPECT_STATUS_CODE(client_->labelBatch(batch).status(), StatusCode::kResourceExhausted);

  // A frame that could take the map over 64 KiB is refused before it is
  // fused (its growth is estimated from the prepared update), so the map
  // never overshoots: here already the first frame.
  auto acks = client_->streamFrames("one", seq->frames);
  ASSERT_OK(acks.status());
  for (const v1::FrameAck& ack : *acks) {
    EXPECT_EQ(ack.code(), static_cast<int>(StatusCode::kResourceExhausted)) << ack.message();
    EXPECT_FALSE(ack.fused());
    EXPECT_NE(ack.message().find("max-session-memory-mb"), std::string::npos) << ack.message();
  }
  auto one = client_->getSession("one");
  ASSERT_OK(one.status());
  EXPECT_EQ(one->voxels(), 0u);
  EXPECT_EQ(one->frames_fused(), 0u);
  EXPECT_OK(client_->closeSession("two").status());
  EXPECT_OK(client_->createSession("tiny", "three").status());
}

TEST_F(ServiceTest, SessionQueueLimitTriggersResourceExhausted) {
  options_.max_session_queue = 1;
  options_.max_stream_inflight = 8;
  options_.threads = 1;
  startServer();
  ASSERT_OK(client_->createSession("tiny", "q", mapOptions(0.02)).status());
  auto seq = testSequence(408, 8);
  ASSERT_OK(seq.status());
  auto acks = client_->streamFrames("q", seq->frames, v1::LABELLING_FLOAT);
  ASSERT_OK(acks.status());
  int exhausted = 0;
  for (const auto& a : *acks)
    exhausted += a.code() == static_cast<int>(StatusCode::kResourceExhausted);
  EXPECT_GT(exhausted, 0) << "8 frames written at once into a queue of 1";
  EXPECT_EQ(acks->front().code(), 0);
}

TEST_F(ServiceTest, IdleSessionsExpire) {
  options_.session_idle_timeout_s = 0.3;
  startServer();
  ASSERT_OK(client_->createSession("tiny", "sleepy").status());
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  EXPECT_STATUS_CODE(client_->getSession("sleepy").status(), StatusCode::kNotFound);
  auto stats = client_->getStats();
  ASSERT_OK(stats.status());
  EXPECT_EQ(stats->sessions_expired(), 1u);
}

// ---------------------------------------------------------- import, save

TEST_F(ServiceTest, ImportedMapAnswersLikeTheOriginal) {
  startServer();
  ASSERT_OK(client_->createSession("tiny", "orig", mapOptions(0.03)).status());
  auto seq = testSequence(409, 8);
  ASSERT_OK(seq.status());
  ASSERT_OK(client_->streamFrames("orig", seq->frames).status());
  auto bytes = client_->exportMap("orig", "smap", 4096);  // many chunks
  ASSERT_OK(bytes.status());
  EXPECT_GT(bytes->size(), 4096u);
  auto imported = client_->importMap(*bytes, "copy", "", 3000);
  ASSERT_OK(imported.status());
  EXPECT_TRUE(imported->imported());
  auto orig = client_->getSession("orig");
  ASSERT_OK(orig.status());
  EXPECT_EQ(imported->voxels(), orig->voxels());

  // The same question to the original and the imported copy.
  auto expectSameAnswer = [&](v1::QueryObjectsRequest q, const std::string& what) {
    q.set_session_id("orig");
    auto a = client_->queryObjects(q);
    q.set_session_id("copy");
    auto b = client_->queryObjects(q);
    ASSERT_OK(a.status());
    ASSERT_OK(b.status());
    EXPECT_EQ(a->SerializeAsString(), b->SerializeAsString()) << what;
  };
  for (const auto& truth : seq->sequence.groundTruth()) {
    v1::QueryObjectsRequest q;
    q.mutable_by_class()->set_class_name(truth.class_name);
    expectSameAnswer(q, truth.class_name);
    v1::QueryObjectsRequest at;
    convert::vecToProto(truth.centroid_W, at.mutable_class_at_point()->mutable_point_w());
    expectSameAnswer(at, truth.class_name + " at its centroid");
  }
  // An imported session without a model answers queries but cannot label.
  auto acks = client_->streamFrames("copy", {seq->frames[0]});
  ASSERT_OK(acks.status());
  EXPECT_EQ(acks->at(0).code(), static_cast<int>(StatusCode::kFailedPrecondition));

  auto saved = client_->saveMap("orig");
  ASSERT_OK(saved.status());
  EXPECT_EQ(saved->bytes(), bytes->size());
  EXPECT_TRUE(std::filesystem::exists(saved->path()));
  EXPECT_STATUS_CODE(client_->saveMap("orig", "../escape.smap").status(),
                     StatusCode::kInvalidArgument);
  for (const char* format : {"ply", "npz", "json", "png", "ot", "bt", "semantic-ot"}) {
    auto out = client_->exportMap("orig", format);
    ASSERT_OK(out.status());
    EXPECT_GT(out->size(), 16u) << format;
  }
}

// ----------------------------------------------------------------- models

TEST_F(ServiceTest, ReloadPicksUpANewModelWhileAnOldSessionKeepsItsOwn) {
  std::ofstream(model_dir_ + "/broken.forest") << "not a forest";
  startServer();
  auto models = client_->listModels();
  ASSERT_OK(models.status());
  ASSERT_EQ(models->size(), 1u) << "the broken file is skipped";
  EXPECT_EQ(models->at(0).name(), "tiny");
  EXPECT_EQ(models->at(0).parameters().at("trees"), "2");
  const std::uint64_t v1_version = models->at(0).version();
  auto old_session = client_->createSession("tiny", "old", mapOptions(0.03));
  ASSERT_OK(old_session.status());

  // Replace tiny.forest with a 1-tree forest and add another model.
  ASSERT_OK(writeTinyForest(model_dir_ + "/tiny.forest", 1));
  ASSERT_OK(writeTinyForest(model_dir_ + "/extra.forest", 1));
  auto reload = client_->reloadModels();
  ASSERT_OK(reload.status());
  ASSERT_EQ(reload->models_size(), 2);
  ASSERT_EQ(reload->errors_size(), 1);
  EXPECT_EQ(reload->errors(0).file(), "broken.forest");
  models = client_->listModels();
  ASSERT_OK(models.status());
  const auto tiny = std::find_if(models->begin(), models->end(),
                                 [](const auto& m) { return m.name() == "tiny"; });
  ASSERT_NE(tiny, models->end());
  EXPECT_GT(tiny->version(), v1_version);
  EXPECT_EQ(tiny->parameters().at("trees"), "1");

  auto old_info = client_->getSession("old");
  ASSERT_OK(old_info.status());
  EXPECT_EQ(old_info->model_version(), v1_version);
  auto new_session = client_->createSession("tiny", "new", mapOptions(0.03));
  ASSERT_OK(new_session.status());
  EXPECT_EQ(new_session->model_version(), tiny->version());

  // The old session still labels with the 2-tree forest.
  auto seq = testSequence(410, 1);
  ASSERT_OK(seq.status());
  auto acks = client_->streamFrames("old", seq->frames, v1::LABELLING_FLOAT);
  ASSERT_OK(acks.status());
  auto wire = convert::frameFromProto(frameRequest(seq->frames[0], 0, "").frame(), {});
  ASSERT_OK(wire.status());
  auto two_trees = tinyForest(2);
  ASSERT_OK(two_trees.status());
  auto offline = FastLabeller::create(*two_trees);
  ASSERT_OK(offline.status());
  auto expected = offline->label(*wire);
  ASSERT_OK(expected.status());
  auto got = convert::labellingFromProto(acks->at(0).labelling());
  ASSERT_OK(got.status());
  EXPECT_EQ(got->probabilities, expected->probabilities);
}

// ---------------------------------------------------------------- metrics

TEST_F(ServiceTest, MetricsCountWhatHappened) {
  startServer();
  ASSERT_OK(client_->createSession("tiny", "m", mapOptions(0.03)).status());
  EXPECT_STATUS_CODE(client_->getSession("missing").status(), StatusCode::kNotFound);
  auto seq = testSequence(411, 3);
  ASSERT_OK(seq.status());
  ASSERT_OK(client_->streamFrames("m", seq->frames).status());
  auto stats = client_->getStats();
  ASSERT_OK(stats.status());
  EXPECT_EQ(stats->frames_received(), 3u);
  EXPECT_EQ(stats->frames_fused(), 3u);
  EXPECT_EQ(stats->frames_labelled(), 3u);
  EXPECT_EQ(stats->sessions(), 1u);
  EXPECT_EQ(stats->sessions_created(), 1u);
  ASSERT_EQ(stats->session_stats_size(), 1);
  EXPECT_GT(stats->session_stats(0).memory_bytes(), 0u);
  EXPECT_EQ(stats->memory_bytes(), stats->session_stats(0).memory_bytes());
  std::map<std::string, v1::RpcStats> rpcs;
  for (const auto& r : stats->rpcs()) rpcs[r.method()] = r;
  EXPECT_EQ(rpcs["CreateSession"].calls(), 1u);
  EXPECT_EQ(rpcs["GetSession"].codes().at("NOT_FOUND"), 1u);
  EXPECT_EQ(rpcs["StreamFrames"].calls(), 1u);
  EXPECT_EQ(rpcs["StreamFrames"].latency().count(), 1u);

  httplib::Client http("127.0.0.1", server_->metricsPort());
  auto res = http.Get("/metrics");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_NE(res->body.find("semmap_frames_fused_total 3\n"), std::string::npos) << res->body;
  EXPECT_NE(res->body.find("semmap_rpc_calls_total{method=\"GetSession\",code=\"NOT_FOUND\"} 1\n"),
            std::string::npos);
  EXPECT_NE(res->body.find("semmap_session_memory_bytes{session=\"m\"}"), std::string::npos);
  EXPECT_NE(res->body.find("semmap_sessions 1\n"), std::string::npos);
}

// --------------------------------------------------------------- shutdown

TEST_F(ServiceTest, ShutdownFinishesOpenStreams) {
  startServer();
  ASSERT_OK(client_->createSession("tiny", "s", mapOptions(0.03)).status());
  auto seq = testSequence(412, 2);
  ASSERT_OK(seq.status());
  std::atomic<int> acks{0};
  auto stream = client_->openStream([&](const v1::FrameAck& a) {
    if (a.code() == 0) acks.fetch_add(1);
  });
  ASSERT_OK(stream.status());
  ASSERT_OK((*stream)->write(frameRequest(seq->frames[0], 0, "s")));
  while (acks.load() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const auto start = std::chrono::steady_clock::now();
  server_->shutdown();
  const double shutdown_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(shutdown_s, options_.shutdown_grace_s)
      << "an idle open stream is ended, not waited for";
  const Status final_status = (*stream)->finish();
  EXPECT_EQ(final_status.code(), StatusCode::kUnavailable) << final_status.toString();
  EXPECT_EQ(acks.load(), 1);
}

TEST(ServerExecutable, ExitsZeroOnSigterm) {
  TempDir dir;
  const std::string exe = SEMMAP_SERVER_EXECUTABLE;
  std::vector<std::string> args = {exe,   "--listen",    "127.0.0.1:0", "--metrics-listen",
                                   "off", "--log-level", "info"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The server logs to stdout (spdlog's default); wait for its "serving on"
  // line so the signal arrives after start-up, however loaded the machine is.
  const std::string log = dir.file("server.log");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  bool serving = false;
  for (int i = 0; i < 600 && !serving; ++i) {
    std::ifstream in(log);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    serving = text.find("serving on") != std::string::npos;
    if (!serving) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(serving) << "no 'serving on' line within 30 s";
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by a signal instead of exiting";
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(ServerExecutable, RefusesBadOptions) {
  const std::string exe = SEMMAP_SERVER_EXECUTABLE;
  std::vector<std::string> args = {exe, "--max-sessions", "0"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
}

}  // namespace
}  // namespace semmap::testing
