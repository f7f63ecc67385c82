#pragma once

// Platform-independent random numbers for the generator. std::*_distribution
// results differ between standard libraries, which would break "same seed,
// byte-identical output" across machines, so everything here is our own.

#include <cmath>
#include <cstdint>
#include <numbers>

namespace semmap::internal {

inline std::uint64_t splitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Hash of several 64-bit values: a counter-based stream for per-pixel noise.
inline std::uint64_t hashCombine(std::uint64_t a, std::uint64_t b) {
  return splitMix64(a ^ splitMix64(b + 0x632BE59BD9B4E019ull));
}
inline std::uint64_t hash3(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return hashCombine(hashCombine(a, b), c);
}

/// Uniform in [0, 1) with 53 bits.
inline double unitFromHash(std::uint64_t h) {
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

/// Standard normal from two hashes (Box–Muller).
inline double normalFromHashes(std::uint64_t h1, std::uint64_t h2) {
  const double u1 = 1.0 - unitFromHash(h1);  // (0, 1]
  const double u2 = unitFromHash(h2);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

/// Approximately standard normal from one hash: the sum of four 16-bit
/// uniforms (Irwin–Hall), rescaled to unit variance; tails end at ±3.46.
/// Four times cheaper than Box–Muller, used for colour noise.
inline double approxNormalFromHash(std::uint64_t h) {
  const double sum =
      static_cast<double>((h & 0xFFFF) + ((h >> 16) & 0xFFFF) + ((h >> 32) & 0xFFFF) + (h >> 48));
  // Each term is uniform on [0, 65535]: mean 4·32767.5, variance 4·65536²/12.
  return (sum - 131070.0) * (1.7320508075688772 / 65536.0);
}

/// Sequential generator (SplitMix64) for scene drawing.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(splitMix64(seed ^ 0xD1B54A32D192ED03ull)) {}
  std::uint64_t next() {
    state_ += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return unitFromHash(next()); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Integer in [0, n).
  int index(int n) { return static_cast<int>(uniform() * n) % n; }
  bool bernoulli(double p) { return uniform() < p; }
  double normal() {
    const std::uint64_t a = next();
    const std::uint64_t b = next();
    return normalFromHashes(a, b);
  }

 private:
  std::uint64_t state_;
};

}  // namespace semmap::internal
