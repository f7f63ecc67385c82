#include "semmap/core/json.h"

#include <gtest/gtest.h>

namespace semmap {
namespace {

TEST(JsonTest, EscapesQuotesBackslashesAndControlCharacters) {
  EXPECT_EQ(jsonEscape("mug"), "mug");
  EXPECT_EQ(jsonEscape("a\"b\\c"), "a\\\"b\\\\c");
  EXPECT_EQ(jsonEscape("l1\nl2\tx\ry"), "l1\\nl2\\tx\\ry");
  EXPECT_EQ(jsonEscape(std::string("\x01\x1f", 2)), "\\u0001\\u001f");
  EXPECT_EQ(jsonEscape(std::string(1, '\0')), "\\u0000");
  // UTF-8 passes unchanged (bytes >= 0x80 are not control characters).
  EXPECT_EQ(jsonEscape("Tasse \xc3\xa4"), "Tasse \xc3\xa4");
  EXPECT_EQ(jsonString("say \"hi\""), "\"say \\\"hi\\\"\"");
  EXPECT_EQ(jsonString(""), "\"\"");
}

}  // namespace
}  // namespace semmap
