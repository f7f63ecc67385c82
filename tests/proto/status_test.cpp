#include "convert/status.h"

#include <cstdint>
#include <utility>

#include <gtest/gtest.h>

namespace semmap::convert {
namespace {

TEST(ConvertStatus, EveryCodeMapsToItsGrpcCode) {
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
    EXPECT_EQ(fromGrpcCode(theirs), ours) << toString(ours);
    EXPECT_EQ(codeToProto(ours), static_cast<std::int32_t>(theirs)) << toString(ours);
    EXPECT_EQ(codeFromProto(static_cast<std::int32_t>(theirs)), ours) << toString(ours);
    const grpc::Status s = toGrpcStatus(Status(ours, "msg"));
    EXPECT_EQ(s.error_code(), theirs) << toString(ours);
    if (ours != StatusCode::kOk) {
      EXPECT_EQ(s.error_message(), "msg");
    }
    const Status back = fromGrpcStatus(grpc::Status(theirs, "msg"));
    EXPECT_EQ(back.code(), ours);
    if (ours != StatusCode::kOk) {
      EXPECT_EQ(back.message(), "msg");
    }
  }
}

TEST(ConvertStatus, OutOfRangeEnumIsInternalNotOk) {
  EXPECT_EQ(toGrpcCode(static_cast<StatusCode>(99)), grpc::StatusCode::INTERNAL);
}

TEST(ConvertStatus, InMessageCodesRoundTrip) {
  for (int c = 0; c <= 16; ++c) EXPECT_EQ(codeToProto(codeFromProto(c)), c);
  EXPECT_EQ(codeFromProto(99), StatusCode::kUnknown);
  EXPECT_EQ(codeFromProto(-1), StatusCode::kUnknown);
}

TEST(ConvertStatus, CodesOutsideTheTablesAreNeverOk) {
  EXPECT_EQ(fromGrpcCode(grpc::StatusCode::DO_NOT_USE), StatusCode::kUnknown);
  EXPECT_EQ(fromGrpcCode(static_cast<grpc::StatusCode>(42)), StatusCode::kUnknown);
  EXPECT_EQ(fromGrpcStatus(grpc::Status(static_cast<grpc::StatusCode>(42), "x")).code(),
            StatusCode::kUnknown);
}

}  // namespace
}  // namespace semmap::convert
