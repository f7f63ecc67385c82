#include "convert/status.h"

#include <regex>

#include "semmap/v1/cluster.pb.h"

namespace semmap::convert {
namespace {

// SessionOwnership's refusal names the session, the owner and its
// generation in its message; a machine-readable copy goes into the status
// details (semmap.v1.SessionOwner in a google.rpc.Status-shaped RpcStatus),
// so a client or proxy can retry at the owner without parsing text.
std::string ownerDetails(const Status& status) {
  static const std::regex kOwned(
      "session '([^']+)' is owned by the replica at ([^ ]+) \\(generation ([0-9]+)\\)");
  std::smatch m;
  if (!std::regex_search(status.message(), m, kOwned)) return std::string();
  v1::SessionOwner owner;
  owner.set_session_id(m[1]);
  owner.set_owner_address(m[2]);
  owner.set_generation(std::stoll(m[3]));
  v1::RpcStatus rpc;
  rpc.set_code(static_cast<std::int32_t>(grpc::StatusCode::UNAVAILABLE));
  rpc.set_message(status.message());
  rpc.add_details()->PackFrom(owner);
  return rpc.SerializeAsString();
}

}  // namespace

grpc::StatusCode toGrpcCode(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return grpc::StatusCode::OK;
    case StatusCode::kCancelled:
      return grpc::StatusCode::CANCELLED;
    case StatusCode::kUnknown:
      return grpc::StatusCode::UNKNOWN;
    case StatusCode::kInvalidArgument:
      return grpc::StatusCode::INVALID_ARGUMENT;
    case StatusCode::kDeadlineExceeded:
      return grpc::StatusCode::DEADLINE_EXCEEDED;
    case StatusCode::kNotFound:
      return grpc::StatusCode::NOT_FOUND;
    case StatusCode::kAlreadyExists:
      return grpc::StatusCode::ALREADY_EXISTS;
    case StatusCode::kPermissionDenied:
      return grpc::StatusCode::PERMISSION_DENIED;
    case StatusCode::kResourceExhausted:
      return grpc::StatusCode::RESOURCE_EXHAUSTED;
    case StatusCode::kFailedPrecondition:
      return grpc::StatusCode::FAILED_PRECONDITION;
    case StatusCode::kAborted:
      return grpc::StatusCode::ABORTED;
    case StatusCode::kOutOfRange:
      return grpc::StatusCode::OUT_OF_RANGE;
    case StatusCode::kUnimplemented:
      return grpc::StatusCode::UNIMPLEMENTED;
    case StatusCode::kInternal:
      return grpc::StatusCode::INTERNAL;
    case StatusCode::kUnavailable:
      return grpc::StatusCode::UNAVAILABLE;
    case StatusCode::kDataLoss:
      return grpc::StatusCode::DATA_LOSS;
    case StatusCode::kUnauthenticated:
      return grpc::StatusCode::UNAUTHENTICATED;
  }
  // An out-of-range enum value is a bug somewhere; never report it as OK.
  return grpc::StatusCode::INTERNAL;
}

StatusCode fromGrpcCode(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return StatusCode::kOk;
    case grpc::StatusCode::CANCELLED:
      return StatusCode::kCancelled;
    case grpc::StatusCode::UNKNOWN:
      return StatusCode::kUnknown;
    case grpc::StatusCode::INVALID_ARGUMENT:
      return StatusCode::kInvalidArgument;
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return StatusCode::kDeadlineExceeded;
    case grpc::StatusCode::NOT_FOUND:
      return StatusCode::kNotFound;
    case grpc::StatusCode::ALREADY_EXISTS:
      return StatusCode::kAlreadyExists;
    case grpc::StatusCode::PERMISSION_DENIED:
      return StatusCode::kPermissionDenied;
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return StatusCode::kResourceExhausted;
    case grpc::StatusCode::FAILED_PRECONDITION:
      return StatusCode::kFailedPrecondition;
    case grpc::StatusCode::ABORTED:
      return StatusCode::kAborted;
    case grpc::StatusCode::OUT_OF_RANGE:
      return StatusCode::kOutOfRange;
    case grpc::StatusCode::UNIMPLEMENTED:
      return StatusCode::kUnimplemented;
    case grpc::StatusCode::INTERNAL:
      return StatusCode::kInternal;
    case grpc::StatusCode::UNAVAILABLE:
      return StatusCode::kUnavailable;
    case grpc::StatusCode::DATA_LOSS:
      return StatusCode::kDataLoss;
    case grpc::StatusCode::UNAUTHENTICATED:
      return StatusCode::kUnauthenticated;
    default:
      return StatusCode::kUnknown;
  }
}

grpc::Status toGrpcStatus(const Status& status) {
  if (status.isOk()) return grpc::Status::OK;
  if (status.code() == StatusCode::kUnavailable) {
    std::string details = ownerDetails(status);
    if (!details.empty())
      return grpc::Status(grpc::StatusCode::UNAVAILABLE, status.message(), std::move(details));
  }
  return grpc::Status(toGrpcCode(status.code()), status.message());
}

Status fromGrpcStatus(const grpc::Status& status) {
  if (status.ok()) return okStatus();
  return Status(fromGrpcCode(status.error_code()), status.error_message());
}

std::int32_t codeToProto(StatusCode code) {
  // The wire numbers are gRPC's canonical ones.
  return static_cast<std::int32_t>(toGrpcCode(code));
}

StatusCode codeFromProto(std::int32_t code) {
  // Range-checked first: converting an arbitrary number to the enum is
  // only defined for values it can hold.
  if (code < grpc::StatusCode::OK || code > grpc::StatusCode::UNAUTHENTICATED) {
    return StatusCode::kUnknown;
  }
  return fromGrpcCode(static_cast<grpc::StatusCode>(code));
}

}  // namespace semmap::convert
