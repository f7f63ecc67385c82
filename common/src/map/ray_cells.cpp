#include "ray_cells.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace semmap::internal {

namespace {

constexpr double kKeyCenter = 32768.0;

}  // namespace

void RayCells::clear() {
  for (std::size_t i = 0; i < used_; ++i) std::memset(blocks_[i].words, 0, sizeof(Block));
  used_ = 0;
  index_.clear();
}

RayCells::Block* RayCells::switchBlock(std::uint64_t block_key) {
  bool inserted = false;
  const std::uint32_t b =
      index_.findOrInsert(block_key, static_cast<std::uint32_t>(used_), inserted);
  if (inserted) {
    if (used_ == blocks_.size()) blocks_.emplace_back();  // value-initialised: zero
    if (used_ == block_keys_.size()) block_keys_.push_back(0);
    block_keys_[used_] = block_key;
    ++used_;
  }
  return &blocks_[b];
}

void RayCells::addRay(const std::array<double, 3>& origin,
                      const std::array<std::uint32_t, 3>& origin_key,
                      const std::array<std::uint32_t, 3>& end, double resolution) {
  if (origin_key == end) return;
  double dir[3];
  double length_sq = 0.0;
  for (int a = 0; a < 3; ++a) {
    dir[a] = (static_cast<double>(end[a]) - kKeyCenter + 0.5) * resolution - origin[a];
    length_sq += dir[a] * dir[a];
  }
  const double length = std::sqrt(length_sq);
  int step[3];
  double t_max[3];
  double t_delta[3];
  std::int64_t cur[3];
  std::int64_t budget = 3;  // the DDA crosses at most Σ|Δkey| cell borders
  for (int a = 0; a < 3; ++a) {
    dir[a] /= length;
    cur[a] = origin_key[a];
    budget += std::llabs(static_cast<std::int64_t>(end[a]) - cur[a]);
    if (dir[a] == 0.0) {
      step[a] = 0;
      t_max[a] = std::numeric_limits<double>::max();
      t_delta[a] = std::numeric_limits<double>::max();
      continue;
    }
    step[a] = dir[a] > 0.0 ? 1 : -1;
    // Distance along the ray to the border of the origin cell it leaves by.
    const double border =
        (static_cast<double>(cur[a]) - kKeyCenter + 0.5 + 0.5 * step[a]) * resolution;
    t_max[a] = (border - origin[a]) / dir[a];
    t_delta[a] = resolution / std::fabs(dir[a]);
  }
  // The walk's block and its key live in registers: a member would be
  // reloaded after every bit store (uint64 words may alias it).
  std::uint64_t block_key = ~0ull;
  Block* block = nullptr;
  const auto set = [&](std::uint32_t x, std::uint32_t y, std::uint32_t z) {
    const std::uint64_t key = packKey(x >> kBlockShift, y >> kBlockShift, z >> kBlockShift);
    if (key != block_key) [[unlikely]] {
      block = switchBlock(key);
      block_key = key;
    }
    const unsigned local = kSpread4[x & 15u] | (kSpread4[y & 15u] << 1) | (kSpread4[z & 15u] << 2);
    block->words[local >> 6] |= 1ull << (local & 63u);
  };
  set(origin_key[0], origin_key[1], origin_key[2]);
  while (budget-- > 0) {
    // The axis whose border comes first (ties: the later axis, as in
    // "t0 < t1 ? (t0 < t2 ? 0 : 2) : (t1 < t2 ? 1 : 2)"), selected without
    // branches: which axis steps next is data, and a mispredicted branch
    // per step costed more than the rest of the step.
    const int c = t_max[0] < t_max[1] ? 0 : 1;
    const double m = c == 0 ? t_max[0] : t_max[1];
    const int a = m < t_max[2] ? c : 2;
    cur[a] += step[a];
    t_max[a] += t_delta[a];
    const std::int64_t differ = (cur[0] ^ static_cast<std::int64_t>(end[0])) |
                                (cur[1] ^ static_cast<std::int64_t>(end[1])) |
                                (cur[2] ^ static_cast<std::int64_t>(end[2]));
    if (differ == 0) return;
    if (cur[a] < 0 || cur[a] > 0xFFFF) return;
    // Past the endpoint without entering its cell (the ray grazed a corner
    // or edge): stop, as OctoMap does, at the first cell the ray leaves
    // beyond its length.
    if (std::min(std::min(t_max[0], t_max[1]), t_max[2]) > length) return;
    set(static_cast<std::uint32_t>(cur[0]), static_cast<std::uint32_t>(cur[1]),
        static_cast<std::uint32_t>(cur[2]));
  }
}

void RayCells::extract(const std::vector<std::uint64_t>& exclude, std::vector<std::uint64_t>& out) {
  order_.resize(used_);
  for (std::size_t i = 0; i < used_; ++i) {
    const std::uint64_t k = block_keys_[i];
    order_[i] = {mortonCode(keyX(k) << kBlockShift, keyY(k) << kBlockShift, keyZ(k) << kBlockShift),
                 static_cast<std::uint32_t>(i)};
  }
  std::sort(order_.begin(), order_.end());
  std::size_t ex = 0;
  for (const auto& [base, b] : order_) {
    const Block& block = blocks_[b];
    for (std::size_t w = 0; w < kWords; ++w) {
      std::uint64_t bits = block.words[w];
      while (bits != 0) {
        const unsigned bit = static_cast<unsigned>(std::countr_zero(bits));
        bits &= bits - 1;
        const std::uint64_t code = base | (w * 64 + bit);
        while (ex < exclude.size() && exclude[ex] < code) ++ex;
        if (ex < exclude.size() && exclude[ex] == code) continue;
        out.push_back(code);
      }
    }
  }
  clear();
}

std::size_t RayCells::memoryBytes() const {
  return index_.memoryBytes() + blocks_.capacity() * sizeof(Block) +
         block_keys_.capacity() * sizeof(std::uint64_t) + order_.capacity() * sizeof(order_[0]);
}

}  // namespace semmap::internal
