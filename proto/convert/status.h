#pragma once

/// @file
/// semmap::Status <-> the wire: grpc::Status for call results and the
/// canonical code number carried in messages (FrameAck.code,
/// LabelResult.code, ModelLoadError.code). Both directions are explicit
/// switches over every code, never enum casts, so a renumbering on either
/// side cannot silently change a meaning. Messages pass through unchanged.
///
/// Stateless free functions, thread safe, never throw.

#include <cstdint>

#include <grpcpp/support/status.h>

#include "semmap/core/status.h"

namespace semmap::convert {

grpc::StatusCode toGrpcCode(StatusCode code);
/// Codes gRPC may add later (and the DO_NOT_USE sentinel) become kUnknown.
StatusCode fromGrpcCode(grpc::StatusCode code);

grpc::Status toGrpcStatus(const Status& status);
Status fromGrpcStatus(const grpc::Status& status);

/// Canonical code number for in-message error fields.
std::int32_t codeToProto(StatusCode code);
/// The inverse; unknown numbers become kUnknown.
StatusCode codeFromProto(std::int32_t code);

}  // namespace semmap::convert
