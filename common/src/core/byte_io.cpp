#include "semmap/core/internal/byte_io.h"

namespace semmap::internal {

std::uint64_t fnv1a64(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const char ch : bytes) {
    h ^= static_cast<unsigned char>(ch);
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string frameWithChecksum(const char (&magic)[8], std::uint32_t version,
                              std::string_view payload) {
  std::string out;
  out.reserve(kCheckedHeaderBytes + payload.size() + 8);
  out.append(magic, sizeof(magic));
  appendRaw(out, version);
  appendRaw(out, static_cast<std::uint64_t>(payload.size()));
  out.append(payload);
  appendRaw(out, fnv1a64(payload));
  return out;
}

Status ByteReader::error(const std::string& what) const {
  return dataLossError(source_ + ": " + what + " at payload byte " + std::to_string(pos_));
}

Status ByteReader::truncated(const char* what) const {
  return dataLossError(source_ + ": payload ends inside " + std::string(what) + " at byte " +
                       std::to_string(pos_));
}

}  // namespace semmap::internal
