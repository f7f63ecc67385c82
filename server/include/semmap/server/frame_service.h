#pragma once

/// @file
/// Frames: StreamFrames (label and fuse into a session) and LabelBatch
/// (label only, no session), on protobuf messages but without gRPC.
///
/// A streamed frame is admitted here (shutdown, session queue limit), then
/// goes through two stages: (1) decode (proto/convert) and Session::label,
/// in the session's label lane; (2) Session::integrate (or the journaled
/// fuse) and the ack, in the session's lane. Both lanes run one task at a
/// time in arrival order, so acks stay in order while frame N+1 is labelled
/// during the fusion of frame N (ServerOptions::overlap_label_fuse; off, both
/// stages run in one task of the session's lane). Batch frames share one lane
/// per call that may use every worker.
///
/// Thread safe: every method may be called from any thread. Completion
/// callbacks run on a worker thread (or inline when the frame is rejected
/// before queueing) and must be quick and must not throw.

#include <chrono>
#include <functional>
#include <memory>

#include "semmap/core/result.h"
#include "semmap/server/service_context.h"
#include "semmap/v1/mapping_service.pb.h"

namespace semmap::server {

class FrameService {
 public:
  explicit FrameService(ServiceContext& context) : ctx_(context) {}

  // ---- streams
  using AckCallback = std::function<void(v1::FrameAck ack)>;
  /// Queues one frame for `session` (in its lane, so frames of all its
  /// streams are fused one at a time in arrival order). `done` is called
  /// exactly once: inline when the frame is rejected before queueing (session
  /// queue full: RESOURCE_EXHAUSTED ack; shutdown), else from a worker.
  void submitFrame(const std::shared_ptr<Session>& session,
                   std::shared_ptr<const v1::FrameRequest> request, AckCallback done);

  // ---- batch labelling
  struct BatchJob {
    std::shared_ptr<const Model> model;
    std::shared_ptr<WorkerPool::Lane> lane;
  };
  /// Checks the model and the frame count (kResourceExhausted beyond
  /// max_batch_frames) and opens a lane that may use every worker.
  Result<BatchJob> startBatch(const v1::LabelBatchRequest& request);
  using LabelCallback = std::function<void(v1::LabelResult result)>;
  /// Labels frame `index` of `request`; `done` exactly once (from a worker,
  /// or inline at shutdown).
  void submitBatchFrame(const BatchJob& job, std::shared_ptr<const v1::LabelBatchRequest> request,
                        int index, LabelCallback done);

 private:
  using Clock = std::chrono::steady_clock;
  struct FrameTimings;
  struct LabelledFrame;

  /// Stage 1 of a streamed frame: admission, decoding, labelling (in the
  /// session's label lane, or with stage 2 in one task of its lane).
  LabelledFrame labelStage(Session& session, std::shared_ptr<const v1::FrameRequest> request,
                           int threads, Clock::time_point received);
  /// Stage 2: fusion and the ack; in the session's lane, in arrival order.
  v1::FrameAck fuseStage(Session& session, LabelledFrame& labelled);
  /// A resend at or below the session's last fused sequence.
  static bool isDuplicate(const Session& session, const v1::FrameRequest& request);
  /// The fusion itself: Session::integrate, or with --data-dir the journaled fuse.
  Result<IntegrationStats> fuseFrame(Session& session, std::uint64_t frame_sequence,
                                     const RgbdFrame& frame,
                                     const ClassProbabilityImage& probabilities);
  /// Why a frame cannot be fused now, or OK.
  Status checkAdmissible(const Session& session, bool fuse) const;
  v1::FrameAck rejectFrame(Session& session, std::uint64_t sequence, const Status& status,
                           const FrameTimings& timings);
  v1::LabelResult labelBatchFrame(const Model& model, const v1::LabelBatchRequest& request,
                                  int index, int threads, Clock::time_point received);

  ServiceContext& ctx_;
  std::atomic<int> batch_serial_{0};
  std::atomic<int> labelling_{0};  ///< stage-1 labellings running now
};

}  // namespace semmap::server
