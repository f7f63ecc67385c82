#pragma once

// LabelBatch: labels every frame of one request on a lane of its own and
// writes the results as they finish (internal to the server library).

#include "mapping_service.h"

namespace semmap::server {

/// A new reactor for one LabelBatch call; it deletes itself in OnDone.
grpc::ServerWriteReactor<v1::LabelResult>* newLabelBatchReactor(
    MappingServiceImpl& service, const v1::LabelBatchRequest& request, StreamSlotPtr slot);

}  // namespace semmap::server
