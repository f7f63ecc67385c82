#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace semmap::internal {

/// Levels of an OctoMap tree (16-bit keys per axis): a key at depth d has
/// 16 - d low bits that do not matter.
inline constexpr unsigned kTreeDepth = 16;

/// OctoMap key (x, y, z: 16 bits each) packed into one integer.
inline std::uint64_t packKey(std::uint32_t x, std::uint32_t y, std::uint32_t z) {
  return static_cast<std::uint64_t>(x) | (static_cast<std::uint64_t>(y) << 16) |
         (static_cast<std::uint64_t>(z) << 32);
}
inline std::uint32_t keyX(std::uint64_t k) {
  return static_cast<std::uint32_t>(k & 0xFFFF);
}
inline std::uint32_t keyY(std::uint64_t k) {
  return static_cast<std::uint32_t>((k >> 16) & 0xFFFF);
}
inline std::uint32_t keyZ(std::uint64_t k) {
  return static_cast<std::uint32_t>((k >> 32) & 0xFFFF);
}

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
      for (Slot& slot : slots_) slot.stamp = 0;
      generation_ = 1;
    }
  }

  /// Value slot for `key`; `inserted` says whether it was new (then the slot
  /// holds `value_if_new`).
  [[gnu::always_inline]] inline std::uint32_t findOrInsert(std::uint64_t key,
                                                           std::uint32_t value_if_new,
                                                           bool& inserted) {
    if ((size_ + 1) * 2 > slots_.size()) [[unlikely]]
      grow();
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = index(key);; i = (i + 1) & mask) {
      Slot& slot = slots_[i];
      if (slot.stamp != generation_) {
        slot = {key, value_if_new, generation_};
        ++size_;
        inserted = true;
        return value_if_new;
      }
      if (slot.key == key) {
        inserted = false;
        return slot.value;
      }
    }
  }

  bool contains(std::uint64_t key) const {
    if (size_ == 0) return false;
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = index(key);; i = (i + 1) & mask) {
      const Slot& slot = slots_[i];
      if (slot.stamp != generation_) return false;
      if (slot.key == key) return true;
    }
  }

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return slots_.size(); }
  std::size_t memoryBytes() const { return slots_.capacity() * sizeof(Slot); }

 private:
  // Key, value and stamp side by side: one cache line per probe.
  struct Slot {
    std::uint64_t key;
    std::uint32_t value;
    std::uint32_t stamp;
  };

  std::size_t index(std::uint64_t key) const {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);
  }

  void grow() {
    const std::size_t new_capacity = slots_.empty() ? 4096 : slots_.size() * 2;
    std::vector<Slot> old = std::move(slots_);
    const std::uint32_t old_generation = generation_;
    slots_.assign(new_capacity, Slot{0, 0, 0});
    generation_ = 1;
    shift_ = 64;
    for (std::size_t c = new_capacity; c > 1; c >>= 1) --shift_;
    size_ = 0;
    for (const Slot& slot : old) {
      if (slot.stamp != old_generation) continue;
      std::size_t j = index(slot.key);
      while (slots_[j].stamp == generation_) j = (j + 1) & (new_capacity - 1);
      slots_[j] = {slot.key, slot.value, generation_};
      ++size_;
    }
  }

  std::vector<Slot> slots_;
  std::uint32_t generation_ = 1;
  int shift_ = 64;
  std::size_t size_ = 0;
};

}  // namespace semmap::internal
