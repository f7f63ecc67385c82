#include "semmap/server/service_core.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "convert/frames.h"
#include "convert/labellings.h"
#include "convert/maps.h"
#include "convert/queries.h"
#include "convert/status.h"
#include "semmap/core/parallel.h"
#include "semmap/core/timer.h"
#include "semmap/core/version.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/forest/feature_image.h"
#include "semmap/map/map_export.h"
#include "semmap/map/map_file_name.h"
#include "semmap/map/map_query.h"
#include "semmap/map/map_view.h"

namespace semmap::server {
namespace {

// Bytes a Labelling of `form` carries for width x height pixels of
// `num_classes` classes (argmax 2 + confidence 1 per pixel, plus C bytes for
// QUANTISED or 4C for FLOAT), so a reply that cannot fit is refused before
// it is computed.
std::uint64_t labellingPayloadBytes(std::uint64_t width, std::uint64_t height, int num_classes,
                                    v1::LabellingForm form) {
  const std::uint64_t n = width * height;
  const auto c = static_cast<std::uint64_t>(std::max(num_classes, 0));
  switch (form) {
    case v1::LABELLING_NONE:
      return 0;
    case v1::LABELLING_QUANTISED:
      return n * (3 + c);
    case v1::LABELLING_FLOAT:
      return n * (3 + c * sizeof(float));
    default:
      return n * 3;
  }
}

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// The fast labeller with this call's fair share of threads (LabelBatch:
// every pixel; session frames go through Session::label).
Result<ClassProbabilityImage> labelFrame(const Model& model, const RgbdFrame& frame, int threads) {
  FastLabellerOptions options = model.labeller->options();
  options.threads = threads;
  options.stride = 1;
  return model.labeller->label(frame, options);
}

void fillModelInfo(const Model& m, v1::ModelInfo* out) {
  out->set_name(m.name);
  out->set_version(m.version);
  out->set_file(m.file);
  convert::classTableToProto(m.forest->classes(), out->mutable_classes());
  for (const auto& [k, v] : m.parameters()) (*out->mutable_parameters())[k] = v;
}

}  // namespace

ServiceCore::ServiceCore(const ServerOptions& options)
    : options_(options),
      pool_(resolveThreadCount(options.threads)),
      models_(ModelRegistry::Options{options.model_dir, options.model_extension}),
      sessions_(SessionManager::Options{options.max_sessions, options.session_idle_timeout_s},
                pool_),
      started_(Clock::now()) {}

Result<std::unique_ptr<ServiceCore>> ServiceCore::create(const ServerOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  std::unique_ptr<ServiceCore> core(new ServiceCore(options));
  core->initial_scan_ = core->models_.rescan();
  for (const auto& e : core->initial_scan_.errors) {
    spdlog::warn("model file {} skipped: {}", e.file, e.status.toString());
  }
  core->expiry_thread_ = std::thread([c = core.get()] { c->expiryLoop(); });
  return core;
}

ServiceCore::~ServiceCore() {
  beginShutdown();
  {
    std::lock_guard<std::mutex> lock(expiry_mutex_);
    stop_expiry_ = true;
  }
  expiry_cv_.notify_all();
  if (expiry_thread_.joinable()) expiry_thread_.join();
  pool_.shutdown();
  sessions_.closeAll();
}

void ServiceCore::expiryLoop() {
  std::unique_lock<std::mutex> lock(expiry_mutex_);
  while (!stop_expiry_) {
    // Poll at a fraction of the timeout so expiry is prompt for short
    // timeouts (tests) and cheap for long ones.
    const double period_s = std::clamp(options_.session_idle_timeout_s / 4.0, 0.05, 1.0);
    expiry_cv_.wait_for(lock, std::chrono::duration<double>(period_s),
                        [this] { return stop_expiry_; });
    if (stop_expiry_) break;
    lock.unlock();
    for (const std::string& id : sessions_.expireIdle()) {
      metrics_.sessions_expired.fetch_add(1);
      spdlog::info("[session {}] closed after {:.1f} s idle", id, options_.session_idle_timeout_s);
    }
    lock.lock();
  }
}

std::size_t ServiceCore::labellingByteBudget() const {
  // Leave room for the ack's other fields and gRPC framing.
  const std::size_t margin = 64u << 10;
  return options_.max_message_bytes > margin ? options_.max_message_bytes - margin : 0;
}

double ServiceCore::uptimeS() const {
  return std::chrono::duration<double>(Clock::now() - started_).count();
}

// ------------------------------------------------------------------ models

Status ServiceCore::listModels(v1::ListModelsResponse* out) const {
  for (const auto& m : models_.list()) fillModelInfo(*m, out->add_models());
  return okStatus();
}

Status ServiceCore::reloadModels(v1::ReloadModelsResponse* out) {
  const ModelRegistry::ScanReport report = models_.rescan();
  for (const auto& m : report.models) fillModelInfo(*m, out->add_models());
  for (const auto& e : report.errors) {
    auto* err = out->add_errors();
    err->set_file(e.file);
    err->set_code(convert::codeToProto(e.status.code()));
    err->set_message(e.status.message());
  }
  spdlog::info("models rescanned: {} loaded, {} skipped", report.models.size(),
               report.errors.size());
  return okStatus();
}

// ---------------------------------------------------------------- sessions

void ServiceCore::fillSessionInfo(Session& s, v1::SessionInfo* out) {
  out->set_session_id(s.id());
  if (s.model()) {
    out->set_model(s.model()->name);
    out->set_model_version(s.model()->version);
  }
  s.readMap([&](const SemanticMap& map) {
    convert::classTableToProto(map.classTable(), out->mutable_classes());
    out->set_voxel_size_m(map.voxelSizeM());
    out->set_voxels(map.counts().occupied_voxels);
    out->set_memory_bytes(map.memoryUsageBytes());
    if (!s.model()) out->set_model(map.model().name);
  });
  out->set_frames_fused(s.frames_fused.load());
  out->set_frames_rejected(s.frames_rejected.load());
  out->set_idle_s(s.idleSeconds());
  out->set_created_unix_s(s.createdUnixS());
  out->set_active_streams(static_cast<std::uint32_t>(std::max(0, s.active_streams.load())));
  out->set_imported(s.imported());
  out->set_label_stride(static_cast<std::uint32_t>(s.labelStride()));
}

Status ServiceCore::createSession(const v1::CreateSessionRequest& request, v1::SessionInfo* out) {
  if (shuttingDown()) return unavailableError("server is shutting down");
  if (request.model().empty()) return invalidArgumentError("model: missing (see ListModels)");
  if (!request.session_id().empty())
    SEMMAP_RETURN_IF_ERROR(SessionManager::validateId(request.session_id()));
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<const Model> model, models_.find(request.model()));
  const ClassTable& classes = model->forest->classes();
  SEMMAP_ASSIGN_OR_RETURN(MapOptions map_options,
                          convert::mapOptionsFromProto(request.map_options(), classes.size()));
  SEMMAP_ASSIGN_OR_RETURN(
      SemanticMap map,
      SemanticMap::create(map_options, classes,
                          ModelInfo{model->name, "v" + std::to_string(model->version)}));
  if (request.label_stride() > static_cast<std::uint32_t>(FastLabellerOptions::kMaxStride)) {
    return invalidArgumentError("label_stride " + std::to_string(request.label_stride()) +
                                " must be in 0..16");
  }
  const int stride = request.label_stride() == 0 ? 1 : static_cast<int>(request.label_stride());
  SEMMAP_ASSIGN_OR_RETURN(
      std::shared_ptr<Session> session,
      sessions_.create(request.session_id(), model, std::move(map), false, stride));
  metrics_.sessions_created.fetch_add(1);
  spdlog::info("[session {}] created with model {} v{}, voxel {} m", session->id(), model->name,
               model->version, map_options.voxel_size_m);
  fillSessionInfo(*session, out);
  return okStatus();
}

