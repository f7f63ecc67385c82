#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace semmap::internal {

/// OctoMap key (x, y, z: 16 bits each) packed into one integer.
inline std::uint64_t packKey(std::uint32_t x, std::uint32_t y, std::uint32_t z) {
  return static_cast<std::uint64_t>(x) | (static_cast<std::uint64_t>(y) << 16) |
         (static_cast<std::uint64_t>(z) << 32);
}
inline std::uint32_t keyX(std::uint64_t k) { return static_cast<std::uint32_t>(k & 0xFFFF); }
inline std::uint32_t keyY(std::uint64_t k) { return static_cast<std::uint32_t>((k >> 16) & 0xFFFF); }
inline std::uint32_t keyZ(std::uint64_t k) { return static_cast<std::uint32_t>((k >> 32) & 0xFFFF); }

/// Spreads 16 bits to every third bit position.
inline std::uint64_t spreadBits3(std::uint64_t a) {
  a &= 0xFFFF;
  a = (a | (a << 32)) & 0x001F00000000FFFFull;
  a = (a | (a << 16)) & 0x001F0000FF0000FFull;
  a = (a | (a << 8)) & 0x100F00F00F00F00Full;
  a = (a | (a << 4)) & 0x10C30C30C30C30C3ull;
  a = (a | (a << 2)) & 0x1249249249249249ull;
  return a;
}

/// Morton code whose 3-bit group at level b is OctoMap's child index at
/// that level (x → bit 0, y → bit 1, z → bit 2), so sorting by it is a
/// depth-first traversal of the tree in child order.
inline std::uint64_t mortonCode(std::uint32_t x, std::uint32_t y, std::uint32_t z) {
  return spreadBits3(x) | (spreadBits3(y) << 1) | (spreadBits3(z) << 2);
}

/// Open-addressing hash map from packed keys to uint32 values, cleared in
/// O(1) by bumping a generation stamp, so one frame's tables are reused by
/// the next without touching their memory. Not thread safe.
class KeyTable {
 public:
  void clear() {
    ++generation_;
    size_ = 0;
    if (generation_ == 0) {  // wrapped: stale stamps could alias
      std::fill(stamps_.begin(), stamps_.end(), 0u);
      generation_ = 1;
    }
  }

  /// Value slot for `key`; `inserted` says whether it was new (then the slot
  /// holds `value_if_new`).
  [[gnu::always_inline]] inline std::uint32_t findOrInsert(std::uint64_t key, std::uint32_t value_if_new, bool& inserted) {
    if ((size_ + 1) * 2 > capacity()) [[unlikely]] grow();
    std::size_t i = slot(key);
    const std::size_t mask = capacity() - 1;
    for (;;) {
      if (stamps_[i] != generation_) {
        stamps_[i] = generation_;
        keys_[i] = key;
        values_[i] = value_if_new;
        ++size_;
        inserted = true;
        return value_if_new;
      }
      if (keys_[i] == key) {
        inserted = false;
        return values_[i];
      }
      i = (i + 1) & mask;
    }
  }

  bool contains(std::uint64_t key) const {
    if (size_ == 0) return false;
    std::size_t i = slot(key);
    const std::size_t mask = capacity() - 1;
    for (;;) {
      if (stamps_[i] != generation_) return false;
      if (keys_[i] == key) return true;
      i = (i + 1) & mask;
    }
  }

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return keys_.size(); }
  std::size_t memoryBytes() const { return capacity() * (sizeof(std::uint64_t) + 2 * sizeof(std::uint32_t)); }

 private:
  std::size_t slot(std::uint64_t key) const {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);
  }

  void grow() {
    const std::size_t new_capacity = capacity() == 0 ? 1024 : capacity() * 2;
    std::vector<std::uint64_t> old_keys = std::move(keys_);
    std::vector<std::uint32_t> old_values = std::move(values_);
    std::vector<std::uint32_t> old_stamps = std::move(stamps_);
    const std::uint32_t old_generation = generation_;
    keys_.assign(new_capacity, 0);
    values_.assign(new_capacity, 0);
    stamps_.assign(new_capacity, 0);
    generation_ = 1;
    shift_ = 64;
    for (std::size_t c = new_capacity; c > 1; c >>= 1) --shift_;
    size_ = 0;
    for (std::size_t i = 0; i < old_keys.size(); ++i) {
      if (old_stamps[i] != old_generation) continue;
      std::size_t j = slot(old_keys[i]);
      while (stamps_[j] == generation_) j = (j + 1) & (new_capacity - 1);
      stamps_[j] = generation_;
      keys_[j] = old_keys[i];
      values_[j] = old_values[i];
      ++size_;
    }
  }

  std::vector<std::uint64_t> keys_;
  std::vector<std::uint32_t> values_;
  std::vector<std::uint32_t> stamps_;
  std::uint32_t generation_ = 1;
  int shift_ = 64;
  std::size_t size_ = 0;
};

}  // namespace semmap::internal
