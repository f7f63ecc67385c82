#include "semmap/map/map_options.h"

#include <cmath>
#include <string>

namespace semmap {

std::string_view toString(UpdateRule rule) {
  switch (rule) {
    case UpdateRule::kProper:
      return "proper";
    case UpdateRule::kThesis:
      return "thesis";
  }
  return "unknown";
}

std::optional<UpdateRule> parseUpdateRule(std::string_view text) {
  if (text == "proper") return UpdateRule::kProper;
  if (text == "thesis") return UpdateRule::kThesis;
  return std::nullopt;
}

std::string_view toString(ObservationMode mode) {
  switch (mode) {
    case ObservationMode::kIndependent:
      return "independent";
    case ObservationMode::kPerFrameAverage:
      return "average";
  }
  return "unknown";
}

std::optional<ObservationMode> parseObservationMode(std::string_view text) {
  if (text == "independent") return ObservationMode::kIndependent;
  if (text == "average") return ObservationMode::kPerFrameAverage;
  return std::nullopt;
}

std::string_view toString(VoxelPrior prior) {
  switch (prior) {
    case VoxelPrior::kUniform:
      return "uniform";
    case VoxelPrior::kLabeller:
      return "labeller";
  }
  return "unknown";
}

std::optional<VoxelPrior> parseVoxelPrior(std::string_view text) {
  if (text == "uniform") return VoxelPrior::kUniform;
  if (text == "labeller") return VoxelPrior::kLabeller;
  return std::nullopt;
}

std::string_view toString(FreeSpaceMode mode) {
  switch (mode) {
    case FreeSpaceMode::kOff:
      return "off";
    case FreeSpaceMode::kClearSeenSurface:
      return "clear_seen_surface";
    case FreeSpaceMode::kFullRayCast:
      return "full_ray_cast";
  }
  return "unknown";
}

std::optional<FreeSpaceMode> parseFreeSpaceMode(std::string_view text) {
  if (text == "off") return FreeSpaceMode::kOff;
  if (text == "clear_seen_surface") return FreeSpaceMode::kClearSeenSurface;
  if (text == "full_ray_cast") return FreeSpaceMode::kFullRayCast;
  return std::nullopt;
}

namespace {

std::string num(double v) {
  std::string s = std::to_string(v);
  return s;
}

Status outside(const char* field, double value, const char* range) {
  return invalidArgumentError(std::string("map option ") + field + " = " + num(value) +
                              " is not in " + range);
}

bool finite(double v) {
  return std::isfinite(v);
}

}  // namespace

Status MapOptions::validate(int num_classes) const {
  if (!finite(voxel_size_m) || voxel_size_m < kMinVoxelSizeM || voxel_size_m > kMaxVoxelSizeM) {
    return outside("voxel_size_m", voxel_size_m, "[0.005, 0.5]");
  }
  if (!finite(min_range_m) || min_range_m < 0.0f || min_range_m > 100.0f) {
    return outside("min_range_m", min_range_m, "[0, 100]");
  }
  if (!finite(max_range_m) || max_range_m <= min_range_m || max_range_m > 100.0f) {
    return invalidArgumentError("map option max_range_m = " + num(max_range_m) +
                                " must be finite, > min_range_m (" + num(min_range_m) +
                                ") and <= 100");
  }
  if (pixel_stride < 1 || pixel_stride > 64) {
    return outside("pixel_stride", pixel_stride, "1..64");
  }
  if (update_rule != UpdateRule::kProper && update_rule != UpdateRule::kThesis) {
    return invalidArgumentError("map option update_rule has an unknown value");
  }
  if (observation_mode != ObservationMode::kIndependent &&
      observation_mode != ObservationMode::kPerFrameAverage) {
    return invalidArgumentError("map option observation_mode has an unknown value");
  }
  if (voxel_prior != VoxelPrior::kUniform && voxel_prior != VoxelPrior::kLabeller) {
    return invalidArgumentError("map option voxel_prior has an unknown value");
  }
  if (evidence_cap < 0 || evidence_cap > kMaxEvidenceCap) {
    return outside("evidence_cap", evidence_cap, "0..65535");
  }
  if (!finite(log_belief_floor) || log_belief_floor < -30.0f || log_belief_floor > -0.01f) {
    return outside("log_belief_floor", log_belief_floor, "[-30, -0.01]");
  }
  if (!finite(min_observation_probability) || min_observation_probability <= 0.0f ||
      min_observation_probability > 0.1f) {
    return outside("min_observation_probability", min_observation_probability, "(0, 0.1]");
  }
  if (!map_prior.empty()) {
    if (num_classes > 0 && map_prior.size() != static_cast<std::size_t>(num_classes)) {
      return invalidArgumentError("map option map_prior has " + std::to_string(map_prior.size()) +
                                  " entries for " + std::to_string(num_classes) + " classes");
    }
    for (std::size_t c = 0; c < map_prior.size(); ++c) {
      if (!finite(map_prior[c]) || map_prior[c] <= 0.0f) {
        return invalidArgumentError("map option map_prior[" + std::to_string(c) +
                                    "] = " + num(map_prior[c]) + " is not a positive finite value");
      }
    }
  }
  if (!finite(prob_hit) || prob_hit <= 0.5f || prob_hit >= 1.0f) {
    return outside("prob_hit", prob_hit, "(0.5, 1)");
  }
  if (!finite(prob_miss) || prob_miss <= 0.0f || prob_miss >= 0.5f) {
    return outside("prob_miss", prob_miss, "(0, 0.5)");
  }
  if (!finite(clamp_min) || clamp_min <= 0.0f || clamp_min >= 0.5f) {
    return outside("clamp_min", clamp_min, "(0, 0.5)");
  }
  if (!finite(clamp_max) || clamp_max <= 0.5f || clamp_max >= 1.0f) {
    return outside("clamp_max", clamp_max, "(0.5, 1)");
  }
  if (!finite(occupancy_threshold) || occupancy_threshold <= clamp_min ||
      occupancy_threshold >= clamp_max) {
    return invalidArgumentError("map option occupancy_threshold = " + num(occupancy_threshold) +
                                " must lie strictly between clamp_min (" + num(clamp_min) +
                                ") and clamp_max (" + num(clamp_max) + ")");
  }
  if (free_space_pixel_stride < 1 || free_space_pixel_stride > 64) {
    return outside("free_space_pixel_stride", free_space_pixel_stride, "1..64");
  }
  if (free_space_level < 0 || free_space_level > 4) {
    return outside("free_space_level", free_space_level, "0..4");
  }
  if (!finite(free_space_margin_m) || free_space_margin_m < 0.0f || free_space_margin_m > 1.0f) {
    return outside("free_space_margin_m", free_space_margin_m, "[0, 1]");
  }
  if (free_space_mode != FreeSpaceMode::kClearSeenSurface &&
      free_space_mode != FreeSpaceMode::kFullRayCast) {
    return invalidArgumentError(
        "map option free_space_mode must be clear_seen_surface or full_ray_cast (turn free "
        "space off with free_space = false)");
  }
  if (full_ray_pixel_stride < 1 || full_ray_pixel_stride > 64) {
    return outside("full_ray_pixel_stride", full_ray_pixel_stride, "1..64");
  }
  if (num_threads < 0 || num_threads > 256) {
    return outside("num_threads", num_threads, "0..256");
  }
  return okStatus();
}

}  // namespace semmap
