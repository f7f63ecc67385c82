#pragma once

/// @file
/// The server's session and model records on the wire: SessionInfo,
/// ModelInfo and the ReloadModels report. Only the direction the service
/// needs (records out); requests are read field by field by the services.
///
/// Stateless free functions, thread safe, never throw.

#include "semmap/server/model_registry.h"
#include "semmap/server/session.h"
#include "semmap/v1/mapping_service.pb.h"

namespace semmap::convert {

void sessionInfoToProto(const server::SessionSummary& session, v1::SessionInfo* out);

void modelInfoToProto(const server::Model& model, v1::ModelInfo* out);
/// The loaded models and the skipped files of one scan.
void scanReportToProto(const server::ModelRegistry::ScanReport& report,
                       v1::ReloadModelsResponse* out);

}  // namespace semmap::convert
