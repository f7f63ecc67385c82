#include "mapping_service.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <map>

#include <spdlog/spdlog.h>

#include "convert/status.h"
#include "semmap/server/grpc_status.h"

namespace semmap::server {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

constexpr std::size_t kDefaultChunkBytes = 1u << 20;

}  // namespace

// ------------------------------------------------------------ bookkeeping

void MappingServiceImpl::recordCall(const char* method, const std::string& session_id,
                                    const grpc::Status& status, double latency_ms) {
  const StatusCode code = convert::fromGrpcCode(status.error_code());
  core_.metrics().recordRpc(method, code, latency_ms);
  if (status.ok()) return;
  // Log each failure once, here at the boundary: client mistakes at warn,
  // our own faults at error.
  const bool ours = code == StatusCode::kInternal || code == StatusCode::kUnknown ||
                    code == StatusCode::kDataLoss;
  if (ours) {
    spdlog::error("[{}{}{}] {}: {}", method, session_id.empty() ? "" : " session=", session_id,
                  toString(code), status.error_message());
  } else {
    spdlog::warn("[{}{}{}] {}: {}", method, session_id.empty() ? "" : " session=", session_id,
                 toString(code), status.error_message());
  }
}

void MappingServiceImpl::registerStream(StoppableReactor* r) {
  bool stop_now = false;
  {
    std::lock_guard<std::mutex> lock(streams_mutex_);
    streams_.insert(r);
    stop_now = streams_stopped_;
  }
  if (stop_now) r->requestStop();
}

void MappingServiceImpl::unregisterStream(StoppableReactor* r) {
  std::lock_guard<std::mutex> lock(streams_mutex_);
  streams_.erase(r);
}

void MappingServiceImpl::stopStreams() {
  // requestStop never deletes the reactor synchronously under this lock:
  // OnDone (which unregisters) needs the lock first.
  std::lock_guard<std::mutex> lock(streams_mutex_);
  streams_stopped_ = true;
  for (StoppableReactor* r : streams_) r->requestStop();
}

template <typename F>
grpc::ServerUnaryReactor* MappingServiceImpl::unary(grpc::CallbackServerContext* ctx,
                                                    const char* method,
                                                    const std::string& session_id, F&& body) {
  const Clock::time_point start = Clock::now();
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  const grpc::Status status = runGuarded(method, session_id, std::forward<F>(body));
  recordCall(method, session_id, status, msSince(start));
  reactor->Finish(status);
  return reactor;
}

// ------------------------------------------------------------------ unary

