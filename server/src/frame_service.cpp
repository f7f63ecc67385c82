#include "semmap/server/frame_service.h"

#include <algorithm>
#include <optional>

#include <spdlog/spdlog.h>

#include "convert/frames.h"
#include "convert/labellings.h"
#include "convert/status.h"
#include "semmap/core/timer.h"

namespace semmap::server {
namespace {

// Fusion needs the pose; labelling alone does not.
convert::FrameOptions frameOptions(const ServiceContext& ctx, bool require_pose) {
  convert::FrameOptions options;
  options.depth_range = ctx.depthRange();
  options.require_pose = require_pose;
  return options;
}

}  // namespace

struct FrameService::FrameTimings {
  Clock::time_point received;
  double queue_ms = 0.0;
  double decode_ms = 0.0;
  double label_ms = 0.0;
  double fuse_ms = 0.0;

  void fill(v1::StageTimings* t, bool stages) const {
    t->set_queue_ms(queue_ms);
    if (stages) {
      t->set_decode_ms(decode_ms);
      t->set_label_ms(label_ms);
      t->set_fuse_ms(fuse_ms);
    }
    t->set_total_ms(msSince(received));
  }
};

// ------------------------------------------------------------------ frames

// A streamed frame between its two stages. Stage 1 (label) fills it; stage
// 2 (fuse and ack) reads it in the session's lane, in arrival order. A
// frame that failed or was a duplicate in stage 1 still passes through
// stage 2, so its ack keeps its place in the order.
struct FrameService::LabelledFrame {
  std::shared_ptr<const v1::FrameRequest> request;
  FrameTimings timings;
  Status status = okStatus();  ///< stage 1's error, answered by stage 2
  bool duplicate = false;
  std::optional<RgbdFrame> frame;
  std::optional<ClassProbabilityImage> labelling;
  Clock::time_point labelled_at;
};

void FrameService::submitFrame(const std::shared_ptr<Session>& session,
                               std::shared_ptr<const v1::FrameRequest> request, AckCallback done) {
  ctx_.metrics.frames_received.fetch_add(1);
  const Clock::time_point received = Clock::now();
  auto reject = [&](const Status& status) {
    ctx_.metrics.frames_rejected.fetch_add(1);
    session->countRejected();
    done(convert::frameErrorAck(request->sequence(), status));
  };
  if (ctx_.shuttingDown()) return reject(unavailableError("server is shutting down"));
  if (!session->tryEnterQueue(ctx_.options.max_session_queue)) {
    return reject(resourceExhaustedError("session '" + session->id() + "' queue is full (" +
                                         std::to_string(ctx_.options.max_session_queue) +
                                         " frames waiting, max-session-queue); slow down"));
  }
  session->touch();
  std::shared_ptr<Session> keep = session;
  // Stage 2 and the ack, in the session's lane.
  auto finish = [this, keep, done](LabelledFrame& labelled) {
    v1::FrameAck ack = fuseStage(*keep, labelled);
    keep->leaveQueue();
    keep->touch();
    done(std::move(ack));
    if (ctx_.durability) ctx_.durability->maybeScheduleSnapshot(keep, /*idle_check=*/false);
  };
  bool queued = false;
  if (!ctx_.options.overlap_label_fuse) {
    // Both stages in one task of the session's lane.
    queued =
        ctx_.pool.submit(session->lane(), [this, keep, request, received, finish](int threads) {
          LabelledFrame labelled = labelStage(*keep, request, threads, received);
          finish(labelled);
        });
  } else {
    // Stage 1 in the session's label lane (one labelling at a time, so a
    // session's labellings never compete with each other), then stage 2 in
    // its fusion lane: frame N+1 is labelled while frame N is fused. The
    // label lane is FIFO with one task at a time, so stage-2 tasks are
    // queued in arrival order.
    queued = ctx_.pool.submit(
        session->labelLane(), [this, keep, request, received, finish](int threads) {
          auto labelled =
              std::make_shared<LabelledFrame>(labelStage(*keep, request, threads, received));
          // A follow-up is accepted while the pool drains at shutdown, so
          // an accepted frame is answered in order by its fusion lane.
          const bool fused_later = ctx_.pool.submitFollowUp(
              keep->lane(), [labelled, finish](int) { finish(*labelled); });
          if (!fused_later) {
            // Unreachable while this task runs on the pool; answer anyway.
            labelled->status = unavailableError("server is shutting down");
            labelled->labelling.reset();
            finish(*labelled);
          }
        });
  }
  if (!queued) {
    session->leaveQueue();
    reject(unavailableError("server is shutting down"));
  }
}

Status FrameService::checkAdmissible(const Session& session, bool fuse) const {
  if (session.closed()) return abortedError("session '" + session.id() + "' was closed");
  SEMMAP_RETURN_IF_ERROR(ctx_.checkRunning());
  SEMMAP_RETURN_IF_ERROR(session.checkCanLabel());
  if (fuse && ctx_.durability) SEMMAP_RETURN_IF_ERROR(ctx_.durability->checkWritable(session));
  const std::uint64_t memory = session.counters().memory_bytes;
  if (fuse && memory > ctx_.options.max_session_memory_bytes) {
    return resourceExhaustedError("session '" + session.id() + "' map uses " +
                                  std::to_string(memory) +
                                  " bytes, over the per-session limit of " +
                                  std::to_string(ctx_.options.max_session_memory_bytes) +
                                  " (max-session-memory-mb); frame not fused");
  }
  return okStatus();
}

v1::FrameAck FrameService::rejectFrame(Session& session, std::uint64_t sequence,
                                       const Status& status, const FrameTimings& timings) {
  ctx_.metrics.frames_rejected.fetch_add(1);
  session.countRejected();
  v1::FrameAck ack = convert::frameErrorAck(sequence, status);
  timings.fill(ack.mutable_timings(), false);
  ack.set_session_frames_fused(session.counters().frames_fused);
  spdlog::debug("[session {}] frame {} rejected: {}", session.id(), sequence, status.toString());
  return ack;
}

bool FrameService::isDuplicate(const Session& session, const v1::FrameRequest& request) {
  const std::uint64_t frame_sequence = request.session_sequence();
  return !request.skip_fusion() && frame_sequence != 0 &&
         frame_sequence <= session.lastFrameSequence();
}

FrameService::LabelledFrame FrameService::labelStage(
    Session& session, std::shared_ptr<const v1::FrameRequest> request, int threads,
    Clock::time_point received) {
  LabelledFrame out;
  out.request = std::move(request);
  out.timings = FrameTimings{.received = received, .queue_ms = msSince(received)};
  const v1::FrameRequest& r = *out.request;
  const bool fuse = !r.skip_fusion();
  auto fail = [&](Status status) {
    out.status = std::move(status);
    return std::move(out);
  };
  // A resend of a fused frame costs no labelling (stage 2 checks again,
  // after the frames before it).
  if (isDuplicate(session, r)) {
    out.duplicate = true;
    return out;
  }
  if (const Status s = checkAdmissible(session, fuse); !s.isOk()) return fail(s);

  Stopwatch stage;
  Result<RgbdFrame> frame = convert::frameFromProto(r.frame(), frameOptions(ctx_, fuse));
  if (!frame.isOk()) return fail(frame.status());
  out.timings.decode_ms = stage.elapsedMs();
  // A labelling that cannot be sent refuses the frame before it is fused, so
  // an ack never reports fused = true together with an error code.
  if (!v1::LabellingForm_IsValid(r.labelling())) {
    return fail(invalidArgumentError("labelling: unknown form " +
                                     std::to_string(static_cast<int>(r.labelling())) +
                                     " (frame not fused)"));
  }
  if (const std::uint64_t bytes = convert::labellingPayloadBytes(
          static_cast<std::uint64_t>(frame->width()), static_cast<std::uint64_t>(frame->height()),
          session.model()->forest->numClasses(), r.labelling());
      r.labelling() == v1::LABELLING_FLOAT && bytes > ctx_.labellingByteBudget()) {
    return fail(resourceExhaustedError(
        "labelling: float probabilities need " + std::to_string(bytes) +
        " bytes, more than the message limit of " + std::to_string(ctx_.labellingByteBudget()) +
        "; ask for LABELLING_QUANTISED (frame not fused)"));
  }

  // The pool's fair share counts this session's running fusion as a task;
  // the labeller's threads are its own, so while labelling alone it takes
  // every core (the fusion thread overlaps it), and k concurrent labellings
  // share the cores k ways.
  const int labelling_now = labelling_.fetch_add(1) + 1;
  const int label_threads = std::max(threads, ctx_.pool.threads() / labelling_now);
  stage.reset();
  Result<ClassProbabilityImage> labelling = session.label(*frame, label_threads);
  labelling_.fetch_sub(1);
  if (!labelling.isOk()) return fail(labelling.status());
  ctx_.metrics.frames_labelled.fetch_add(1);
  out.timings.label_ms = stage.elapsedMs();
  out.frame = std::move(frame).value();
  out.labelling = std::move(labelling).value();
  out.labelled_at = Clock::now();
  return out;
}

v1::FrameAck FrameService::fuseStage(Session& session, LabelledFrame& labelled) {
  const v1::FrameRequest& request = *labelled.request;
  FrameTimings& timings = labelled.timings;
  if (labelled.labelling) timings.queue_ms += msSince(labelled.labelled_at);
  // The labelling's buffers go back to the labeller when this frame is
  // done, fused or not, so the session's next frame writes into them
  // instead of faulting in 10 MB of fresh pages (docs/labelling.md).
  struct Recycle {
    const Session& session;
    std::optional<ClassProbabilityImage>& labelling;
    ~Recycle() {
      if (labelling) session.recycle(std::move(*labelling));
    }
  } recycle{session, labelled.labelling};
  auto fail = [&](const Status& status) {
    return rejectFrame(session, request.sequence(), status, timings);
  };
  const std::uint64_t frame_sequence = request.session_sequence();
  if (labelled.duplicate || isDuplicate(session, request)) {
    // Already fused (a resend after a reconnect or a restart): acknowledge
    // it without counting its evidence twice.
    v1::FrameAck ack;
    ack.set_sequence(request.sequence());
    ack.set_session_sequence(frame_sequence);
    ack.set_duplicate(true);
    timings.fill(ack.mutable_timings(), false);
    ack.set_session_frames_fused(session.counters().frames_fused);
    return ack;
  }
  if (!labelled.status.isOk()) return fail(labelled.status);
  const bool fuse = !request.skip_fusion();
  // Again: the frames fused since stage 1 may have closed the session or
  // taken the map over its memory limit.
  if (const Status s = checkAdmissible(session, fuse); !s.isOk()) return fail(s);

  const ClassProbabilityImage& probabilities = *labelled.labelling;
  v1::FrameAck ack;
  ack.set_sequence(request.sequence());
  ack.set_session_sequence(frame_sequence);
  if (fuse) {
    Stopwatch stage;
    Result<IntegrationStats> stats =
        fuseFrame(session, frame_sequence, *labelled.frame, probabilities);
    if (!stats.isOk()) return fail(stats.status());
    if (frame_sequence != 0) session.setLastFrameSequence(frame_sequence);
    timings.fuse_ms = stage.elapsedMs();
    ack.set_fused(true);
    ack.set_points_fused(stats->points_integrated);
    ack.set_points_dropped(stats->points_out_of_depth_range + stats->points_outside_map);
    ctx_.metrics.frames_fused.fetch_add(1);
  }
  if (request.labelling() != v1::LABELLING_NONE) {
    const Status s = convert::labellingToProto(probabilities, request.labelling(),
                                               ctx_.labellingByteBudget(), ack.mutable_labelling());
    if (!s.isOk()) {
      // Form and size were checked before fusion, so this is a bug; the
      // frame is fused, and the ack must not claim both fused and an error.
      spdlog::error("[session {}] frame {} fused but its labelling failed: {}", session.id(),
                    request.sequence(), s.toString());
      ack.clear_labelling();
      ack.set_message("labelling could not be encoded (see the server log)");
    }
  }
  timings.fill(ack.mutable_timings(), true);
  ack.set_session_frames_fused(session.counters().frames_fused);
  return ack;
}

Result<IntegrationStats> FrameService::fuseFrame(Session& session, std::uint64_t frame_sequence,
                                                 const RgbdFrame& frame,
                                                 const ClassProbabilityImage& probabilities) {
  if (!ctx_.durability)
    return session.integrate(frame, probabilities, ctx_.options.max_session_memory_bytes);
  IntegrationStats stats;
  SEMMAP_RETURN_IF_ERROR(
      ctx_.durability->fuse(session, frame_sequence, frame, probabilities, &stats));
  return stats;
}

// ------------------------------------------------------------------- batch

Result<FrameService::BatchJob> FrameService::startBatch(const v1::LabelBatchRequest& request) {
  SEMMAP_RETURN_IF_ERROR(ctx_.checkRunning());
  if (request.model().empty()) return invalidArgumentError("model: missing (see ListModels)");
  if (request.frames_size() > ctx_.options.max_batch_frames) {
    return resourceExhaustedError(
        "batch of " + std::to_string(request.frames_size()) + " frames exceeds the limit of " +
        std::to_string(ctx_.options.max_batch_frames) + " (max-batch-frames)");
  }
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<const Model> model, ctx_.models.find(request.model()));
  BatchJob job;
  job.model = std::move(model);
  job.lane = ctx_.pool.createLane("batch " + std::to_string(batch_serial_.fetch_add(1) + 1),
                                  ctx_.pool.threads());
  return job;
}

