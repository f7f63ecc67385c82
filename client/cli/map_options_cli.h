#pragma once

// The map options as command-line flags, one per field of the wire's
// v1::MapOptions and named after it (issue 21: `--log-belief-floor` for
// map_options.log_belief_floor, and so on), shared by `semmap stream`,
// `semmap sessions --create` and `semmap map fuse` so the three take the
// same flags. Older spellings stay aliases. A flag not given leaves its
// field unset: the map's default (MapOptions) applies.

#include <cstdint>
#include <string>

#include "convert/maps.h"
#include "semmap/args/arg_parser.h"
#include "semmap/core/result.h"
#include "semmap/map/map_options.h"
#include "semmap/v1/mapping_service.pb.h"

namespace semmap::cli {

inline std::string mapDefault(const std::string& value) {
  return " (default: " + value + ")";
}

inline void addMapOptionFlags(ArgParser& p) {
  const MapOptions d;
  p.option("voxel-size-m", "M",
           "voxel edge length in metres, 0.005..0.5" + mapDefault(std::to_string(d.voxel_size_m)))
      .alias("voxel-size", "voxel-size-m");
  p.option("min-range-m", "M",
           "pixels nearer than this are not fused" + mapDefault(std::to_string(d.min_range_m)));
  p.option("max-range-m", "M",
           "pixels deeper than this are not fused" + mapDefault(std::to_string(d.max_range_m)))
      .alias("max-range", "max-range-m");
  p.option("pixel-stride", "N", "fuse every N-th pixel in x and y, 1..64" + mapDefault("1"));
  p.option("update-rule", "RULE",
           "proper (each observation minus the forest prior) or thesis (literal eq. 4.42)" +
               mapDefault(std::string(toString(d.update_rule))));
  p.option("observation-mode", "MODE",
           "average (one averaged observation per voxel per frame) or independent (every pixel "
           "counts)" +
               mapDefault(std::string(toString(d.observation_mode))))
      .alias("observation", "observation-mode")
      .alias("observation-model", "observation-mode");
  p.option("log-belief-floor", "NATS",
           "clamping floor of a voxel's normalised log belief, in [-30, -0.01]" +
               mapDefault(std::to_string(d.log_belief_floor)));
  p.option("evidence-cap", "K",
           "a voxel's class evidence counts as at most K observations, 0 = no cap" +
               mapDefault(std::to_string(d.evidence_cap)));
  p.option("voxel-prior", "P",
           "where a voxel's prior starts: labeller or uniform" +
               mapDefault(std::string(toString(d.voxel_prior))));
  p.flag("free-space", "carve free space along the rays (mode: --free-space-mode)");
  p.option("free-space-mode", "MODE",
           "clear_seen_surface (only voxels seen as surface are freed) or full_ray_cast (free "
           "voxels along every ray, so `semmap occupancy` tells free from unknown); implies "
           "--free-space" +
               mapDefault("clear_seen_surface"));
  p.option("full-ray-pixel-stride", "N",
           "full_ray_cast: rays to the voxels of every N-th pixel in x and y, 1..64" +
               mapDefault(std::to_string(d.full_ray_pixel_stride)));
}

/// The flags given, as a v1::MapOptions with only those fields set. Values
/// are checked where the map is made (convert::mapOptionsFromProto and
/// MapOptions::validate), so the CLI and the server say the same thing.
inline Result<v1::MapOptions> mapOptionsFromArgs(const ArgParser& p) {
  v1::MapOptions m;
  auto number = [&](const char* name) { return p.getDouble(name); };
  auto count = [&](const char* name) -> Result<std::uint32_t> {
    SEMMAP_ASSIGN_OR_RETURN(const int v, p.getInt(name));
    if (v < 0)
      return invalidArgumentError(std::string("--") + name + ": " + p.get(name) + " is negative");
    return static_cast<std::uint32_t>(v);
  };
  if (p.has("voxel-size-m")) {
    SEMMAP_ASSIGN_OR_RETURN(const double v, number("voxel-size-m"));
    m.set_voxel_size_m(v);
  }
  if (p.has("min-range-m")) {
    SEMMAP_ASSIGN_OR_RETURN(const double v, number("min-range-m"));
    m.set_min_range_m(v);
  }
  if (p.has("max-range-m")) {
    SEMMAP_ASSIGN_OR_RETURN(const double v, number("max-range-m"));
    m.set_max_range_m(v);
  }
  if (p.has("pixel-stride")) {
    SEMMAP_ASSIGN_OR_RETURN(const std::uint32_t v, count("pixel-stride"));
    m.set_pixel_stride(v);
  }
  // Enumerations travel as the proto's enums; a name this build does not
  // know goes as the (deprecated) string so the server says what is wrong.
  if (p.has("update-rule")) {
    if (const auto rule = parseUpdateRule(p.get("update-rule"))) {
      m.set_update_rule_value(*rule == UpdateRule::kThesis ? v1::UPDATE_RULE_THESIS
                                                           : v1::UPDATE_RULE_PROPER);
    } else {
      m.set_update_rule(p.get("update-rule"));
    }
  }
  if (p.has("observation-mode")) {
    if (const auto mode = parseObservationMode(p.get("observation-mode"))) {
      m.set_observation_mode_value(mode == ObservationMode::kIndependent
                                       ? v1::OBSERVATION_MODE_INDEPENDENT
                                       : v1::OBSERVATION_MODE_AVERAGE);
    } else {
      m.set_observation_mode(p.get("observation-mode"));
    }
  }
  if (p.has("log-belief-floor")) {
    SEMMAP_ASSIGN_OR_RETURN(const double v, number("log-belief-floor"));
    m.set_log_belief_floor(v);
  }
  if (p.has("evidence-cap")) {
    SEMMAP_ASSIGN_OR_RETURN(const std::uint32_t v, count("evidence-cap"));
    m.set_evidence_cap(v);
  }
  if (p.has("voxel-prior")) {
    if (const auto prior = parseVoxelPrior(p.get("voxel-prior"))) {
      m.set_voxel_prior_value(prior == VoxelPrior::kUniform ? v1::VOXEL_PRIOR_UNIFORM
                                                            : v1::VOXEL_PRIOR_LABELLER);
    } else {
      m.set_voxel_prior(p.get("voxel-prior"));
    }
  }
  if (p.flagSet("free-space")) m.set_free_space(true);
  if (p.has("free-space-mode")) {
    m.set_free_space(true);
    const auto mode = parseFreeSpaceMode(p.get("free-space-mode"));
    if (mode && *mode != FreeSpaceMode::kOff) {
      m.set_free_space_mode_value(convert::freeSpaceModeToProto(*mode));
    } else {
      m.set_free_space_mode(p.get("free-space-mode"));
    }
  }
  if (p.has("full-ray-pixel-stride")) {
    SEMMAP_ASSIGN_OR_RETURN(const std::uint32_t v, count("full-ray-pixel-stride"));
    m.set_full_ray_pixel_stride(v);
  }
  return m;
}

}  // namespace semmap::cli
