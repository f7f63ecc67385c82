#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "key_table.h"

namespace semmap::internal {

/// The distinct leaf cells crossed by one frame's rays (FreeSpaceMode::
/// kFullRayCast), collected as bits.
///
/// Why bits in blocks: a kitchen frame at 2 cm casts ~30 k rays of ~150
/// cells each, 5 M cell visits that deduplicate to a few hundred thousand
/// cells. A hash probe per visit would dominate; a bit per cell costs one
/// or-instruction, and consecutive visits of a ray stay in one block, so the
/// block lookup (a hash) runs about once per 16 cells. Blocks are aligned
/// 16³ cubes of leaves whose 4096 bits are indexed by the local Morton code,
/// so the 12 low bits of a cell's global Morton code are its bit index, and
/// reading the blocks in Morton order yields the cells in Morton order
/// without a sort.
///
/// Memory: 512 B per touched block (a few thousand a frame), kept between
/// frames. Not thread safe.
class RayCells {
 public:
  /// Forgets the cells (keeps the memory).
  void clear();

  /// Adds the cells a ray from `origin` (metres) to the centre of leaf
  /// `end` (OctoMap key) crosses: the origin's cell included, `end`
  /// excluded, nothing when both are one cell. A 3-D DDA (Amanatides & Woo)
  /// over leaf cells in double precision, as OctoMap's computeRayKeys
  /// walks them. `origin_key` is the origin's cell (the caller checked it
  /// lies in the map).
  void addRay(const std::array<double, 3>& origin, const std::array<std::uint32_t, 3>& origin_key,
              const std::array<std::uint32_t, 3>& end, double resolution);

  /// Appends the cells, as Morton codes of leaves, ascending, to `out`,
  /// skipping every code also in `exclude` (ascending), and clears the set.
  void extract(const std::vector<std::uint64_t>& exclude, std::vector<std::uint64_t>& out);

  std::size_t memoryBytes() const;

 private:
  static constexpr unsigned kBlockShift = 4;  // 16 leaves per block edge
  static constexpr std::size_t kWords = (1u << (3 * kBlockShift)) / 64;
  struct Block {
    std::uint64_t words[kWords];
  };

  // Bit i of a 4-bit value moved to bit 3i.
  static constexpr std::array<std::uint16_t, 16> kSpread4 = [] {
    std::array<std::uint16_t, 16> t{};
    for (unsigned v = 0; v < 16; ++v) {
      unsigned s = 0;
      for (unsigned b = 0; b < 4; ++b) s |= ((v >> b) & 1u) << (3 * b);
      t[v] = static_cast<std::uint16_t>(s);
    }
    return t;
  }();

  // The block of a cell key's block, found or created; the block switch of
  // a ray's walk (once per ~16 cells).
  Block* switchBlock(std::uint64_t block_key);

  KeyTable index_;                         // packed block key → block number
  std::vector<Block> blocks_;              // the first used_ are in use
  std::vector<std::uint64_t> block_keys_;  // packed block key per block
  std::size_t used_ = 0;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order_;  // (block Morton, block)
};

}  // namespace semmap::internal
