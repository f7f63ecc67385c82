#include <gtest/gtest.h>

#include "semmap/datasets/frame_source.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

TEST(FrameSelectionTest, RangesIndicesAndPatterns) {
  auto all = FrameSelection::parse("");
  ASSERT_OK(all.status());
  EXPECT_TRUE(all->selectsAll());
  EXPECT_TRUE(all->matches(12345, "x"));

  auto s = FrameSelection::parse("0:2, 5, learn1*,te?t3");
  ASSERT_OK(s.status());
  EXPECT_FALSE(s->selectsAll());
  EXPECT_TRUE(s->matches(0, "a"));
  EXPECT_TRUE(s->matches(2, "a"));
  EXPECT_FALSE(s->matches(3, "a"));
  EXPECT_TRUE(s->matches(5, "a"));
  EXPECT_TRUE(s->matches(99, "learn10"));
  EXPECT_TRUE(s->matches(99, "learn1"));
  EXPECT_FALSE(s->matches(99, "learn2"));
  EXPECT_TRUE(s->matches(99, "test3"));
  EXPECT_FALSE(s->matches(99, "test33"));

  auto open_end = FrameSelection::parse("250:");
  ASSERT_OK(open_end.status());
  EXPECT_FALSE(open_end->matches(249, ""));
  EXPECT_TRUE(open_end->matches(100000, ""));
  auto open_start = FrameSelection::parse(":249");
  ASSERT_OK(open_start.status());
  EXPECT_TRUE(open_start->matches(0, ""));
  EXPECT_FALSE(open_start->matches(250, ""));
}

TEST(FrameSelectionTest, Errors) {
  EXPECT_STATUS_CODE(FrameSelection::parse("5:2").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(FrameSelection::parse("1:2:3").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(FrameSelection::parse("1,,2").status(), StatusCode::kInvalidArgument);
}

TEST(GlobMatchTest, StarAndQuestionMark) {
  EXPECT_TRUE(globMatch("*", ""));
  EXPECT_TRUE(globMatch("a*b*c", "axxbyyc"));
  EXPECT_FALSE(globMatch("a*b*c", "axxbyy"));
  EXPECT_TRUE(globMatch("frame-00000?", "frame-000007"));
  EXPECT_FALSE(globMatch("frame-00000?", "frame-0000070"));
}

}  // namespace
}  // namespace semmap
