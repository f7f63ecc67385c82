#pragma once

// ExportMap: the file is produced up front (under the session's read
// lock), then written in chunks one at a time (internal to the server
// library).

#include "mapping_service.h"

namespace semmap::server {

/// A new reactor for one ExportMap call; it deletes itself in OnDone.
grpc::ServerWriteReactor<v1::MapChunk>* newExportMapReactor(MappingServiceImpl& service,
                                                            const CallerIdentity& caller,
                                                            const v1::ExportMapRequest& request,
                                                            StreamSlotPtr slot);

}  // namespace semmap::server
