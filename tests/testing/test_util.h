#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "semmap/core/status.h"

namespace semmap::testing {

/// `../shared/data` beside the checkout (or $SEMMAP_SHARED_DATA), if it
/// exists. Tests that need real data skip with a clear message otherwise.
std::optional<std::filesystem::path> sharedDataDir();

/// The whole file as text; empty when it cannot be read (a test then fails
/// on the content it expected).
std::string readFileText(const std::string& path);

/// A fresh, empty directory under the system temp dir, removed on
/// destruction (unless $SEMMAP_KEEP_TEST_FILES is set).
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace semmap::testing

#define SEMMAP_SKIP_WITHOUT_SHARED_DATA(var)                         \
  auto var##_opt = ::semmap::testing::sharedDataDir();               \
  if (!var##_opt)                                                    \
    GTEST_SKIP() << "../shared/data not found beside the checkout; " \
                    "set SEMMAP_SHARED_DATA to run this test";       \
  const std::filesystem::path var = *var##_opt

#define EXPECT_OK(expr)                                    \
  do {                                                     \
    const ::semmap::Status semmap_s_ = (expr);             \
    EXPECT_TRUE(semmap_s_.isOk()) << semmap_s_.toString(); \
  } while (false)
#define ASSERT_OK(expr)                                    \
  do {                                                     \
    const ::semmap::Status semmap_s_ = (expr);             \
    ASSERT_TRUE(semmap_s_.isOk()) << semmap_s_.toString(); \
  } while (false)
#define EXPECT_STATUS_CODE(expr, expected_code)                           \
  do {                                                                    \
    const ::semmap::Status semmap_s_ = (expr);                            \
    EXPECT_EQ(semmap_s_.code(), (expected_code)) << semmap_s_.toString(); \
  } while (false)