Status ServiceCore::getSession(const std::string& id, v1::SessionInfo* out) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> s, sessions_.get(id));
  fillSessionInfo(*s, out);
  return okStatus();
}

Status ServiceCore::listSessions(v1::ListSessionsResponse* out) {
  for (const auto& s : sessions_.list()) fillSessionInfo(*s, out->add_sessions());
  return okStatus();
}

Status ServiceCore::closeSession(const std::string& id, v1::CloseSessionResponse* out) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> s, sessions_.close(id));
  fillSessionInfo(*s, out->mutable_final_info());
  spdlog::info("[session {}] closed after {} frames", id, s->frames_fused.load());
  return okStatus();
}

// ------------------------------------------------------------------ frames

void ServiceCore::submitFrame(const std::shared_ptr<Session>& session,
                              std::shared_ptr<const v1::FrameRequest> request, AckCallback done) {
  metrics_.frames_received.fetch_add(1);
  const Clock::time_point received = Clock::now();
  auto reject = [&](const Status& status) {
    metrics_.frames_rejected.fetch_add(1);
    session->frames_rejected.fetch_add(1);
    done(convert::frameErrorAck(request->sequence(), status));
  };
  if (shuttingDown()) return reject(unavailableError("server is shutting down"));
  const int depth = session->queue_depth.fetch_add(1) + 1;
  if (depth > options_.max_session_queue) {
    session->queue_depth.fetch_sub(1);
    return reject(resourceExhaustedError("session '" + session->id() + "' queue is full (" +
                                         std::to_string(options_.max_session_queue) +
                                         " frames waiting, max-session-queue); slow down"));
  }
  session->touch();
  std::shared_ptr<Session> keep = session;
  const bool queued =
      pool_.submit(session->lane(), [this, keep, request, done, received](int threads) {
        v1::FrameAck ack = processFrame(*keep, *request, threads, received);
        keep->queue_depth.fetch_sub(1);
        keep->touch();
        done(std::move(ack));
      });
  if (!queued) {
    session->queue_depth.fetch_sub(1);
    reject(unavailableError("server is shutting down"));
  }
}

