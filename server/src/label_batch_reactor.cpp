#include "label_batch_reactor.h"

#include <memory>

#include "ordered_write_reactor.h"

namespace semmap::server {
namespace {

// Results carry their frame index, so they are written in the order they
// finish (the base's unordered replies), not in frame order.
class LabelBatchReactor final
    : public OrderedWriteReactor<grpc::ServerWriteReactor<v1::LabelResult>, v1::LabelResult> {
 public:
  LabelBatchReactor(MappingServiceImpl& service, const v1::LabelBatchRequest& request,
                    StreamSlotPtr slot)
      : OrderedWriteReactor(service, "LabelBatch"), slot_(std::move(slot)) {
    registerStream();
    auto shared_request = std::make_shared<const v1::LabelBatchRequest>(request);
    FrameService& frames = service_.core().frameService();
    Result<FrameService::BatchJob> job = frames.startBatch(*shared_request);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!job.isOk()) {
        setFinalLocked(convert::toGrpcStatus(job.status()));
      } else {
        startUnorderedWorkLocked(shared_request->frames_size());
      }
    }
    if (job.isOk()) {
      for (int i = 0; i < shared_request->frames_size(); ++i) {
        frames.submitBatchFrame(*job, shared_request, i,
                                [this](v1::LabelResult r) { replyUnordered(std::move(r)); });
      }
    }
    pump();
  }

  // Batches are short: let the queued frames finish (they see the shutdown
  // flag and answer UNAVAILABLE quickly).
  void requestStop() override { pump(); }

 private:
  const StreamSlotPtr slot_;  // the tenant's stream place, released with the reactor
};

}  // namespace

grpc::ServerWriteReactor<v1::LabelResult>* newLabelBatchReactor(
    MappingServiceImpl& service, const v1::LabelBatchRequest& request, StreamSlotPtr slot) {
  return new LabelBatchReactor(service, request, std::move(slot));
}

}  // namespace semmap::server
