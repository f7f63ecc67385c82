#include "frame_stream_reactor.h"

#include <memory>

#include "ordered_write_reactor.h"

namespace semmap::server {
namespace {

// At most max_stream_inflight frames are unacknowledged: beyond that the
// reactor stops reading and gRPC flow control pushes back on the client.
// The first request names the session; acks are written in request order
// by the OrderedWriteReactor base.
class FrameStreamReactor final
    : public OrderedWriteReactor<grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>,
                                 v1::FrameAck> {
 public:
  FrameStreamReactor(MappingServiceImpl& service, CallerIdentity caller, StreamSlotPtr slot,
                     std::string routing_key)
      : OrderedWriteReactor(service, "StreamFrames"),
        max_inflight_(service.core().options().max_stream_inflight),
        max_session_streams_(service.core().options().max_streams_per_session),
        caller_(std::move(caller)),
        slot_(std::move(slot)),
        routing_key_(std::move(routing_key)) {
    registerStream();
    beginRead();
  }

  void OnReadDone(bool ok) override {
    guarded([&] { handleRead(ok); });
  }

  void requestStop() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      setFinalLocked(grpc::Status(grpc::StatusCode::UNAVAILABLE, "server is shutting down"));
    }
    pump();
  }

 private:
  void onDone() override {
    if (session_) session_->streamClosed();
  }

  bool canFinishLocked() const override {
    return (reads_done_ || have_final_) && (!reading_ || have_final_);
  }

  bool mayReadLocked() const {
    return !have_final_ && !reads_done_ && !reading_ && in_flight_ < max_inflight_;
  }

  void beginRead() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      reading_ = true;
      enterGrpcLocked();
    }
    StartRead(&request_);
    leaveGrpc();
    pump();
  }

  void handleRead(bool ok) {
    std::shared_ptr<v1::FrameRequest> request;
    std::uint64_t slot = 0;
    {
      std::lock_guard<std::mutex> lock(mu_);
      reading_ = false;
      if (!ok) {
        reads_done_ = true;  // the client half-closed (or the call died)
      } else if (!have_final_) {
        request = std::make_shared<v1::FrameRequest>(std::move(request_));
        request_.Clear();
        const Status s = attachSessionLocked(*request);
        if (!s.isOk()) {
          setFinalLocked(convert::toGrpcStatus(s));
          request.reset();
        } else {
          slot = startOrderedWorkLocked();
        }
      }
    }
    if (request) {
      service_.core().frameService().submitFrame(session_, request, [this, slot](v1::FrameAck ack) {
        replyOrdered(slot, std::move(ack));
      });
    }
    bool read_more = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      read_more = ok && mayReadLocked();
      if (!read_more && ok && !have_final_ && !reads_done_) paused_ = true;
    }
    if (read_more) {
      beginRead();
    } else {
      pump();
    }
  }

  // The first request names the session; later ones may repeat it.
  Status attachSessionLocked(const v1::FrameRequest& request) {
    SEMMAP_RETURN_IF_ERROR(service_.core().context().checkRunning());
    if (!session_) {
      if (request.session_id().empty()) {
        return invalidArgumentError(
            "session_id: the first FrameRequest of a stream must name the session");
      }
      if (!routing_key_.empty() && request.session_id() != routing_key_) {
        return invalidArgumentError(std::string(kSessionKeyHeader) + " '" + routing_key_ +
                                    "' differs from session_id '" + request.session_id() +
                                    "' (the proxy routes the stream by the header)");
      }
      SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<Session> found,
                              service_.core().context().findSession(caller_, request.session_id()));
      // Held from here until onDone (an idle stream still costs a reactor
      // and a place in the session's table).
      if (!found->tryOpenStream(max_session_streams_)) {
        return resourceExhaustedError("session '" + found->id() + "' has " +
                                      std::to_string(max_session_streams_) +
                                      " open streams (max-streams-per-session); finish one first");
      }
      session_ = std::move(found);
      session_id_ = session_->id();
    } else if (!request.session_id().empty() && request.session_id() != session_->id()) {
      return invalidArgumentError("session_id: changed mid-stream from '" + session_->id() +
                                  "' to '" + request.session_id() +
                                  "' (open one stream per session)");
    }
    if (session_->closed())
      return abortedError("session '" + session_->id() + "' was closed during the stream");
    return okStatus();
  }

  // An ack was queued: end the stream if its session closed meanwhile, and
  // resume reading if back-pressure had paused it.
  void afterReply() override {
    bool resume = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (session_ && session_->closed()) {
        setFinalLocked(
            grpc::Status(grpc::StatusCode::ABORTED, "session '" + session_->id() + "' was closed"));
      }
      resume = paused_ && mayReadLocked();
      if (resume) paused_ = false;
    }
    if (resume) {
      beginRead();
    } else {
      pump();
    }
  }

  const int max_inflight_;
  const int max_session_streams_;
  const CallerIdentity caller_;
  const StreamSlotPtr slot_;       // the tenant's stream place, released with the reactor
  const std::string routing_key_;  // x-semmap-session, empty when absent
  v1::FrameRequest request_;       // the outstanding read's buffer
  std::shared_ptr<Session> session_;
  bool reading_ = false;
  bool paused_ = false;
  bool reads_done_ = false;
};

}  // namespace

grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>* newFrameStreamReactor(
    MappingServiceImpl& service, const CallerIdentity& caller, StreamSlotPtr slot,
    std::string routing_key) {
  return new FrameStreamReactor(service, caller, std::move(slot), std::move(routing_key));
}

}  // namespace semmap::server