v1::FrameAck ServiceCore::processFrame(Session& session, const v1::FrameRequest& request,
                                       int threads, Clock::time_point received) {
  const double queue_ms = msSince(received);
  auto fail = [&](const Status& status) {
    metrics_.frames_rejected.fetch_add(1);
    session.frames_rejected.fetch_add(1);
    v1::FrameAck ack = convert::frameErrorAck(request.sequence(), status);
    ack.mutable_timings()->set_queue_ms(queue_ms);
    ack.mutable_timings()->set_total_ms(msSince(received));
    ack.set_session_frames_fused(session.frames_fused.load());
    spdlog::debug("[session {}] frame {} rejected: {}", session.id(), request.sequence(),
                  status.toString());
    return ack;
  };
  if (session.closed()) return fail(abortedError("session '" + session.id() + "' was closed"));
  if (shuttingDown()) return fail(unavailableError("server is shutting down"));
  const std::shared_ptr<const Model>& model = session.model();
  if (!model) {
    return fail(failedPreconditionError("session '" + session.id() +
                                        "' was imported without a model and cannot label frames"));
  }
  const bool fuse = !request.skip_fusion();
  if (fuse && session.memory_bytes.load() > options_.max_session_memory_bytes) {
    return fail(resourceExhaustedError("session '" + session.id() + "' map uses " +
                                       std::to_string(session.memory_bytes.load()) +
                                       " bytes, over the per-session limit of " +
                                       std::to_string(options_.max_session_memory_bytes) +
                                       " (max-session-memory-mb); frame not fused"));
  }

  Stopwatch stage;
  convert::FrameOptions frame_options;
  frame_options.depth_range.min_depth_m = static_cast<float>(options_.min_depth_m);
  frame_options.depth_range.max_depth_m = static_cast<float>(options_.max_depth_m);
  frame_options.require_pose = fuse;
  Result<RgbdFrame> frame = convert::frameFromProto(request.frame(), frame_options);
  if (!frame.isOk()) return fail(frame.status());
  const double decode_ms = stage.elapsedMs();
  // A labelling that cannot be sent refuses the frame before it is fused, so
  // an ack never reports fused = true together with an error code.
  if (!v1::LabellingForm_IsValid(request.labelling())) {
    return fail(invalidArgumentError("labelling: unknown form " +
                                     std::to_string(static_cast<int>(request.labelling())) +
                                     " (frame not fused)"));
  }
  if (const std::uint64_t bytes = labellingPayloadBytes(
          static_cast<std::uint64_t>(frame->width()), static_cast<std::uint64_t>(frame->height()),
          model->forest->numClasses(), request.labelling());
      request.labelling() == v1::LABELLING_FLOAT && bytes > labellingByteBudget()) {
    return fail(resourceExhaustedError(
        "labelling: float probabilities need " + std::to_string(bytes) +
        " bytes, more than the message limit of " + std::to_string(labellingByteBudget()) +
        "; ask for LABELLING_QUANTISED (frame not fused)"));
  }
  stage.reset();
  Result<ClassProbabilityImage> labelling = session.label(*frame, threads);
  if (!labelling.isOk()) return fail(labelling.status());
  metrics_.frames_labelled.fetch_add(1);
  const double label_ms = stage.elapsedMs();

  // The labelling's buffers go back to the labeller when this frame is
  // done, fused or not, so the session's next frame writes into them
  // instead of faulting in 10 MB of fresh pages (docs/labelling.md).
  struct Recycle {
    const Session& session;
    ClassProbabilityImage& labelling;
    ~Recycle() { session.recycle(std::move(labelling)); }
  } recycle{session, *labelling};
  v1::FrameAck ack;
  ack.set_sequence(request.sequence());
  double fuse_ms = 0.0;
  if (fuse) {
    stage.reset();
    IntegrationStats stats;
    const Status fused = session.fuse(*frame, *labelling, &stats);
    if (!fused.isOk()) return fail(fused);
    fuse_ms = stage.elapsedMs();
    ack.set_fused(true);
    ack.set_points_fused(stats.points_integrated);
    ack.set_points_dropped(stats.points_out_of_depth_range + stats.points_outside_map);
    session.frames_fused.fetch_add(1);
    metrics_.frames_fused.fetch_add(1);
  }
  if (request.labelling() != v1::LABELLING_NONE) {
    const Status s = convert::labellingToProto(*labelling, request.labelling(),
                                               labellingByteBudget(), ack.mutable_labelling());
    if (!s.isOk()) {
      // Form and size were checked before fusion, so this is a bug; the
      // frame is fused, and the ack must not claim both fused and an error.
      spdlog::error("[session {}] frame {} fused but its labelling failed: {}", session.id(),
                    request.sequence(), s.toString());
      ack.clear_labelling();
      ack.set_message("labelling could not be encoded (see the server log)");
    }
  }
  auto* t = ack.mutable_timings();
  t->set_queue_ms(queue_ms);
  t->set_decode_ms(decode_ms);
  t->set_label_ms(label_ms);
  t->set_fuse_ms(fuse_ms);
  t->set_total_ms(msSince(received));
  ack.set_session_frames_fused(session.frames_fused.load());
  return ack;
}

