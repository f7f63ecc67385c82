#pragma once

// The object-query options (ObjectQueryOptions) as command-line options,
// shared by `semmap map query|export`, `semmap eval3d --where` and
// `semmap query`, so every entry point asks the same question the same way.

#include <string>

#include "semmap/args/arg_parser.h"
#include "semmap/map/map_query.h"

namespace semmap::cli {

/// Declares --min-belief, --min-voxels, --min-margin, --core-belief,
/// --halo, --min-extent, --max-extent and --min-thickness with the library's defaults.
inline void addObjectQueryOptions(ArgParser& p) {
  p.option("min-belief", "P", "a voxel counts for the class when its belief is at least this",
           std::to_string(ObjectQueryOptions::kDefaultMinBelief));
  p.option("min-voxels", "N", "smallest object, in voxels",
           std::to_string(ObjectQueryOptions::kDefaultMinVoxels));
  p.option(
      "min-margin", "D",
      "a voxel counts only when its belief in the class beats the runner-up class by at least this",
      std::to_string(ObjectQueryOptions::kDefaultMinMargin));
  p.option("core-belief", "P",
           "objects grow from voxels with at least this belief into weaker touching ones (0 = off)",
           std::to_string(ObjectQueryOptions::kDefaultCoreBelief));
  p.option("halo", "K", "with --core-belief: steps a core grows into weaker voxels",
           std::to_string(ObjectQueryOptions::kDefaultHaloVoxels));
  p.option("min-extent", "M",
           "drop objects whose largest box side is below this, metres (0 = no bound)",
           std::to_string(ObjectQueryOptions::kDefaultMinExtentM));
  p.option("max-extent", "M",
           "drop objects whose largest box side is above this, metres (0 = no bound)",
           std::to_string(ObjectQueryOptions::kDefaultMaxExtentM));
  p.option("min-thickness", "M",
           "drop objects thinner than this along their thinnest principal axis, metres (0 = off)",
           std::to_string(ObjectQueryOptions::kDefaultMinThicknessM));
}

inline Result<ObjectQueryOptions> readObjectQueryOptions(const ArgParser& p) {
  ObjectQueryOptions o;
  SEMMAP_ASSIGN_OR_RETURN(const double belief, p.getDouble("min-belief"));
  o.min_belief = static_cast<float>(belief);
  SEMMAP_ASSIGN_OR_RETURN(o.min_voxels, p.getInt("min-voxels"));
  SEMMAP_ASSIGN_OR_RETURN(const double margin, p.getDouble("min-margin"));
  o.min_margin = static_cast<float>(margin);
  SEMMAP_ASSIGN_OR_RETURN(const double core, p.getDouble("core-belief"));
  o.core_belief = static_cast<float>(core);
  SEMMAP_ASSIGN_OR_RETURN(o.halo_voxels, p.getInt("halo"));
  SEMMAP_ASSIGN_OR_RETURN(o.min_extent_m, p.getDouble("min-extent"));
  SEMMAP_ASSIGN_OR_RETURN(o.max_extent_m, p.getDouble("max-extent"));
  SEMMAP_ASSIGN_OR_RETURN(o.min_thickness_m, p.getDouble("min-thickness"));
  SEMMAP_RETURN_IF_ERROR(o.validate());
  return o;
}

}  // namespace semmap::cli
