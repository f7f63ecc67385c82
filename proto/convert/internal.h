#pragma once

// Helpers shared by the conversion topics (private to proto/convert/).

#include <cstdint>
#include <string>
#include <string_view>

#include "semmap/core/status.h"

namespace semmap::internal {

inline std::string str(std::string_view s) {
  return std::string(s);
}

std::string sizeText(std::uint64_t w, std::uint64_t h);
/// %g: short and exact enough for error messages.
std::string num(double v);

/// Declared sizes come from the client; bound them before multiplying so a
/// hostile 4e9 x 4e9 cannot overflow or allocate.
Status checkDeclaredSize(std::uint32_t w, std::uint32_t h, std::string_view field);

/// A probability in [0,1] as 0..255 (clamped, rounded).
std::uint8_t quantise(float p);

}  // namespace semmap::internal