// ------------------------------------------------------------------- batch

Result<ServiceCore::BatchJob> ServiceCore::startBatch(const v1::LabelBatchRequest& request) {
  if (shuttingDown()) return unavailableError("server is shutting down");
  if (request.model().empty()) return invalidArgumentError("model: missing (see ListModels)");
  if (request.frames_size() > options_.max_batch_frames) {
    return resourceExhaustedError(
        "batch of " + std::to_string(request.frames_size()) + " frames exceeds the limit of " +
        std::to_string(options_.max_batch_frames) + " (max-batch-frames)");
  }
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<const Model> model, models_.find(request.model()));
  BatchJob job;
  job.model = std::move(model);
  job.lane =
      pool_.createLane("batch " + std::to_string(batch_serial_.fetch_add(1) + 1), pool_.threads());
  return job;
}

void ServiceCore::submitBatchFrame(const BatchJob& job,
                                   std::shared_ptr<const v1::LabelBatchRequest> request, int index,
                                   LabelCallback done) {
  const Clock::time_point received = Clock::now();
  std::shared_ptr<const Model> model = job.model;
  auto work = [this, model, request, index, done, received](int threads) {
    const double queue_ms = msSince(received);
    if (shuttingDown())
      return done(convert::labelErrorResult(index, unavailableError("server is shutting down")));
    Stopwatch stage;
    convert::FrameOptions frame_options;
    frame_options.depth_range.min_depth_m = static_cast<float>(options_.min_depth_m);
    frame_options.depth_range.max_depth_m = static_cast<float>(options_.max_depth_m);
    frame_options.require_pose = false;
    Result<RgbdFrame> frame = convert::frameFromProto(request->frames(index), frame_options);
    if (!frame.isOk()) {
      return done(convert::labelErrorResult(
          index, frame.status().withContext("frames[" + std::to_string(index) + "]")));
    }
    const double decode_ms = stage.elapsedMs();
    stage.reset();
    Result<ClassProbabilityImage> labelling = labelFrame(*model, *frame, threads);
    if (!labelling.isOk()) return done(convert::labelErrorResult(index, labelling.status()));
    metrics_.frames_labelled.fetch_add(1);
    const double label_ms = stage.elapsedMs();
    v1::LabelResult result;
    result.set_index(static_cast<std::uint32_t>(index));
    const v1::LabellingForm form =
        request->labelling() == v1::LABELLING_NONE ? v1::LABELLING_ARGMAX : request->labelling();
    const Status s = convert::labellingToProto(*labelling, form, labellingByteBudget(),
                                               result.mutable_labelling());
    model->labeller->recycle(std::move(*labelling));
    if (!s.isOk()) return done(convert::labelErrorResult(index, s));
    auto* t = result.mutable_timings();
    t->set_queue_ms(queue_ms);
    t->set_decode_ms(decode_ms);
    t->set_label_ms(label_ms);
    t->set_total_ms(msSince(received));
    done(std::move(result));
  };
  if (!pool_.submit(job.lane, std::move(work))) {
    done(convert::labelErrorResult(index, unavailableError("server is shutting down")));
  }
}

