#pragma once

// A minimal writer of NumPy .npz archives: an uncompressed ("stored") ZIP
// (PKWARE APPNOTE 6.3, no ZIP64) of .npy 1.0 arrays (NEP 1), little-endian
// and C order. Enough for numpy.load and every ZIP reader; nothing here
// reads archives. Internal to the map library (map_export.cpp).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/result.h"

namespace semmap::npz {

/// One array: its .npy descr ("<f4", "<u2", "|u1", "<f8", "<U12"), shape
/// (empty = a 0-d scalar) and raw little-endian C-order bytes.
struct Array {
  std::string name;  ///< entry "<name>.npy"; numpy.load's key
  std::string descr;
  std::vector<std::uint64_t> shape;
  std::string data;
};

/// The .npy 1.0 bytes of one array (header padded to 64 bytes).
std::string npyBytes(const Array& array);
/// The ZIP-32 archive of the arrays in order; kResourceExhausted past the
/// format's 4 GiB limits (or 65535 entries).
Result<std::string> npzBytes(const std::vector<Array>& arrays);
/// IEEE 802.3 CRC-32 (the ZIP checksum; not crc32c).
std::uint32_t crc32(std::string_view bytes);
/// UTF-8 text as code points (NumPy's "<U" arrays hold UTF-32); invalid
/// bytes become U+FFFD.
std::u32string decodeUtf8(std::string_view text);

}  // namespace semmap::npz