grpc::ServerUnaryReactor* MappingServiceImpl::ListModels(grpc::CallbackServerContext* ctx,
                                                         const v1::ListModelsRequest*,
                                                         v1::ListModelsResponse* response) {
  return unary(ctx, "ListModels", "", [&] { return core_.listModels(response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::ReloadModels(grpc::CallbackServerContext* ctx,
                                                           const v1::ReloadModelsRequest*,
                                                           v1::ReloadModelsResponse* response) {
  return unary(ctx, "ReloadModels", "", [&] { return core_.reloadModels(response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::CreateSession(grpc::CallbackServerContext* ctx,
                                                            const v1::CreateSessionRequest* request,
                                                            v1::SessionInfo* response) {
  return unary(ctx, "CreateSession", request->session_id(),
               [&] { return core_.createSession(*request, response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::GetSession(grpc::CallbackServerContext* ctx,
                                                         const v1::GetSessionRequest* request,
                                                         v1::SessionInfo* response) {
  return unary(ctx, "GetSession", request->session_id(),
               [&] { return core_.getSession(request->session_id(), response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::ListSessions(grpc::CallbackServerContext* ctx,
                                                           const v1::ListSessionsRequest*,
                                                           v1::ListSessionsResponse* response) {
  return unary(ctx, "ListSessions", "", [&] { return core_.listSessions(response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::CloseSession(grpc::CallbackServerContext* ctx,
                                                           const v1::CloseSessionRequest* request,
                                                           v1::CloseSessionResponse* response) {
  return unary(ctx, "CloseSession", request->session_id(),
               [&] { return core_.closeSession(request->session_id(), response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::BackProject(grpc::CallbackServerContext* ctx,
                                                          const v1::BackProjectRequest* request,
                                                          v1::BackProjectResponse* response) {
  return unary(ctx, "BackProject", request->session_id(),
               [&] { return core_.backProject(*request, response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::QueryObjects(grpc::CallbackServerContext* ctx,
                                                           const v1::QueryObjectsRequest* request,
                                                           v1::QueryObjectsResponse* response) {
  return unary(ctx, "QueryObjects", request->session_id(),
               [&] { return core_.queryObjects(*request, response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::SaveMap(grpc::CallbackServerContext* ctx,
                                                      const v1::SaveMapRequest* request,
                                                      v1::SaveMapResponse* response) {
  return unary(ctx, "SaveMap", request->session_id(),
               [&] { return core_.saveMap(*request, response); });
}

grpc::ServerUnaryReactor* MappingServiceImpl::GetStats(grpc::CallbackServerContext* ctx,
                                                       const v1::GetStatsRequest*,
                                                       v1::Stats* response) {
  return unary(ctx, "GetStats", "", [&] { return core_.getStats(response); });
}

// ------------------------------------------------------------ StreamFrames

namespace {

// Reads frames, hands them to the session's lane, and writes the acks back
// in request order. At most max_stream_inflight frames are unacknowledged:
// beyond that the reactor stops reading and gRPC flow control pushes back on
// the client. All state below is guarded by mu_; gRPC is called only with
// mu_ released, and `calls_` counts such calls in progress so Finish (after
// which OnDone may delete us) waits until none is.
class FrameStreamReactor final : public grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>,
                                 public StoppableReactor {
 public:
  FrameStreamReactor(MappingServiceImpl& service, int max_inflight)
      : service_(service), max_inflight_(max_inflight), start_(Clock::now()) {
    service_.registerStream(this);
    beginRead();
  }

  void OnReadDone(bool ok) override {
    const bool clean = runGuardedVoid("StreamFrames", sessionIdForLogs(), [&] { handleRead(ok); });
    if (!clean) failInternal();
  }

  void OnWriteDone(bool ok) override {
    const bool clean = runGuardedVoid("StreamFrames", sessionIdForLogs(), [&] {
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
    if (!clean) failInternal();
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
    runGuardedVoid("StreamFrames", sessionIdForLogs(), [&] {
      service_.unregisterStream(this);
      if (session_) session_->active_streams.fetch_sub(1);
    });
    delete this;
  }

  void requestStop() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      setFinalLocked(grpc::Status(grpc::StatusCode::UNAVAILABLE, "server is shutting down"));
    }
    pump();
  }

 private:
  std::string sessionIdForLogs() const { return session_id_; }

  void setFinalLocked(grpc::Status status) {
    if (!have_final_) {
      have_final_ = true;
      final_status_ = std::move(status);
    }
  }

  void beginRead() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      reading_ = true;
      ++calls_;
    }
    StartRead(&request_);
    {
      std::lock_guard<std::mutex> lock(mu_);
      --calls_;
    }
    pump();
  }

  void handleRead(bool ok) {
    std::shared_ptr<v1::FrameRequest> request;
    std::uint64_t index = 0;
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
          index = next_index_++;
          ++in_flight_;
        }
      }
    }
    if (request) {
      std::shared_ptr<Session> session = session_;
      service_.core().submitFrame(
          session, request, [this, index](v1::FrameAck ack) { onAck(index, std::move(ack)); });
    }
    bool read_more = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      read_more = ok && !have_final_ && !reads_done_ && !reading_ && in_flight_ < max_inflight_;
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
    if (service_.core().shuttingDown()) return unavailableError("server is shutting down");
    if (!session_) {
      if (request.session_id().empty()) {
        return invalidArgumentError(
            "session_id: the first FrameRequest of a stream must name the session");
      }
      SEMMAP_ASSIGN_OR_RETURN(session_, service_.core().sessions().get(request.session_id()));
      session_id_ = session_->id();
      session_->active_streams.fetch_add(1);
    } else if (!request.session_id().empty() && request.session_id() != session_->id()) {
      return invalidArgumentError("session_id: changed mid-stream from '" + session_->id() +
                                  "' to '" + request.session_id() +
                                  "' (open one stream per session)");
    }
    if (session_->closed())
      return abortedError("session '" + session_->id() + "' was closed during the stream");
    return okStatus();
  }

  void onAck(std::uint64_t index, v1::FrameAck ack) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      --in_flight_;
      if (!broken_) ready_.emplace(index, std::move(ack));
      if (session_ && session_->closed()) {
        setFinalLocked(
            grpc::Status(grpc::StatusCode::ABORTED, "session '" + session_->id() + "' was closed"));
      }
    }
    bool resume = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      resume = paused_ && !have_final_ && !reads_done_ && !reading_ && in_flight_ < max_inflight_;
      if (resume) paused_ = false;
    }
    if (resume) {
      beginRead();
    } else {
      pump();
    }
  }

  // Starts the next write, or Finish when everything is done. Safe to call
  // from any thread at any time.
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
        } else if (in_flight_ == 0 && ready_.empty() && (reads_done_ || have_final_) &&
                   (!reading_ || have_final_)) {
          finished_ = true;
          ++calls_;
          if (!have_final_) final_status_ = grpc::Status::OK;
          action = Action::kFinish;
        }
      }
      if (action == Action::kNone) return;
      if (action == Action::kWrite) {
        StartWrite(&current_);
        std::lock_guard<std::mutex> lock(mu_);
        --calls_;
        continue;  // maybe Finish now
      }
      // Counted before Finish, so a client that sees the status also sees
      // the call in GetStats.
      service_.recordCall("StreamFrames", session_id_, final_status_, msSince(start_));
      Finish(final_status_);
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
  const int max_inflight_;
  const Clock::time_point start_;

  std::mutex mu_;
  v1::FrameRequest request_;  // the outstanding read's buffer
  v1::FrameAck current_;      // the outstanding write's buffer
  std::shared_ptr<Session> session_;
  std::string session_id_;
  std::map<std::uint64_t, v1::FrameAck> ready_;
  std::uint64_t next_index_ = 0;
  std::uint64_t next_write_ = 0;
  int in_flight_ = 0;
  int calls_ = 0;
  bool reading_ = false;
  bool paused_ = false;
  bool reads_done_ = false;
  bool writing_ = false;
  bool broken_ = false;
  bool have_final_ = false;
  bool finished_ = false;
  grpc::Status final_status_;
};

// ---------------------------------------------------------- LabelBatch

class LabelBatchReactor final : public grpc::ServerWriteReactor<v1::LabelResult>,
                                public StoppableReactor {
 public:
  LabelBatchReactor(MappingServiceImpl& service, const v1::LabelBatchRequest& request)
      : service_(service), start_(Clock::now()) {
    service_.registerStream(this);
    auto shared_request = std::make_shared<const v1::LabelBatchRequest>(request);
    Result<ServiceCore::BatchJob> job = service_.core().startBatch(*shared_request);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!job.isOk()) {
        setFinalLocked(convert::toGrpcStatus(job.status()));
      } else {
        total_ = shared_request->frames_size();
        in_flight_ = total_;
      }
    }
    if (job.isOk()) {
      for (int i = 0; i < shared_request->frames_size(); ++i) {
        service_.core().submitBatchFrame(*job, shared_request, i,
                                         [this](v1::LabelResult r) { onResult(std::move(r)); });
      }
    }
    pump();
  }

  void OnWriteDone(bool ok) override {
    runGuardedVoid("LabelBatch", "", [&] {
      {
        std::lock_guard<std::mutex> lock(mu_);
        writing_ = false;
        if (!ok) {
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
    runGuardedVoid("LabelBatch", "", [&] { service_.unregisterStream(this); });
    delete this;
  }

  // Batches are short: let the queued frames finish (they see the shutdown
  // flag and answer UNAVAILABLE quickly).
  void requestStop() override { pump(); }

 private:
  void setFinalLocked(grpc::Status status) {
    if (!have_final_) {
      have_final_ = true;
      final_status_ = std::move(status);
    }
  }

  void onResult(v1::LabelResult result) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      --in_flight_;
      if (!broken_) ready_.push_back(std::move(result));
    }
    pump();
  }

  void pump() {
    for (;;) {
      enum class Action { kNone, kWrite, kFinish } action = Action::kNone;
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (finished_ || calls_ > 0 || writing_) return;
        if (!broken_ && !ready_.empty()) {
          current_ = std::move(ready_.front());
          ready_.pop_front();
          writing_ = true;
          ++calls_;
          action = Action::kWrite;
        } else if (in_flight_ == 0) {
          finished_ = true;
          ++calls_;
          if (!have_final_) final_status_ = grpc::Status::OK;
          action = Action::kFinish;
        }
      }
      if (action == Action::kNone) return;
      if (action == Action::kWrite) {
        StartWrite(&current_);
        std::lock_guard<std::mutex> lock(mu_);
        --calls_;
        continue;
      }
      service_.recordCall("LabelBatch", "", final_status_, msSince(start_));
      Finish(final_status_);
      return;
    }
  }

  MappingServiceImpl& service_;
  const Clock::time_point start_;
  std::mutex mu_;
  std::deque<v1::LabelResult> ready_;
  v1::LabelResult current_;
  int total_ = 0;
  int in_flight_ = 0;
  int calls_ = 0;
  bool writing_ = false;
  bool broken_ = false;
  bool have_final_ = false;
  bool finished_ = false;
  grpc::Status final_status_;
};

// ----------------------------------------------------------- ExportMap

// The file is produced up front (under the session's read lock), then
// written in chunks one at a time; each OnWriteDone starts the next.
class ExportReactor final : public grpc::ServerWriteReactor<v1::MapChunk> {
 public:
  ExportReactor(MappingServiceImpl& service, const v1::ExportMapRequest& request)
      : service_(service), session_id_(request.session_id()), start_(Clock::now()) {
    const grpc::Status status = runGuarded("ExportMap", session_id_, [&]() -> grpc::Status {
      format_ = request.format().empty() ? "smap" : request.format();
      chunk_ = request.chunk_bytes() == 0
                   ? kDefaultChunkBytes
                   : std::clamp<std::size_t>(request.chunk_bytes(), 1024,
                                             service_.core().labellingByteBudget());
      Result<std::string> bytes = service_.core().exportMap(session_id_, format_);
      if (!bytes.isOk()) return convert::toGrpcStatus(bytes.status());
      bytes_ = std::move(bytes).value();
      return grpc::Status::OK;
    });
    if (!status.ok()) {
      finish(status);
    } else {
      next();
    }
  }

  void OnWriteDone(bool ok) override {
    if (!ok) return finish(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
    next();
  }

  void OnDone() override { delete this; }

 private:
  void next() {
    if (sent_ > 0 && offset_ >= bytes_.size()) return finish(grpc::Status::OK);
    const std::size_t n = std::min(chunk_, bytes_.size() - offset_);
    chunk_msg_.Clear();
    chunk_msg_.set_format(format_);
    chunk_msg_.set_offset(offset_);
    chunk_msg_.set_total_bytes(bytes_.size());
    chunk_msg_.set_data(bytes_.substr(offset_, n));
    offset_ += n;
    ++sent_;
    chunk_msg_.set_last(offset_ >= bytes_.size());
    StartWrite(&chunk_msg_);
  }

  void finish(grpc::Status status) {
    final_status_ = std::move(status);
    runGuardedVoid("ExportMap", session_id_, [&] {
      service_.recordCall("ExportMap", session_id_, final_status_, msSince(start_));
    });
    Finish(final_status_);
  }

  MappingServiceImpl& service_;
  const std::string session_id_;
  const Clock::time_point start_;
  std::string format_;
  std::string bytes_;
  std::size_t chunk_ = kDefaultChunkBytes;
  std::size_t offset_ = 0;
  std::size_t sent_ = 0;
  v1::MapChunk chunk_msg_;
  grpc::Status final_status_;
};

// ----------------------------------------------------------- ImportMap

class ImportReactor final : public grpc::ServerReadReactor<v1::ImportMapChunk> {
 public:
  ImportReactor(MappingServiceImpl& service, v1::SessionInfo* response)
      : service_(service),
        response_(response),
        start_(Clock::now()),
        max_bytes_(service.core().options().max_session_memory_bytes) {
    StartRead(&chunk_);
  }

  void OnReadDone(bool ok) override {
    grpc::Status status;
    bool done = false;
    const bool clean = runGuardedVoid("ImportMap", session_id_, [&] {
      if (!ok) {
        // The client sent everything (or went away: then Finish is moot).
        status = runGuarded("ImportMap", session_id_, [&] {
          return service_.core().importMap(session_id_, model_, data_, response_);
        });
        done = true;
        return;
      }
      if (first_) {
        session_id_ = chunk_.session_id();
        model_ = chunk_.model();
        first_ = false;
      }
      if (data_.size() + chunk_.data().size() > max_bytes_) {
        status = convert::toGrpcStatus(resourceExhaustedError("imported map exceeds " +
                                                              std::to_string(max_bytes_) +
                                                              " bytes (max-session-memory-mb)"));
        done = true;
        return;
      }
      data_ += chunk_.data();
      chunk_.Clear();
    });
    if (!clean) {
      status = grpc::Status(grpc::StatusCode::INTERNAL, std::string(kInternalErrorMessage));
      done = true;
    }
    if (done) {
      final_status_ = status;
      runGuardedVoid("ImportMap", session_id_, [&] {
        service_.recordCall("ImportMap", session_id_, final_status_, msSince(start_));
      });
      Finish(final_status_);
    } else {
      StartRead(&chunk_);
    }
  }

  void OnDone() override { delete this; }

 private:
  MappingServiceImpl& service_;
  v1::SessionInfo* response_;
  const Clock::time_point start_;
  const std::size_t max_bytes_;
  v1::ImportMapChunk chunk_;
  std::string data_;
  std::string session_id_;
  std::string model_;
  bool first_ = true;
  grpc::Status final_status_;
};

// Returned when constructing a reactor threw: finishes at once with INTERNAL
// instead of gRPC's UNIMPLEMENTED.
template <typename Base>
class FailedWriteReactor final : public Base {
 public:
  FailedWriteReactor() {
    this->Finish(grpc::Status(grpc::StatusCode::INTERNAL, std::string(kInternalErrorMessage)));
  }
  void OnDone() override { delete this; }
};

}  // namespace

grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>* MappingServiceImpl::StreamFrames(
    grpc::CallbackServerContext*) {
  grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>* reactor = nullptr;
  const bool ok = runGuardedVoid("StreamFrames", "", [&] {
    reactor = new FrameStreamReactor(*this, core_.options().max_stream_inflight);
  });
  if (!ok) return new FailedWriteReactor<grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>>();
  return reactor;
}

grpc::ServerWriteReactor<v1::LabelResult>* MappingServiceImpl::LabelBatch(
    grpc::CallbackServerContext*, const v1::LabelBatchRequest* request) {
  grpc::ServerWriteReactor<v1::LabelResult>* reactor = nullptr;
  const bool ok =
      runGuardedVoid("LabelBatch", "", [&] { reactor = new LabelBatchReactor(*this, *request); });
  if (!ok) return new FailedWriteReactor<grpc::ServerWriteReactor<v1::LabelResult>>();
  return reactor;
}

grpc::ServerWriteReactor<v1::MapChunk>* MappingServiceImpl::ExportMap(
    grpc::CallbackServerContext*, const v1::ExportMapRequest* request) {
  grpc::ServerWriteReactor<v1::MapChunk>* reactor = nullptr;
  const bool ok = runGuardedVoid("ExportMap", request->session_id(),
                                 [&] { reactor = new ExportReactor(*this, *request); });
  if (!ok) return new FailedWriteReactor<grpc::ServerWriteReactor<v1::MapChunk>>();
  return reactor;
}

grpc::ServerReadReactor<v1::ImportMapChunk>* MappingServiceImpl::ImportMap(
    grpc::CallbackServerContext*, v1::SessionInfo* response) {
  grpc::ServerReadReactor<v1::ImportMapChunk>* reactor = nullptr;
  const bool ok =
      runGuardedVoid("ImportMap", "", [&] { reactor = new ImportReactor(*this, response); });
  if (!ok) return new FailedWriteReactor<grpc::ServerReadReactor<v1::ImportMapChunk>>();
  return reactor;
}

}  // namespace semmap::server