// ------------------------------------------------------------ views/queries

Status ServiceCore::backProject(const v1::BackProjectRequest& request,
                                v1::BackProjectResponse* out) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session, sessions_.get(request.session_id()));
  Stopwatch total;
  DepthRange range;
  range.min_depth_m = static_cast<float>(options_.min_depth_m);
  range.max_depth_m = static_cast<float>(options_.max_depth_m);
  SEMMAP_ASSIGN_OR_RETURN(const convert::ViewRequest view,
                          convert::viewRequestFromProto(request, range));
  const int threads = std::max(1, pool_.threads() / 2);
  // Refuse a reply that cannot fit before rendering it: the cost of a view
  // grows with the pixels the client asks for, not with the map.
  const auto w = static_cast<std::uint64_t>(view.camera.width());
  const auto h = static_cast<std::uint64_t>(view.camera.height());
  const std::uint64_t reply_bytes =
      labellingPayloadBytes(
          w, h, session->readMap([](const SemanticMap& map) { return map.numClasses(); }),
          view.form) +
      (view.depth_m ? 0u : w * h * sizeof(float));
  if (reply_bytes > labellingByteBudget()) {
    return resourceExhaustedError(
        "BackProject: a " + std::to_string(w) + "x" + std::to_string(h) + " view needs " +
        std::to_string(reply_bytes) + " reply bytes, more than the message limit allows (" +
        std::to_string(labellingByteBudget()) + ", max-message-mb); ask for a smaller view" +
        (view.form == v1::LABELLING_ARGMAX ? "" : " or LABELLING_ARGMAX"));
  }
  if (!view.depth_m) {
    // No depth: render the map (z-buffered voxels) from the pose.
    ViewRenderOptions options;
    options.threads = threads;
    return session->withIndex([&](const MapIndex& index) -> Status {
      SEMMAP_ASSIGN_OR_RETURN(const RenderedView rendered,
                              renderView(index, view.camera, view.T_W_C, options));
      SEMMAP_RETURN_IF_ERROR(convert::renderedViewToProto(rendered, index.numClasses(), out));
      out->mutable_timings()->set_total_ms(total.elapsedMs());
      return okStatus();
    });
  }
  BackProjectionOptions options;
  options.threads = threads;
  options.with_distributions = view.form != v1::LABELLING_ARGMAX;
  return session->withIndex([&](const MapIndex& index) -> Status {
    SEMMAP_ASSIGN_OR_RETURN(
        const BackProjection projected,
        semmap::backProject(index, view.camera, view.T_W_C, *view.depth_m, options));
    SEMMAP_RETURN_IF_ERROR(convert::backProjectionToProto(projected, index.numClasses(), view.form,
                                                          labellingByteBudget(), out));
    out->mutable_timings()->set_total_ms(total.elapsedMs());
    return okStatus();
  });
}

