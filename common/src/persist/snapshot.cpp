#include "semmap/persist/snapshot.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <vector>

#include "semmap/core/internal/byte_io.h"
#include "semmap/core/strings.h"
#include "semmap/persist/crc32c.h"

namespace semmap::persist {
namespace {

constexpr char kMagic[8] = {'S', 'E', 'M', 'M', 'A', 'P', 'S', 'S'};
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 8;
constexpr std::uint32_t kMaxEntries = 4096;

using internal::appendRaw;
using internal::loadRaw;

void putString(std::string& out, std::string_view s) {
  appendRaw(out, static_cast<std::uint32_t>(s.size()));
  out.append(s);
}

std::string numberText(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);  // shortest round-trip form
  return std::string(buf, r.ptr);
}

template <typename T>
bool parseNumber(const std::string& text, T& out) {
  const auto r = std::from_chars(text.data(), text.data() + text.size(), out);
  return r.ec == std::errc() && r.ptr == text.data() + text.size();
}

std::vector<std::pair<std::string, std::string>> toEntries(const SessionMetadata& m) {
  std::vector<std::pair<std::string, std::string>> e = {
      {"session_id", m.session_id},
      {"owner", m.owner},
      {"model", m.model},
      {"label_stride", std::to_string(m.label_stride)},
      {"imported", m.imported ? "1" : "0"},
      {"created_unix_s", numberText(m.created_unix_s)},
      {"frames_fused", std::to_string(m.frames_fused)},
      {"frames_rejected", std::to_string(m.frames_rejected)},
      {"last_frame_sequence", std::to_string(m.last_frame_sequence)},
      {"journal_sequence", std::to_string(m.journal_sequence)},
      {"saved_name", m.saved_name},
      {"snapshot_unix_s", numberText(m.snapshot_unix_s)},
  };
  if (m.up_W.has_value()) {
    e.emplace_back("up_w", numberText(m.up_W->x()) + "," + numberText(m.up_W->y()) + "," +
                               numberText(m.up_W->z()));
  }
  if (m.floor_height_m.has_value()) e.emplace_back("floor_height_m", numberText(*m.floor_height_m));
  for (const auto& [k, v] : m.extra) e.emplace_back(k, v);
  return e;
}

Status fromEntry(SessionMetadata& m, const std::string& key, std::string value,
                 const std::string& source) {
  auto bad = [&] {
    return dataLossError(source + ": metadata " + key + " = '" + value + "' is not valid");
  };
  if (key == "session_id") {
    m.session_id = std::move(value);
  } else if (key == "owner") {
    m.owner = std::move(value);
  } else if (key == "model") {
    m.model = std::move(value);
  } else if (key == "saved_name") {
    m.saved_name = std::move(value);
  } else if (key == "label_stride") {
    if (!parseNumber(value, m.label_stride) || m.label_stride < 1) return bad();
  } else if (key == "up_w") {
    const std::vector<std::string> parts = split(value, ',');
    Eigen::Vector3d up;
    if (parts.size() != 3) return bad();
    for (int k = 0; k < 3; ++k)
      if (!parseNumber(parts[static_cast<std::size_t>(k)], up[k])) return bad();
    if (!up.allFinite()) return bad();
    m.up_W = up;
  } else if (key == "floor_height_m") {
    double h = 0.0;
    if (!parseNumber(value, h) || !std::isfinite(h)) return bad();
    m.floor_height_m = h;
  } else if (key == "imported") {
    if (value != "0" && value != "1") return bad();
    m.imported = value == "1";
  } else if (key == "created_unix_s") {
    if (!parseNumber(value, m.created_unix_s)) return bad();
  } else if (key == "snapshot_unix_s") {
    if (!parseNumber(value, m.snapshot_unix_s)) return bad();
  } else if (key == "frames_fused") {
    if (!parseNumber(value, m.frames_fused)) return bad();
  } else if (key == "frames_rejected") {
    if (!parseNumber(value, m.frames_rejected)) return bad();
  } else if (key == "last_frame_sequence") {
    if (!parseNumber(value, m.last_frame_sequence)) return bad();
  } else if (key == "journal_sequence") {
    if (!parseNumber(value, m.journal_sequence)) return bad();
  } else {
    m.extra[key] = std::move(value);
  }
  return okStatus();
}

}  // namespace

