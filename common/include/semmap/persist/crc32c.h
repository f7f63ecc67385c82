#pragma once

#include <cstdint>
#include <string_view>

namespace semmap::persist {

/// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78, as iSCSI, ext4
/// and LevelDB use): catches every burst error up to 32 bits and all odd
/// numbers of flipped bits. `crc` continues an earlier value (0 to start).
/// Table driven, about 1 GB/s: a 256 KB journal record costs ~0.3 ms.
std::uint32_t crc32c(std::string_view bytes, std::uint32_t crc = 0);

}  // namespace semmap::persist
