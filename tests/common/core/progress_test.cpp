#include "semmap/core/progress.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace semmap {
namespace {

/// Captures what the reporter writes (a FILE* over a memory buffer).
class Captured {
 public:
  Captured() : file_(open_memstream(&buffer_, &size_)) {}
  ~Captured() {
    std::fclose(file_);
    std::free(buffer_);
  }
  std::FILE* file() { return file_; }
  std::string text() {
    std::fflush(file_);
    return std::string(buffer_, size_);
  }
  std::vector<std::string> lines() {
    std::vector<std::string> out;
    std::string t = text(), line;
    for (const char c : t) {
      if (c == '\n') {
        out.push_back(line);
        line.clear();
      } else {
        line.push_back(c);
      }
    }
    return out;
  }

 private:
  char* buffer_ = nullptr;
  std::size_t size_ = 0;
  std::FILE* file_;
};

TEST(ProgressTest, LineCarriesCountRateAndEta) {
  EXPECT_EQ(ProgressReporter::formatLine("eval", 40, 120, "frames", 8.0, ""),
            "eval: 40/120 frames (33.3 %), 5 frames/s, 8.0 s elapsed, ETA 16.0 s");
  EXPECT_EQ(ProgressReporter::formatLine("train", 3, 3, "trees", 200.0, "done"),
            "train: 3/3 trees (100.0 %), 0.015 trees/s, 3 min 20 s elapsed, done");
  EXPECT_EQ(ProgressReporter::formatLine("x", 0, 10, "items", 0.0, ""),
            "x: 0/10 items (0.0 %), 0 items/s, 0.0 s elapsed, ETA unknown");
}

// Not a terminal (a pipe, a CI log): whole lines each 10 % and each 10 s,
// none in between, and a final line.
TEST(ProgressTest, LogModePrintsAtEveryTenthAndEveryIntervalOnly) {
  Captured out;
  double now = 0.0;
  {
    ProgressReporter progress("label", 1000, "frames", {}, out.file(), [&] { return now; });
    EXPECT_EQ(progress.mode(), ProgressOptions::Mode::kLog);  // a memstream is no terminal
    for (int i = 1; i <= 1000; ++i) {
      now += 0.001;
      progress.update(static_cast<std::uint64_t>(i));
    }
    EXPECT_EQ(out.lines().size(), 9u) << out.text();  // 10 %, …, 90 %
    EXPECT_NE(out.lines()[0].find("label: 100/1000 frames (10.0 %)"), std::string::npos)
        << out.text();
    progress.finish();
  }
  ASSERT_EQ(out.lines().size(), 10u);
  EXPECT_NE(out.lines().back().find("1000/1000 frames (100.0 %)"), std::string::npos);

  // Slow work: one line per 10 s even within one tenth.
  Captured slow;
  now = 0.0;
  ProgressReporter progress("train", 1000000, "samples", {}, slow.file(), [&] { return now; });
  for (int i = 1; i <= 60; ++i) {
    now += 1.0;
    progress.update(static_cast<std::uint64_t>(i), "tree 1/2");
  }
  ASSERT_EQ(slow.lines().size(), 6u) << slow.text();
  EXPECT_NE(slow.lines()[0].find("10.0 s elapsed"), std::string::npos) << slow.text();
  EXPECT_NE(slow.lines()[0].find("ETA"), std::string::npos);
  EXPECT_NE(slow.lines()[0].find(", tree 1/2"), std::string::npos);
}

TEST(ProgressTest, TerminalModeRedrawsOneLineAndOffPrintsNothing) {
  Captured tty;
  double now = 0.0;
  ProgressOptions options;
  options.mode = ProgressOptions::Mode::kTerminal;
  {
    ProgressReporter progress("eval3d", 10, "frames", options, tty.file(), [&] { return now; });
    for (int i = 1; i <= 10; ++i) {
      now += 0.3;
      progress.step();
    }
  }  // the destructor ends the line
  const std::string text = tty.text();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\r'), 11) << text;
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;

  Captured quiet;
  options.mode = ProgressOptions::Mode::kOff;
  {
    ProgressReporter progress("eval", 10, "frames", options, quiet.file(), [&] { return now; });
    for (int i = 1; i <= 10; ++i) progress.step();
    progress.finish();
  }
  EXPECT_TRUE(quiet.text().empty());
}

}  // namespace
}  // namespace semmap
