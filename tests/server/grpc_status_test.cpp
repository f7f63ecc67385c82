#include "semmap/server/grpc_status.h"

#include <stdexcept>

#include <gtest/gtest.h>

namespace semmap::server {
namespace {

TEST(GrpcStatus, EveryCodeMapsToItsGrpcCode) {
  const std::pair<StatusCode, grpc::StatusCode> table[] = {
      {StatusCode::kOk, grpc::StatusCode::OK},
      {StatusCode::kCancelled, grpc::StatusCode::CANCELLED},
      {StatusCode::kUnknown, grpc::StatusCode::UNKNOWN},
      {StatusCode::kInvalidArgument, grpc::StatusCode::INVALID_ARGUMENT},
      {StatusCode::kDeadlineExceeded, grpc::StatusCode::DEADLINE_EXCEEDED},
      {StatusCode::kNotFound, grpc::StatusCode::NOT_FOUND},
      {StatusCode::kAlreadyExists, grpc::StatusCode::ALREADY_EXISTS},
      {StatusCode::kPermissionDenied, grpc::StatusCode::PERMISSION_DENIED},
      {StatusCode::kResourceExhausted, grpc::StatusCode::RESOURCE_EXHAUSTED},
      {StatusCode::kFailedPrecondition, grpc::StatusCode::FAILED_PRECONDITION},
      {StatusCode::kAborted, grpc::StatusCode::ABORTED},
      {StatusCode::kOutOfRange, grpc::StatusCode::OUT_OF_RANGE},
      {StatusCode::kUnimplemented, grpc::StatusCode::UNIMPLEMENTED},
      {StatusCode::kInternal, grpc::StatusCode::INTERNAL},
      {StatusCode::kUnavailable, grpc::StatusCode::UNAVAILABLE},
      {StatusCode::kDataLoss, grpc::StatusCode::DATA_LOSS},
      {StatusCode::kUnauthenticated, grpc::StatusCode::UNAUTHENTICATED},
  };
  for (const auto& [ours, theirs] : table) {
    EXPECT_EQ(toGrpcCode(ours), theirs) << toString(ours);
    const grpc::Status s = toGrpcStatus(Status(ours, "msg"));
    EXPECT_EQ(s.error_code(), theirs) << toString(ours);
    if (ours != StatusCode::kOk) {
      EXPECT_EQ(s.error_message(), "msg");
    }
  }
}

TEST(GrpcStatus, OutOfRangeEnumIsInternalNotOk) {
  EXPECT_EQ(toGrpcCode(static_cast<StatusCode>(99)), grpc::StatusCode::INTERNAL);
}

TEST(RunGuarded, PassesStatusesThrough) {
  const grpc::Status s = runGuarded("Test", "", [] { return notFoundError("nope"); });
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(s.error_message(), "nope");
  const grpc::Status g =
      runGuarded("Test", "", [] { return grpc::Status(grpc::StatusCode::ABORTED, "a"); });
  EXPECT_EQ(g.error_code(), grpc::StatusCode::ABORTED);
}

TEST(RunGuarded, TurnsExceptionsIntoInternalWithoutDetails) {
  const grpc::Status s =
      runGuarded("Test", "sess", []() -> Status { throw std::runtime_error("secret /path"); });
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INTERNAL);
  EXPECT_EQ(s.error_message().find("secret"), std::string::npos);
  const grpc::Status t = runGuarded("Test", "", []() -> Status { throw 42; });
  EXPECT_EQ(t.error_code(), grpc::StatusCode::INTERNAL);
  EXPECT_FALSE(runGuardedVoid("Test", "", [] { throw std::bad_alloc(); }));
  EXPECT_TRUE(runGuardedVoid("Test", "", [] {}));
}

}  // namespace
}  // namespace semmap::server
