#pragma once

/// @file
/// A session's snapshot: its metadata and its whole map, checksummed, in
/// one file that is replaced atomically (writeFileAtomic).
///
/// File layout (little-endian), version 1:
///   "SEMMAPSS" | u32 format version | u32 reserved (0) | u64 payload bytes |
///   payload | u32 CRC-32C of the payload
/// Payload: u32 entry count, entries of (u32 key bytes, key, u32 value
/// bytes, value), then u64 map bytes and the map file (SemanticMap::
/// serialize, with its own magic, version and checksum). Metadata travels as
/// text key/value pairs so a later version adds keys without a format
/// change; keys this build does not know are kept and written back.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "semmap/core/result.h"

namespace semmap::persist {

/// What a session is besides its map. Counters are as of the snapshot; the
/// journal's records add to them on replay.
struct SessionMetadata {
  std::string session_id;
  /// Who created the session (the service's notion of a client identity;
  /// empty when the service has none).
  std::string owner;
  /// Model name the session labels with; empty for an imported map
  /// without one.
  std::string model;
  int label_stride = 1;
  /// The floor given at creation for the height features (world frame;
  /// unset: estimated per frame). Keys "up_w" ("x,y,z") and
  /// "floor_height_m"; snapshots written before them have neither.
  std::optional<Eigen::Vector3d> up_W;
  std::optional<double> floor_height_m;
  bool imported = false;
  double created_unix_s = 0.0;
  std::uint64_t frames_fused = 0;
  std::uint64_t frames_rejected = 0;
  /// Highest client frame sequence fused (0 = none): frames at or below it
  /// are duplicates.
  std::uint64_t last_frame_sequence = 0;
  /// Last journal record whose effect the snapshot's map contains; replay
  /// starts after it.
  std::uint64_t journal_sequence = 0;
  /// Set when SaveMap wrote the map under a chosen name (kept on close).
  std::string saved_name;
  /// When this snapshot was written (retention of unloaded sessions).
  double snapshot_unix_s = 0.0;
  /// Keys of a newer build, preserved.
  std::map<std::string, std::string> extra;

  friend bool operator==(const SessionMetadata&, const SessionMetadata&) = default;
};

inline constexpr std::uint32_t kSnapshotFormatVersion = 1;

std::string encodeSnapshot(const SessionMetadata& meta, std::string_view map_bytes);

struct Snapshot {
  SessionMetadata meta;
  std::string map_bytes;
};

/// kInvalidArgument for a foreign file or unsupported version, kDataLoss
/// for a truncated or corrupted one (the CRC catches any change).
Result<Snapshot> decodeSnapshot(std::string_view bytes, std::string_view source);

}  // namespace semmap::persist
