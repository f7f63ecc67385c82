#pragma once

/// @file
/// The journal's encoding of a MapFrameUpdate (what one frame did to a
/// map), lossless: decoding gives back the identical struct, so replaying
/// it with SemanticMap::applyUpdate restores the map bit for bit.
///
/// Layout, version 1: u8 codec version | u8 compression (0 none, 1 zstd) |
/// u32 body bytes before compression | body. The body (little-endian,
/// varints are LEB128):
///   varint classes n | f32 × n log_offset | f32 × n log_voxel_prior |
///   f32 evidence_log_floor |
///   varint voxels V | V varint Morton deltas (the first from 0) |
///   V varint pixel counts | n columns of V u16 evidence (class-major) |
///   3 columns of V u16 mean offsets (axis-major) |
///   u8 free-space mode | u8 free level | varint cells C |
///   C varint deltas of the cell codes shifted right by 3 × level.
/// Version 2 appends the view (issue 22): u8 has_view, and when 1,
/// f32 × 3 sensor origin and f64 timestamp. Version 1 encodings decode
/// with has_view false.
/// Keys ascend, so their deltas take 1-2 bytes; class-major columns put
/// similar values side by side, which is what zstd then compresses.

#include <string>
#include <string_view>

#include "semmap/core/result.h"
#include "semmap/map/map_frame_update.h"

namespace semmap::persist {

inline constexpr std::uint8_t kUpdateCodecVersion = 2;

struct UpdateCodecOptions {
  /// zstd level; 0 stores the body uncompressed. Level 1 measured the best
  /// size per millisecond on kitchen frames (docs/operations.md).
  int zstd_level = 1;
};

std::string encodeUpdate(const MapFrameUpdate& update, const UpdateCodecOptions& options = {});

/// kDataLoss for a truncated or malformed encoding, kInvalidArgument for an
/// unknown codec version; never allocates more than the input justifies
/// (a zstd body may expand up to its declared size, itself capped). The
/// struct's own invariants are checked by applyUpdate.
Result<MapFrameUpdate> decodeUpdate(std::string_view bytes);

}  // namespace semmap::persist
