#include "semmap/core/class_table.h"

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap {
namespace {

constexpr const char* kKitchen =
    "# index name r g b\n0 background 128 128 128\n1 table 230 160 40\n2 chair 40 120 255\n"
    "3 mug 255 0 200\n4 floor 60 200 60\n255 unlabelled 0 0 0\n";

TEST(ClassTableTest, ParsesSharedFormat) {
  auto table = ClassTable::parse(kKitchen);
  ASSERT_TRUE(table.isOk()) << table.status();
  EXPECT_EQ(table->size(), 5);
  EXPECT_EQ(table->name(3), "mug");
  EXPECT_EQ(table->find("MUG"), ClassId{3});
  EXPECT_EQ(table->fileIgnoreValue(), 255);
  EXPECT_EQ(table->fromFileValue(255), kIgnoreLabel);
  EXPECT_EQ(table->fromFileValue(7), std::nullopt);
  EXPECT_EQ(table->toFileValue(kIgnoreLabel), 255);
  EXPECT_EQ((table->color(1)), (std::array<std::uint8_t, 3>{230, 160, 40}));
}

TEST(ClassTableTest, RequireNamesTheFieldAndTheKnownClasses) {
  auto table = ClassTable::parse(kKitchen);
  ASSERT_TRUE(table.isOk()) << table.status();
  auto mug = table->require("Mug", "--class");
  ASSERT_TRUE(mug.isOk()) << mug.status();
  EXPECT_EQ(*mug, ClassId{3});
  auto none = table->require("sofa", "--class");
  ASSERT_FALSE(none.isOk());
  EXPECT_EQ(none.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(none.status().message(),
            "--class: class 'sofa' is not in the classes (background, table, chair, mug, floor)");
}

TEST(ClassTableTest, RoundTripsThroughFile) {
  testing::TempDir dir;
  auto table = ClassTable::parse(kKitchen);
  ASSERT_TRUE(table.isOk());
  ASSERT_OK(table->writeFile(dir.file("classes.txt")));
  auto back = ClassTable::readFile(dir.file("classes.txt"));
  ASSERT_TRUE(back.isOk()) << back.status();
  EXPECT_EQ(*back, *table);
}

TEST(ClassTableTest, DefaultsIgnoreTo255) {
  auto table = ClassTable::parse("0 background 1 2 3\n1 thing 4 5 6\n");
  ASSERT_TRUE(table.isOk());
  EXPECT_EQ(table->fileIgnoreValue(), 255);
}

TEST(ClassTableTest, RejectsMalformedTables) {
  EXPECT_STATUS_CODE(ClassTable::parse("1 table 0 0 0\n").status(),
                     StatusCode::kInvalidArgument);  // no 0
  EXPECT_STATUS_CODE(ClassTable::parse("0 a 0 0 0\n0 b 0 0 0\n").status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(ClassTable::parse("0 a 0 0 300\n").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(ClassTable::parse("0 a 0 0\n").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(ClassTable::parse("0 a 0 0 0\n1 a 0 0 0\n").status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(ClassTable::parse("0 a 0 0 0\n255 x 0 0 0\n2 b 0 0 0\n").status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(ClassTable::parse("").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(ClassTable::readFile("/nonexistent/classes.txt").status(),
                     StatusCode::kNotFound);
}

TEST(ClassTableTest, ErrorsNameTheLine) {
  auto r = ClassTable::parse("0 a 0 0 0\n1 b x 0 0\n", "my.txt");
  ASSERT_FALSE(r.isOk());
  EXPECT_NE(r.status().message().find("my.txt:2"), std::string::npos) << r.status();
}

}  // namespace
}  // namespace semmap
