#pragma once

// --up and --floor-height: the world's up axis and floor height for forests
// with the height feature family (issue 23), shared by train, eval, label,
// map and eval3d.

#include <cstdlib>
#include <string>

#include "semmap/args/arg_parser.h"
#include "semmap/forest/feature_image.h"

namespace semmap::cli {

/// Declares --up and --floor-height: the world's up axis and floor height
/// for the height feature family (estimated per frame when not given).
inline void addFloorOptions(ArgParser& p) {
  p.option("up", "X,Y,Z",
           "world up axis for the height family (default: estimated per frame from the "
           "dominant plane)");
  p.option("floor-height", "M",
           "floor height along --up, metres (default: estimated per frame from the dominant "
           "plane)");
}

inline Result<FloorOptions> readFloorOptions(const ArgParser& p) {
  FloorOptions floor;
  if (p.has("up")) {
    const std::string text = p.get("up");
    double v[3] = {0, 0, 0};
    std::size_t start = 0;
    for (int k = 0; k < 3; ++k) {
      const std::size_t end = text.find(',', start);
      if ((k < 2) != (end != std::string::npos))
        return invalidArgumentError("--up: expected X,Y,Z, got '" + text + "'");
      const std::string item = text.substr(start, end == std::string::npos ? end : end - start);
      char* stop = nullptr;
      v[k] = std::strtod(item.c_str(), &stop);
      if (item.empty() || stop == nullptr || *stop != '\0')
        return invalidArgumentError("--up: '" + item + "' is not a number");
      start = end + 1;
    }
    floor.up_W = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (p.has("floor-height")) {
    SEMMAP_ASSIGN_OR_RETURN(const double h, p.getDouble("floor-height"));
    floor.floor_height_m = h;
  }
  SEMMAP_RETURN_IF_ERROR(floor.validate().withContext("--up/--floor-height"));
  return floor;
}

}  // namespace semmap::cli
