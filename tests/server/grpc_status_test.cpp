#include "semmap/server/grpc_status.h"

#include <stdexcept>

#include <gtest/gtest.h>

namespace semmap::server {
namespace {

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
