#include "import_map_reactor.h"

#include <algorithm>
#include <string>

#include "semmap/core/timer.h"
#include "semmap/server/grpc_status.h"

namespace semmap::server {
namespace {

class ImportReactor final : public grpc::ServerReadReactor<v1::ImportMapChunk> {
 public:
  ImportReactor(MappingServiceImpl& service, CallerIdentity caller, v1::SessionInfo* response,
                StreamSlotPtr slot, std::string routing_key)
      : service_(service),
        caller_(std::move(caller)),
        routing_key_(std::move(routing_key)),
        slot_(std::move(slot)),
        response_(response),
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
          return service_.core().sessionService().importMap(caller_, session_id_, model_, floor_,
                                                            data_, response_);
        });
        done = true;
        return;
      }
      if (first_) {
        session_id_ = chunk_.session_id();
        model_ = chunk_.model();
        floor_ = chunk_.floor();
        first_ = false;
        // As CreateSession: the routing key names a session the chunk leaves
        // unnamed, and a chunk naming another one is refused.
        if (session_id_.empty()) session_id_ = routing_key_;
        if (!routing_key_.empty() && session_id_ != routing_key_) {
          status = convert::toGrpcStatus(
              invalidArgumentError(std::string(kSessionKeyHeader) + " '" + routing_key_ +
                                   "' differs from session_id '" + session_id_ + "'"));
          done = true;
          return;
        }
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
        service_.recordCall("ImportMap", session_id_, final_status_, timer_.elapsedMs());
      });
      Finish(final_status_);
    } else {
      StartRead(&chunk_);
    }
  }

  void OnDone() override { delete this; }

 private:
  MappingServiceImpl& service_;
  const CallerIdentity caller_;
  const std::string routing_key_;
  const StreamSlotPtr slot_;  // the tenant's stream place, released with the reactor
  v1::SessionInfo* response_;
  const Stopwatch timer_;
  const std::size_t max_bytes_;
  v1::ImportMapChunk chunk_;
  std::string data_;
  std::string session_id_;
  std::string model_;
  v1::FloorSpec floor_;
  bool first_ = true;
  grpc::Status final_status_;
};

}  // namespace

grpc::ServerReadReactor<v1::ImportMapChunk>* newImportMapReactor(MappingServiceImpl& service,
                                                                 const CallerIdentity& caller,
                                                                 v1::SessionInfo* response,
                                                                 StreamSlotPtr slot,
                                                                 std::string routing_key) {
  return new ImportReactor(service, caller, response, std::move(slot), std::move(routing_key));
}

}  // namespace semmap::server
