#include "semmap/core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace semmap {
namespace {

std::string seconds(double s) {
  char buf[32];
  if (s < 100.0) {
    std::snprintf(buf, sizeof(buf), "%.1f s", s);
  } else if (s < 6000.0) {
    std::snprintf(buf, sizeof(buf), "%.0f min %02.0f s", std::floor(s / 60.0),
                  std::fmod(std::floor(s), 60.0));
  } else {
    std::snprintf(buf, sizeof(buf), "%.1f h", s / 3600.0);
  }
  return buf;
}

}  // namespace

ProgressReporter::ProgressReporter(std::string what, std::uint64_t total, std::string unit,
                                   const ProgressOptions& options, std::FILE* out, Clock clock)
    : what_(std::move(what)),
      unit_(std::move(unit)),
      total_(total),
      options_(options),
      mode_(options.mode),
      out_(out),
      clock_(std::move(clock)) {
  if (!clock_) {
    const auto start = std::chrono::steady_clock::now();
    clock_ = [start] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
  }
  if (out_ == nullptr) mode_ = ProgressOptions::Mode::kOff;
  if (mode_ == ProgressOptions::Mode::kAuto) {
    mode_ =
        isatty(fileno(out_)) == 1 ? ProgressOptions::Mode::kTerminal : ProgressOptions::Mode::kLog;
  }
  options_.log_interval_s = options_.log_interval_s > 0.0 ? options_.log_interval_s
                                                          : ProgressOptions::kDefaultLogIntervalS;
  options_.log_fraction = options_.log_fraction > 0.0 && options_.log_fraction <= 1.0
                              ? options_.log_fraction
                              : ProgressOptions::kDefaultLogFraction;
  start_s_ = clock_();
  last_print_s_ = start_s_;
}

ProgressReporter::~ProgressReporter() {
  if (!finished_ && printed_) finish();
}

std::string ProgressReporter::formatLine(const std::string& what, std::uint64_t done,
                                         std::uint64_t total, const std::string& unit,
                                         double elapsed_s, const std::string& detail) {
  std::string line = what + ": " + std::to_string(done);
  char buf[160];
  if (total > 0) {
    std::snprintf(buf, sizeof(buf), "/%llu %s (%.1f %%)", static_cast<unsigned long long>(total),
                  unit.c_str(), 100.0 * static_cast<double>(done) / static_cast<double>(total));
  } else {
    std::snprintf(buf, sizeof(buf), " %s", unit.c_str());
  }
  line += buf;
  const double rate = elapsed_s > 0.0 ? static_cast<double>(done) / elapsed_s : 0.0;
  std::snprintf(buf, sizeof(buf), ", %.3g %s/s, %s elapsed", rate, unit.c_str(),
                seconds(elapsed_s).c_str());
  line += buf;
  if (total > 0 && done < total) {
    line += rate > 0.0 ? ", ETA " + seconds(static_cast<double>(total - done) / rate)
                       : std::string(", ETA unknown");
  }
  if (!detail.empty()) line += ", " + detail;
  return line;
}

void ProgressReporter::print(const std::string& line, bool final_line) {
  if (mode_ == ProgressOptions::Mode::kTerminal) {
    // Pad over a longer previous line; the final line ends it.
    std::fprintf(out_, "\r%-100s%s", line.c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(out_, "%s\n", line.c_str());
  }
  std::fflush(out_);
  printed_ = true;
}

void ProgressReporter::update(std::uint64_t done, const std::string& detail) {
  std::lock_guard<std::mutex> lock(mutex_);
  updateLocked(done, detail);
}

void ProgressReporter::step(const std::string& detail) {
  std::lock_guard<std::mutex> lock(mutex_);
  updateLocked(done_ + 1, detail);
}

void ProgressReporter::updateLocked(std::uint64_t done, const std::string& detail) {
  if (done < done_ || finished_) return;
  done_ = done;
  if (mode_ == ProgressOptions::Mode::kOff) return;
  const double now = clock_();
  bool due = false;
  if (mode_ == ProgressOptions::Mode::kTerminal) {
    due = now - last_print_s_ >= options_.tty_interval_s;
  } else {
    const double step = options_.log_fraction * static_cast<double>(total_);
    // Each crossing of another log_fraction of the total, or the interval.
    const bool fraction = total_ > 0 && done < total_ &&
                          std::floor(static_cast<double>(done) / step) >
                              std::floor(static_cast<double>(last_print_done_) / step);
    due = fraction || now - last_print_s_ >= options_.log_interval_s;
  }
  if (!due) return;
  last_print_s_ = now;
  last_print_done_ = done;
  print(formatLine(what_, done_, total_, unit_, now - start_s_, detail), false);
}

void ProgressReporter::finish(const std::string& detail) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (mode_ == ProgressOptions::Mode::kOff) return;
  print(formatLine(what_, done_, total_, unit_, clock_() - start_s_, detail), true);
}

}  // namespace semmap
