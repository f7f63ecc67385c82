#pragma once

// StreamFrames: reads frames, hands them to the session's lane, and writes
// the acks back in request order (internal to the server library).

#include "mapping_service.h"

namespace semmap::server {

/// A new reactor for one StreamFrames call; it deletes itself in OnDone.
grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>* newFrameStreamReactor(
    MappingServiceImpl& service, const CallerIdentity& caller, StreamSlotPtr slot);

}  // namespace semmap::server
