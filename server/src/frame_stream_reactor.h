#pragma once

// StreamFrames: reads frames, hands them to the session's lane, and writes
// the acks back in request order (internal to the server library).

#include "mapping_service.h"

namespace semmap::server {

/// A new reactor for one StreamFrames call; it deletes itself in OnDone.
/// `routing_key`: the call's x-semmap-session (empty when absent); the
/// stream's session must be the one it names.
grpc::ServerBidiReactor<v1::FrameRequest, v1::FrameAck>* newFrameStreamReactor(
    MappingServiceImpl& service, const CallerIdentity& caller, StreamSlotPtr slot,
    std::string routing_key);

}  // namespace semmap::server
