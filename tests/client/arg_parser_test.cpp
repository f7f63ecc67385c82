#include "semmap/args/arg_parser.h"

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap {
namespace {

ArgParser makeParser() {
  ArgParser p("semmap test", "A test command.");
  p.option("data", "DIR", "dataset")
      .option("frames", "SEL", "frames", "0:9")
      .flag("json", "json output");
  p.positional("input", "an input", false);
  return p;
}

TEST(ArgParserTest, ParsesOptionsFlagsAndRepeats) {
  ArgParser p = makeParser();
  ASSERT_OK(p.parse({"--data", "a", "--data=b", "--json", "in"}));
  EXPECT_EQ(p.getAll("data"), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(p.get("frames"), "0:9");
  EXPECT_TRUE(p.flagSet("json"));
  EXPECT_EQ(p.positionals(), (std::vector<std::string>{"in"}));
}

TEST(ArgParserTest, RejectsUnknownAndMissing) {
  ArgParser p = makeParser();
  EXPECT_STATUS_CODE(p.parse({"--nope"}), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(p.parse({"--data"}), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(p.parse({"a", "b"}), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(p.parse({"--json=1"}), StatusCode::kInvalidArgument);
}

TEST(ArgParserTest, OldNamesStayAliases) {
  ArgParser p("semmap test", "A test command.");
  p.option("max-range-m", "M", "range").alias("max-range", "max-range-m");
  p.flag("free-space", "carve").alias("carve", "free-space");
  ASSERT_OK(p.parse({"--max-range=3", "--carve"}));
  EXPECT_EQ(p.get("max-range-m"), "3");
  EXPECT_TRUE(p.flagSet("free-space"));
  ASSERT_OK(p.parse({"--max-range-m", "4"}));
  EXPECT_EQ(p.get("max-range-m"), "4");
  EXPECT_NE(p.helpText().find("--max-range-m M  (also --max-range)"), std::string::npos)
      << p.helpText();
}

TEST(ArgParserTest, HelpListsOptions) {
  ArgParser p = makeParser();
  ASSERT_OK(p.parse({"--help"}));
  EXPECT_TRUE(p.helpRequested());
  EXPECT_NE(p.helpText().find("--frames SEL"), std::string::npos);
  EXPECT_NE(p.helpText().find("default: 0:9"), std::string::npos);
}

}  // namespace
}  // namespace semmap
