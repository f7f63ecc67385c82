#pragma once

// ImportMap: collects the chunks of one map file (bounded by the
// per-session memory limit), then creates the session from it (internal to
// the server library).

#include "mapping_service.h"

namespace semmap::server {

/// A new reactor for one ImportMap call; it deletes itself in OnDone.
/// `routing_key`: the call's x-semmap-session (empty when absent).
grpc::ServerReadReactor<v1::ImportMapChunk>* newImportMapReactor(MappingServiceImpl& service,
                                                                 const CallerIdentity& caller,
                                                                 v1::SessionInfo* response,
                                                                 StreamSlotPtr slot,
                                                                 std::string routing_key);

}  // namespace semmap::server
