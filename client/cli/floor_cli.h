#pragma once

// --up and --floor-height: the world's up axis and floor height for forests
// with the height feature family (issue 23), shared by train, eval, label,
// map and eval3d.

#include <string>
#include <vector>

#include "semmap/args/arg_parser.h"
#include "semmap/core/strings.h"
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
    const std::vector<std::string> parts = split(text, ',');
    if (parts.size() != 3) return invalidArgumentError("--up: expected X,Y,Z, got '" + text + "'");
    double v[3];
    for (int k = 0; k < 3; ++k) {
      SEMMAP_ASSIGN_OR_RETURN(v[k], parseDouble(trim(parts[static_cast<std::size_t>(k)]), "--up"));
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
