#pragma once

// Internal to the engine (Ceres' include/ceres/internal/ pattern): the
// little-endian byte encoding every semmap file format shares (model files,
// map files, the persistence journal and snapshots). Not part of the public
// API; its spelling may change with any release.

#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>

#include "semmap/core/check.h"
#include "semmap/core/status.h"

namespace semmap::internal {

static_assert(std::endian::native == std::endian::little,
              "semmap's files are little-endian; add byte swaps");

/// Appends the bytes of a trivially copyable value (little-endian).
template <typename T>
void appendRaw(std::string& out, T v) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

/// The value stored at `at`. The caller has checked that sizeof(T) bytes
/// are there.
template <typename T>
T loadRaw(std::string_view bytes, std::size_t at) {
  static_assert(std::is_trivially_copyable_v<T>);
  T v{};
  std::memcpy(&v, bytes.data() + at, sizeof(T));
  return v;
}

/// FNV-1a 64 of `bytes`: the checksum of model and map files.
std::uint64_t fnv1a64(std::string_view bytes);

/// The framing of model and map files: `magic` (8 bytes) | u32 format
/// version | u64 payload bytes | payload | u64 FNV-1a 64 of the payload.
inline constexpr std::size_t kCheckedHeaderBytes = 8 + 4 + 8;
std::string frameWithChecksum(const char (&magic)[8], std::uint32_t version,
                              std::string_view payload);

/// Builds a payload: values and length-prefixed strings, appended in order.
class ByteWriter {
 public:
  template <typename T>
  void put(T v) {
    appendRaw(out_, v);
  }
  /// A LengthT byte count, then the bytes. The string must fit LengthT (a
  /// format with a shorter limit cuts it before).
  template <typename LengthT>
  void putString(std::string_view s) {
    SEMMAP_CHECK(s.size() <= std::numeric_limits<LengthT>::max()) << s.size();
    put(static_cast<LengthT>(s.size()));
    out_.append(s);
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

/// Reads a payload written by ByteWriter. Every read is bounds-checked and
/// fails with kDataLoss naming `source`, what was being read and where, so a
/// truncated or hostile file is an error, never a crash. Holds a view:
/// `bytes` must outlive the reader.
class ByteReader {
 public:
  ByteReader(std::string_view bytes, std::string source)
      : bytes_(bytes), source_(std::move(source)) {}

  template <typename T>
  Status get(T& v, const char* what) {
    if (remaining() < sizeof(T)) return truncated(what);
    v = loadRaw<T>(bytes_, pos_);
    pos_ += sizeof(T);
    return okStatus();
  }
  /// A string written by putString<LengthT>; longer than `max_bytes` is
  /// kDataLoss (a corrupt length must not allocate gigabytes).
  template <typename LengthT>
  Status getString(std::string& s, const char* what, std::size_t max_bytes) {
    LengthT size = 0;
    SEMMAP_RETURN_IF_ERROR(get(size, what));
    if (size > max_bytes) {
      return error(std::string(what) + " claims " + std::to_string(size) + " bytes (limit " +
                   std::to_string(max_bytes) + ")");
    }
    if (remaining() < size) return truncated(what);
    s.assign(bytes_.data() + pos_, size);
    pos_ += size;
    return okStatus();
  }

  std::size_t remaining() const { return bytes_.size() - pos_; }
  const std::string& source() const { return source_; }
  /// kDataLoss "<source>: <what> at payload byte <position>".
  Status error(const std::string& what) const;
  /// kDataLoss: the payload ends inside `what`.
  Status truncated(const char* what) const;

 private:
  std::string_view bytes_;
  std::size_t pos_ = 0;
  std::string source_;
};

}  // namespace semmap::internal