namespace {

Result<ClassId> classByName(const ClassTable& classes, const std::string& name,
                            std::string_view field) {
  const std::optional<ClassId> id = classes.find(name);
  if (!id) {
    std::string known;
    for (const auto& c : classes.classes()) known += (known.empty() ? "" : ", ") + c.name;
    return notFoundError(std::string(field) + ": class '" + name +
                         "' is not in the map's classes (" + known + ")");
  }
  return *id;
}

}  // namespace

Status ServiceCore::queryObjects(const v1::QueryObjectsRequest& request,
                                 v1::QueryObjectsResponse* out) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session, sessions_.get(request.session_id()));
  switch (request.query_case()) {
    case v1::QueryObjectsRequest::kByClass: {
      const auto& q = request.by_class();
      SEMMAP_ASSIGN_OR_RETURN(const ObjectQueryOptions options, convert::objectQueryFromProto(q));
      return session->withIndex([&](const MapIndex& index) -> Status {
        SEMMAP_ASSIGN_OR_RETURN(const ClassId c,
                                classByName(index.map().classTable(), q.class_name(), "by_class"));
        SEMMAP_ASSIGN_OR_RETURN(const std::vector<MapObject> objects,
                                findObjects(index, c, options));
        for (const MapObject& o : objects) convert::mapObjectToProto(o, out->add_objects());
        return okStatus();
      });
    }
    case v1::QueryObjectsRequest::kNearest: {
      const auto& q = request.nearest();
      SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d p_W,
                              convert::finiteVecFromProto(q.point_w(), "nearest.point_W"));
      return session->withIndex([&](const MapIndex& index) -> Status {
        const ClassTable& classes = index.map().classTable();
        std::vector<ClassId> candidates;
        if (q.class_name().empty()) {
          for (int c = 1; c < classes.size(); ++c) candidates.push_back(static_cast<ClassId>(c));
        } else {
          SEMMAP_ASSIGN_OR_RETURN(const ClassId c, classByName(classes, q.class_name(), "nearest"));
          candidates.push_back(c);
        }
        std::optional<MapObject> best;
        double best_distance = 0.0;
        for (const ClassId c : candidates) {
          double distance = 0.0;
          Result<MapObject> o = nearestObject(index, c, p_W, {}, &distance);
          if (!o.isOk()) {
            if (o.status().code() == StatusCode::kNotFound) continue;
            return o.status();
          }
          if (!best || distance < best_distance) {
            best = std::move(o).value();
            best_distance = distance;
          }
        }
        if (best) {
          v1::MapObject* m = out->add_objects();
          convert::mapObjectToProto(*best, m);
          m->set_distance_m(best_distance);
        }
        return okStatus();
      });
    }
    case v1::QueryObjectsRequest::kClassAtPoint: {
      SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d p_W,
                              convert::finiteVecFromProto(request.class_at_point().point_w(),
                                                          "class_at_point.point_W"));
      return session->withIndex([&](const MapIndex& index) -> Status {
        Result<std::vector<float>> d = classDistributionAt(index, p_W);
        if (!d.isOk()) {
          if (d.status().code() == StatusCode::kNotFound) return okStatus();  // known = false
          return d.status();
        }
        convert::classBeliefsToProto(*d, index.map().classTable(), out);
        return okStatus();
      });
    }
    case v1::QueryObjectsRequest::kHistogram: {
      SEMMAP_ASSIGN_OR_RETURN(
          const Eigen::AlignedBox3d box_W,
          convert::boxFromProto(request.histogram().box_w(), "histogram.box_W"));
      return session->withIndex([&](const MapIndex& index) -> Status {
        SEMMAP_ASSIGN_OR_RETURN(const ClassHistogram h, classHistogram(index, box_W));
        convert::classHistogramToProto(h, index.map().classTable(), out);
        return okStatus();
      });
    }
    case v1::QueryObjectsRequest::QUERY_NOT_SET:
      break;
  }
  return invalidArgumentError("query: none of by_class, nearest, class_at_point, histogram is set");
}

