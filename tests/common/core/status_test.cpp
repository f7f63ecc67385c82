#include "semmap/core/status.h"
#include "semmap/core/result.h"

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap {
namespace {

Result<int> half(int x) {
  if (x % 2) return invalidArgumentError("odd: " + std::to_string(x));
  return x / 2;
}

Result<int> quarter(int x) {
  SEMMAP_ASSIGN_OR_RETURN(int h, half(x));
  SEMMAP_ASSIGN_OR_RETURN(int q, half(h));
  return q;
}

TEST(StatusTest, DefaultIsOk) {
  EXPECT_TRUE(Status().isOk());
  EXPECT_EQ(Status().toString(), "OK");
}

TEST(StatusTest, CarriesCodeAndContext) {
  Status s = notFoundError("no model 'x'").withContext("CreateSession");
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_EQ(s.toString(), "NOT_FOUND: CreateSession: no model 'x'");
}

TEST(StatusTest, CodesMirrorGrpcNumbering) {
  EXPECT_EQ(static_cast<int>(StatusCode::kInvalidArgument), 3);
  EXPECT_EQ(static_cast<int>(StatusCode::kResourceExhausted), 8);
  EXPECT_EQ(static_cast<int>(StatusCode::kDataLoss), 15);
  EXPECT_EQ(toString(StatusCode::kUnauthenticated), "UNAUTHENTICATED");
}

TEST(ResultTest, PropagatesErrors) {
  EXPECT_EQ(*quarter(8), 2);
  auto r = quarter(6);
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "odd: 3");
  EXPECT_EQ(quarter(5).valueOr(-1), -1);
}

TEST(ResultDeathTest, ValueOfErrorAborts) {
  EXPECT_DEATH({ (void)half(1).value(); }, "Result has no value");
}

}  // namespace
}  // namespace semmap
