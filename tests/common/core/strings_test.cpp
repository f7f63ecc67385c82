#include "semmap/core/strings.h"

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap {
namespace {

TEST(StringsTest, ConvertsNumbersStrictly) {
  EXPECT_EQ(*parseInt(" 42 ", "x"), 42);
  EXPECT_FALSE(parseInt("42x", "x").isOk());
  EXPECT_FALSE(parseInt("", "x").isOk());
  EXPECT_DOUBLE_EQ(*parseDouble("0.25", "x"), 0.25);
  EXPECT_FALSE(parseDouble("1e999", "x").isOk());
  EXPECT_FALSE(parseDouble("abc", "x").isOk());
}

TEST(StringsTest, ComparesIgnoringAsciiCase) {
  EXPECT_TRUE(equalsIgnoreCase("Mug", "mUG"));
  EXPECT_TRUE(equalsIgnoreCase("", ""));
  EXPECT_FALSE(equalsIgnoreCase("mug", "mugs"));
  EXPECT_FALSE(equalsIgnoreCase("mug", "rug"));
}

TEST(StringsTest, SplitsKeepingEmptyFieldsAndTrims) {
  EXPECT_EQ(split("a,,b", ','), (std::vector<std::string>{"a", "", "b"}));
  EXPECT_EQ(split("", ','), (std::vector<std::string>{""}));
  EXPECT_EQ(trim("  x y \t\n"), "x y");
  EXPECT_EQ(trim("   "), "");
}

}  // namespace
}  // namespace semmap