Result<std::string> ServiceCore::exportMap(const std::string& session_id,
                                           const std::string& format) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session, sessions_.get(session_id));
  if (format == "smap" || format.empty()) {
    return session->readMap([](const SemanticMap& map) { return map.serialize(); });
  }
  if (format == "ot") {
    // OctoMap writes only to files: go through a private temp file.
    const fs::path tmp = fs::temp_directory_path() /
                         ("semmap-export-" + session_id + "-" +
                          std::to_string(Clock::now().time_since_epoch().count()) + ".ot");
    const Status written = session->readMap(
        [&](const SemanticMap& map) { return map.writeOctomapTree(tmp.string()); });
    if (!written.isOk()) return written;
    std::ifstream in(tmp, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    std::error_code ec;
    fs::remove(tmp, ec);
    if (!in) return internalError("export: reading back the temporary .ot file failed");
    return bytes.str();
  }
  if (format == "ply" || format == "json" || format == "png") {
    return session->withIndex([&](const MapIndex& index) -> Result<std::string> {
      if (format == "ply") return plyBytes(index);
      // JSON and the picture show the objects of every non-background class.
      std::vector<MapObject> objects;
      const ClassTable& classes = index.map().classTable();
      for (int c = 1; c < classes.size(); ++c) {
        SEMMAP_ASSIGN_OR_RETURN(std::vector<MapObject> of_class,
                                findObjects(index, static_cast<ClassId>(c)));
        objects.insert(objects.end(), of_class.begin(), of_class.end());
      }
      std::stable_sort(objects.begin(), objects.end(),
                       [](const MapObject& a, const MapObject& b) { return a.score > b.score; });
      if (format == "json") return objectsToJson(objects, classes, index.voxelSizeM());
      SEMMAP_ASSIGN_OR_RETURN(const cv::Mat rgb, renderTopDown(index, objects));
      cv::Mat bgr;
      std::vector<uchar> png;
      try {
        cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
        if (!cv::imencode(".png", bgr, png)) return internalError("export: PNG encoding failed");
      } catch (const std::exception& e) {
        return internalError(std::string("export: PNG encoding failed: ") + e.what());
      }
      return std::string(png.begin(), png.end());
    });
  }
  return invalidArgumentError("format '" + format +
                              "' is not supported (use smap, ot, ply, json or png)");
}

Status ServiceCore::importMap(const std::string& session_id, const std::string& model_name,
                              const std::string& bytes, v1::SessionInfo* out) {
  if (shuttingDown()) return unavailableError("server is shutting down");
  if (!session_id.empty()) SEMMAP_RETURN_IF_ERROR(SessionManager::validateId(session_id));
  if (bytes.empty()) return invalidArgumentError("data: the map file is empty");
  Result<SemanticMap> map = SemanticMap::deserialize(bytes, "imported map");
  if (!map.isOk()) {
    // A file that does not parse is the client's bad input, whatever the
    // engine calls it.
    return Status(map.status().code() == StatusCode::kDataLoss ? StatusCode::kInvalidArgument
                                                               : map.status().code(),
                  map.status().message());
  }
  std::shared_ptr<const Model> model;
  if (!model_name.empty()) {
    SEMMAP_ASSIGN_OR_RETURN(model, models_.find(model_name));
    if (!(model->forest->classes() == map->classTable())) {
      return invalidArgumentError("model '" + model_name +
                                  "' has different classes from the imported map");
    }
  }
  SEMMAP_ASSIGN_OR_RETURN(
      std::shared_ptr<Session> session,
      sessions_.create(session_id, std::move(model), std::move(map).value(), true));
  metrics_.sessions_created.fetch_add(1);
  spdlog::info("[session {}] imported ({} bytes)", session->id(), bytes.size());
  fillSessionInfo(*session, out);
  return okStatus();
}