std::string encodeSnapshot(const SessionMetadata& meta, std::string_view map_bytes) {
  std::string payload;
  const auto entries = toEntries(meta);
  appendRaw(payload, static_cast<std::uint32_t>(entries.size()));
  for (const auto& [k, v] : entries) {
    putString(payload, k);
    putString(payload, v);
  }
  appendRaw(payload, static_cast<std::uint64_t>(map_bytes.size()));
  payload.append(map_bytes);

  std::string out;
  out.reserve(kHeaderBytes + payload.size() + 4);
  out.append(kMagic, sizeof(kMagic));
  appendRaw(out, kSnapshotFormatVersion);
  appendRaw(out, std::uint32_t{0});
  appendRaw(out, static_cast<std::uint64_t>(payload.size()));
  out.append(payload);
  appendRaw(out, crc32c(payload));
  return out;
}

Result<Snapshot> decodeSnapshot(std::string_view bytes, std::string_view source_view) {
  const std::string source(source_view);
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    return invalidArgumentError(source + ": not a semmap snapshot (no SEMMAPSS magic)");
  if (bytes.size() < kHeaderBytes)
    return dataLossError(source + ": truncated header (" + std::to_string(bytes.size()) +
                         " bytes)");
  const auto version = loadRaw<std::uint32_t>(bytes, 8);
  if (version < 1 || version > kSnapshotFormatVersion) {
    return invalidArgumentError(source + ": snapshot format version " + std::to_string(version) +
                                " is not supported (this build reads 1 to " +
                                std::to_string(kSnapshotFormatVersion) + ")");
  }
  const auto reserved = loadRaw<std::uint32_t>(bytes, 12);
  if (reserved != 0)
    return dataLossError(source + ": reserved header field is " + std::to_string(reserved) +
                         ", not 0");
  const auto payload_size = loadRaw<std::uint64_t>(bytes, 16);
  const std::size_t available = bytes.size() - kHeaderBytes;
  if (available < 4 || payload_size != available - 4) {
    return dataLossError(source + ": the header announces " + std::to_string(payload_size) +
                         " payload bytes plus a 4-byte CRC, the file has " +
                         std::to_string(available) + " bytes after the header");
  }
  const std::string_view payload = bytes.substr(kHeaderBytes, payload_size);
  const auto stored = loadRaw<std::uint32_t>(bytes, kHeaderBytes + payload_size);
  if (crc32c(payload) != stored)
    return dataLossError(source + ": CRC mismatch: the file is corrupted");

  // The CRC matched, so the lengths below were written by us; they are
  // still bounds-checked so a CRC collision cannot read out of range.
  std::size_t at = 0;
  auto take = [&](std::size_t n, std::string_view& out) {
    if (payload.size() - at < n) return false;
    out = payload.substr(at, n);
    at += n;
    return true;
  };
  auto takeU32 = [&](std::uint32_t& v) {
    std::string_view s;
    if (!take(4, s)) return false;
    std::memcpy(&v, s.data(), 4);
    return true;
  };
  const Status truncated = dataLossError(source + ": payload ends early");
  Snapshot snap;
  std::uint32_t entries = 0;
  if (!takeU32(entries) || entries > kMaxEntries) return truncated;
  for (std::uint32_t i = 0; i < entries; ++i) {
    std::uint32_t kn = 0;
    std::uint32_t vn = 0;
    std::string_view k;
    std::string_view v;
    if (!takeU32(kn) || !take(kn, k) || !takeU32(vn) || !take(vn, v)) return truncated;
    SEMMAP_RETURN_IF_ERROR(fromEntry(snap.meta, std::string(k), std::string(v), source));
  }
  std::string_view size_bytes;
  if (!take(8, size_bytes)) return truncated;
  std::uint64_t map_size = 0;
  std::memcpy(&map_size, size_bytes.data(), 8);
  std::string_view map;
  if (map_size != payload.size() - at || !take(map_size, map)) return truncated;
  snap.map_bytes.assign(map);
  return snap;
}

}  // namespace semmap::persist
