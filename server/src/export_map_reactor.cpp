#include "export_map_reactor.h"

#include <algorithm>
#include <string>

#include "semmap/core/timer.h"
#include "semmap/server/grpc_status.h"

namespace semmap::server {
namespace {

constexpr std::size_t kDefaultChunkBytes = 1u << 20;

// The file is produced up front (under the session's read lock), then
// written in chunks one at a time; each OnWriteDone starts the next.
class ExportReactor final : public grpc::ServerWriteReactor<v1::MapChunk> {
 public:
  ExportReactor(MappingServiceImpl& service, const CallerIdentity& caller,
                const v1::ExportMapRequest& request, StreamSlotPtr slot)
      : service_(service), session_id_(request.session_id()), slot_(std::move(slot)) {
    const grpc::Status status = runGuarded("ExportMap", session_id_, [&]() -> grpc::Status {
      format_ = request.format().empty() ? "smap" : request.format();
      chunk_ = request.chunk_bytes() == 0
                   ? kDefaultChunkBytes
                   : std::clamp<std::size_t>(request.chunk_bytes(), 1024,
                                             service_.core().labellingByteBudget());
      Result<std::string> bytes =
          service_.core().sessionService().exportMap(caller, session_id_, format_);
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
      service_.recordCall("ExportMap", session_id_, final_status_, timer_.elapsedMs());
    });
    Finish(final_status_);
  }

  MappingServiceImpl& service_;
  const std::string session_id_;
  const StreamSlotPtr slot_;  // the tenant's stream place, released with the reactor
  const Stopwatch timer_;
  std::string format_;
  std::string bytes_;
  std::size_t chunk_ = kDefaultChunkBytes;
  std::size_t offset_ = 0;
  std::size_t sent_ = 0;
  v1::MapChunk chunk_msg_;
  grpc::Status final_status_;
};

}  // namespace

grpc::ServerWriteReactor<v1::MapChunk>* newExportMapReactor(MappingServiceImpl& service,
                                                            const CallerIdentity& caller,
                                                            const v1::ExportMapRequest& request,
                                                            StreamSlotPtr slot) {
  return new ExportReactor(service, caller, request, std::move(slot));
}

}  // namespace semmap::server
