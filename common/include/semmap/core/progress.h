#pragma once

/// @file
/// One progress display for the long-running commands (train, eval, label,
/// eval3d, map fuse): on a terminal a line redrawn in place ('\r') at most
/// every tty_interval_s; anywhere else (a pipe, a CI log, a nohup file) a
/// whole line every log_interval_s or each time another log_fraction of the
/// work is done, whichever comes first, so logs show life without filling
/// up. Every line carries done/total, the rate and the ETA.

#include <cstdint>
#include <cstdio>
#include <functional>
#include <mutex>
#include <string>

namespace semmap {

struct ProgressOptions {
  static constexpr double kDefaultLogIntervalS = 10.0;
  static constexpr double kDefaultLogFraction = 0.10;

  enum class Mode {
    kAuto,      ///< kTerminal when the stream is a terminal, else kLog
    kTerminal,  ///< one line redrawn in place
    kLog,       ///< whole lines at a steady interval
    kOff,       ///< nothing (--quiet)
  };
  Mode mode = Mode::kAuto;
  double tty_interval_s = 0.25;
  double log_interval_s = kDefaultLogIntervalS;  ///< > 0
  double log_fraction = kDefaultLogFraction;     ///< in (0, 1]
};

/// Reports `done` of `total` units ("frames", "samples") of a task named
/// `what` ("eval"). Thread safe: update() may be called from workers.
/// Lines look like
///   eval: 40/120 frames (33.3 %), 5.2 frames/s, 7.7 s elapsed, ETA 15 s [detail]
class ProgressReporter {
 public:
  /// Seconds since an arbitrary start; tests pass their own clock.
  using Clock = std::function<double()>;

  ProgressReporter(std::string what, std::uint64_t total, std::string unit,
                   const ProgressOptions& options = {}, std::FILE* out = stderr, Clock clock = {});
  ProgressReporter(const ProgressReporter&) = delete;
  ProgressReporter& operator=(const ProgressReporter&) = delete;

  /// `done` units so far (monotone; smaller values are ignored), with an
  /// optional detail for the end of the line ("tree 2/3, depth 14").
  void update(std::uint64_t done, const std::string& detail = {});
  /// Adds one unit.
  void step(const std::string& detail = {});
  /// A last line with the totals (terminal: ends the redrawn line). Also
  /// called by the destructor when it was not called.
  void finish(const std::string& detail = {});
  ~ProgressReporter();

  /// The mode kAuto resolved to.
  ProgressOptions::Mode mode() const { return mode_; }
  /// "what: done/total unit (p %), rate unit/s, t s elapsed, ETA e s"
  /// (public so tests check the wording).
  static std::string formatLine(const std::string& what, std::uint64_t done, std::uint64_t total,
                                const std::string& unit, double elapsed_s,
                                const std::string& detail);

 private:
  void print(const std::string& line, bool final_line);
  void updateLocked(std::uint64_t done, const std::string& detail);

  std::string what_, unit_;
  std::uint64_t total_;
  ProgressOptions options_;
  ProgressOptions::Mode mode_;
  std::FILE* out_;
  Clock clock_;
  std::mutex mutex_;
  std::uint64_t done_ = 0;
  double start_s_ = 0.0;
  double last_print_s_ = 0.0;
  std::uint64_t last_print_done_ = 0;
  bool printed_ = false;
  bool finished_ = false;
};

}  // namespace semmap
