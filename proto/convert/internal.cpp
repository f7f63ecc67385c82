#include "convert/internal.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "semmap/camera/pinhole_camera.h"

namespace semmap::internal {

std::string sizeText(std::uint64_t w, std::uint64_t h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

Status checkDeclaredSize(std::uint32_t w, std::uint32_t h, std::string_view field) {
  if (w == 0 || h == 0) {
    return invalidArgumentError(str(field) + ": size " + sizeText(w, h) + " is empty");
  }
  const auto max_side = static_cast<std::uint32_t>(PinholeCamera::kMaxImageSidePx);
  if (w > max_side || h > max_side) {
    return invalidArgumentError(str(field) + ": size " + sizeText(w, h) + " exceeds the limit of " +
                                std::to_string(max_side) + " pixels per side");
  }
  return okStatus();
}

std::uint8_t quantise(float p) {
  const float q = std::round(std::clamp(p, 0.0f, 1.0f) * 255.0f);
  return static_cast<std::uint8_t>(q);
}

}  // namespace semmap::internal
