#pragma once

// The write half every streaming reactor that answers work finishing on
// worker threads shares (StreamFrames, LabelBatch): replies are queued under
// a slot number and written one at a time in slot order, and Finish comes
// exactly once, when no work is in flight, nothing is left to write (or the
// client is gone) and the subclass agrees (canFinishLocked).
//
// Follows the gRPC callback examples (route_guide): the reactor owns its
// buffers, treats ok == false as the end, and deletes itself in OnDone.
// All state sits behind mu_; gRPC is only called with mu_ released, and
// calls_ counts such calls in progress so Finish (after which OnDone may
// delete the reactor) waits until none is. Every callback runs behind the
// exception firewall; an escaped exception finishes the call with INTERNAL.

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include <grpcpp/grpcpp.h>

#include "mapping_service.h"
#include "semmap/core/timer.h"
#include "semmap/server/grpc_status.h"

namespace semmap::server {

template <typename GrpcReactor, typename Reply>
class OrderedWriteReactor : public GrpcReactor, public StoppableReactor {
 public:
  void OnWriteDone(bool ok) override {
    guarded([&] {
      {
        std::lock_guard<std::mutex> lock(mu_);
        writing_ = false;
        if (!ok) {
          // The client is gone; nothing more can be written.
          broken_ = true;
          setFinalLocked(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
        }
      }
      pump();
    });
  }

  void OnCancel() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      broken_ = true;
      setFinalLocked(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"));
    }
    pump();
  }

  void OnDone() override {
    runGuardedVoid(method_, session_id_, [&] {
      service_.unregisterStream(this);
      onDone();
    });
    delete this;
  }

 protected:
  OrderedWriteReactor(MappingServiceImpl& service, const char* method)
      : service_(service), method_(method) {}

  /// Call at the end of the subclass constructor (registration may call
  /// requestStop at once, which must reach the subclass).
  void registerStream() { service_.registerStream(this); }

  /// Subclass clean-up in OnDone, before the reactor is deleted.
  virtual void onDone() {}
  /// Subclass conditions for Finish besides "no work in flight, nothing to
  /// write" (mu_ held).
  virtual bool canFinishLocked() const { return true; }
  /// Called after a reply was queued (mu_ released); the default writes.
  virtual void afterReply() { pump(); }

  /// The first final status wins (mu_ held).
  void setFinalLocked(grpc::Status status) {
    if (!have_final_) {
      have_final_ = true;
      final_status_ = std::move(status);
    }
  }

  /// Work whose reply is written in the order the work started: returns
  /// its slot (mu_ held).
  std::uint64_t startOrderedWorkLocked() {
    ++in_flight_;
    return next_slot_++;
  }
  /// `n` pieces of work whose replies are written as they come (mu_ held).
  void startUnorderedWorkLocked(int n) { in_flight_ += n; }

  /// The reply of ordered work (any thread).
  void replyOrdered(std::uint64_t slot, Reply reply) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      queueReplyLocked(slot, std::move(reply));
    }
    afterReply();
  }
  /// The reply of unordered work (any thread): next in line.
  void replyUnordered(Reply reply) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      queueReplyLocked(next_slot_++, std::move(reply));
    }
    afterReply();
  }

  /// Brackets a gRPC call the subclass makes with mu_ released (StartRead):
  /// counted, so Finish waits until it returned.
  void enterGrpcLocked() { ++calls_; }
  void leaveGrpc() {
    std::lock_guard<std::mutex> lock(mu_);
    --calls_;
  }

  /// Runs a reactor callback behind the firewall; INTERNAL when it threw.
  template <typename F>
  void guarded(F&& body) {
    if (!runGuardedVoid(method_, session_id_, std::forward<F>(body))) failInternal();
  }

  /// Starts the next write, or Finish when everything is done. Safe to
  /// call from any thread at any time.
  void pump() {
    for (;;) {
      enum class Action { kNone, kWrite, kFinish } action = Action::kNone;
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (finished_ || calls_ > 0 || writing_) return;
        const auto next = ready_.find(next_write_);
        if (!broken_ && next != ready_.end()) {
          current_ = std::move(next->second);
          ready_.erase(next);
          ++next_write_;
          writing_ = true;
          ++calls_;
          action = Action::kWrite;
        } else if (in_flight_ == 0 && (broken_ || ready_.empty()) && canFinishLocked()) {
          finished_ = true;
          ++calls_;
          if (!have_final_) final_status_ = grpc::Status::OK;
          action = Action::kFinish;
        }
      }
      if (action == Action::kNone) return;
      if (action == Action::kWrite) {
        this->StartWrite(&current_);
        leaveGrpc();
        continue;  // maybe Finish now
      }
      // Counted before Finish, so a client that sees the status also sees
      // the call in GetStats.
      service_.recordCall(method_, session_id_, final_status_, timer_.elapsedMs());
      this->Finish(final_status_);
      return;  // OnDone may already have run: touch nothing
    }
  }

  void failInternal() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      setFinalLocked(grpc::Status(grpc::StatusCode::INTERNAL, std::string(kInternalErrorMessage)));
    }
    service_.core().metrics().exceptions_caught.fetch_add(1);
    pump();
  }

  MappingServiceImpl& service_;
  std::mutex mu_;
  std::string session_id_;  ///< for logs and metrics; set once known
  int in_flight_ = 0;       ///< work started and not yet replied
  bool have_final_ = false;

 private:
  void queueReplyLocked(std::uint64_t slot, Reply reply) {
    --in_flight_;
    if (!broken_) ready_.emplace(slot, std::move(reply));
  }

  const char* const method_;
  const Stopwatch timer_;
  std::map<std::uint64_t, Reply> ready_;
  std::uint64_t next_slot_ = 0;
  std::uint64_t next_write_ = 0;
  Reply current_;  // the outstanding write's buffer
  int calls_ = 0;
  bool writing_ = false;
  bool broken_ = false;
  bool finished_ = false;
  grpc::Status final_status_;
};

}  // namespace semmap::server
