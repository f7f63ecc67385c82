#pragma once

#include <cstddef>
#include <cstdint>

namespace semmap::internal {

// Pixel codes above any packed key (keys use 48 bits).
inline constexpr std::uint64_t kCodeNoDistribution = ~0ull;
inline constexpr std::uint64_t kCodeOutOfRange = ~0ull - 1;
inline constexpr std::uint64_t kCodeOutsideMap = ~0ull - 3;

/// One row of pixels to key: n pixels at depth[i] whose unit-depth rays are
/// (ray_x[i], ray_y[i], 1) in the camera frame.
struct KeyRow {
  const float* depth;
  const float* ray_x;
  const float* ray_y;
  std::size_t n;
};

/// The frame constants of keying.
struct KeyFrame {
  float R[9];  ///< row-major rotation of T_W_C
  float t[3];  ///< translation of T_W_C
  float min_depth_m;
  float max_depth_m;
  double inv_res;  ///< 1 / voxel size
};

/// Per pixel: the packed OctoMap key (x | y << 16 | z << 32) of its point
/// p_W = R·(d·x, d·y, d) + t (per row
/// r0·x + (r1·y + r2·z), as Eigen evaluates a 3×3 product), or kCodeOutOfRange (depth not in
/// [min, max] or invalid) or kCodeOutsideMap (beyond the addressable cube);
/// and in `offsets` where the point lies inside its voxel, 3 × 10-bit
/// fractions of the edge (truncated), x | y << 10 | z << 20 (only written
/// for keyed pixels). The key is OctoMap's coordToKey: floor(coordinate ·
/// inv_res) in double, + 2^15. Highway picks the instruction set at run
/// time; every target computes the same IEEE operations in the same order
/// (built with -ffp-contract=off), so the result does not depend on the
/// machine.
void computeRowKeys(const KeyFrame& frame, const KeyRow& row, std::uint64_t* codes,
                    std::uint32_t* offsets);

}  // namespace semmap::internal