Status ServiceCore::saveMap(const v1::SaveMapRequest& request, v1::SaveMapResponse* out) {
  if (options_.map_dir.empty()) {
    return failedPreconditionError("SaveMap is disabled: the server was started without --map-dir");
  }
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> session, sessions_.get(request.session_id()));
  const std::string name = request.file_name().empty()
                               ? session->id() + std::string(kMapFileExtension)
                               : request.file_name();
  SEMMAP_RETURN_IF_ERROR(validateMapFileName(name));
  const fs::path path = fs::path(options_.map_dir) / name;
  const std::string bytes =
      session->readMap([](const SemanticMap& map) { return map.serialize(); });
  // Write then rename, so a reader never sees half a file.
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!f) return internalError("SaveMap: writing " + name + " into the map directory failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return internalError("SaveMap: renaming " + name + " failed: " + ec.message());
  out->set_path(path.string());
  out->set_bytes(bytes.size());
  spdlog::info("[session {}] map saved to {} ({} bytes)", session->id(), path.string(),
               bytes.size());
  return okStatus();
}

// ----------------------------------------------------------- observability

LiveGauges ServiceCore::liveGauges() {
  LiveGauges g;
  for (const auto& s : sessions_.list()) {
    g.sessions.push_back(
        {s->id(), s->frames_fused.load(), s->memory_bytes.load(), s->queue_depth.load()});
    g.active_streams += s->active_streams.load();
  }
  g.worker_queue_depth = pool_.queuedTasks();
  g.worker_threads = pool_.threads();
  g.models = models_.size();
  return g;
}

Status ServiceCore::getStats(v1::Stats* out) {
  for (const RpcMetrics& m : metrics_.rpcs()) {
    auto* r = out->add_rpcs();
    r->set_method(m.method);
    r->set_calls(m.calls);
    for (const auto& [code, n] : m.codes) (*r->mutable_codes())[code] = n;
    auto* h = r->mutable_latency();
    for (double b : kLatencyBucketsMs) h->add_upper_bounds_ms(b);
    for (std::uint64_t c : m.latency.counts) h->add_counts(c);
    h->set_count(m.latency.count);
    h->set_sum_ms(m.latency.sum_ms);
  }
  out->set_frames_received(metrics_.frames_received.load());
  out->set_frames_fused(metrics_.frames_fused.load());
  out->set_frames_rejected(metrics_.frames_rejected.load());
  out->set_frames_labelled(metrics_.frames_labelled.load());
  out->set_sessions_created(metrics_.sessions_created.load());
  out->set_sessions_expired(metrics_.sessions_expired.load());
  const LiveGauges g = liveGauges();
  out->set_sessions(static_cast<std::uint32_t>(g.sessions.size()));
  out->set_worker_queue_depth(static_cast<std::uint32_t>(g.worker_queue_depth));
  out->set_worker_threads(static_cast<std::uint32_t>(g.worker_threads));
  std::uint64_t memory = 0;
  for (const auto& s : g.sessions) {
    auto* ss = out->add_session_stats();
    ss->set_session_id(s.id);
    ss->set_frames_fused(s.frames_fused);
    ss->set_memory_bytes(s.memory_bytes);
    ss->set_queue_depth(static_cast<std::uint32_t>(std::max(0, s.queue_depth)));
    memory += s.memory_bytes;
  }
  out->set_memory_bytes(memory);
  out->set_uptime_s(uptimeS());
  out->set_version(std::string(versionString()));
  return okStatus();
}

std::string ServiceCore::renderPrometheus() {
  return metrics_.renderPrometheus(liveGauges(), uptimeS());
}

}  // namespace semmap::server
