#pragma once

#include <chrono>

namespace semmap {

/// Milliseconds from `t` to now on the steady clock.
inline double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

/// Wall-clock stopwatch on the steady clock, for stage timings in replies
/// and logs (benchmarks use Google Benchmark instead).
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  void reset() { start_ = std::chrono::steady_clock::now(); }
  double elapsedMs() const { return msSince(start_); }
  double elapsedS() const { return elapsedMs() * 1e-3; }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace semmap