void FrameService::submitBatchFrame(const BatchJob& job,
                                    std::shared_ptr<const v1::LabelBatchRequest> request, int index,
                                    LabelCallback done) {
  const Clock::time_point received = Clock::now();
  std::shared_ptr<const Model> model = job.model;
  auto work = [this, model, request, index, done, received](int threads) {
    done(labelBatchFrame(*model, *request, index, threads, received));
  };
  if (!ctx_.pool.submit(job.lane, std::move(work))) {
    done(convert::labelErrorResult(index, unavailableError("server is shutting down")));
  }
}

v1::LabelResult FrameService::labelBatchFrame(const Model& model,
                                              const v1::LabelBatchRequest& request, int index,
                                              int threads, Clock::time_point received) {
  FrameTimings timings{.received = received, .queue_ms = msSince(received)};
  if (const Status s = ctx_.checkRunning(); !s.isOk()) return convert::labelErrorResult(index, s);
  Stopwatch stage;
  Result<RgbdFrame> frame =
      convert::frameFromProto(request.frames(index), frameOptions(ctx_, /*require_pose=*/false));
  if (!frame.isOk()) {
    return convert::labelErrorResult(
        index, frame.status().withContext("frames[" + std::to_string(index) + "]"));
  }
  timings.decode_ms = stage.elapsedMs();
  stage.reset();
  Result<ClassProbabilityImage> labelling = model.label(*frame, threads, 1);
  if (!labelling.isOk()) return convert::labelErrorResult(index, labelling.status());
  ctx_.metrics.frames_labelled.fetch_add(1);
  timings.label_ms = stage.elapsedMs();
  v1::LabelResult result;
  result.set_index(static_cast<std::uint32_t>(index));
  const Status s =
      convert::labellingToProto(*labelling, convert::formOrArgmax(request.labelling()),
                                ctx_.labellingByteBudget(), result.mutable_labelling());
  model.labeller->recycle(std::move(*labelling));
  if (!s.isOk()) return convert::labelErrorResult(index, s);
  timings.fill(result.mutable_timings(), true);
  return result;
}

}  // namespace semmap::server
