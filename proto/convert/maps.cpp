#include "convert/maps.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace semmap::convert {

Result<MapOptions> mapOptionsFromProto(const v1::MapOptions& in, int num_classes) {
  MapOptions o;
  if (in.has_voxel_size_m()) o.voxel_size_m = in.voxel_size_m();
  if (in.has_max_range_m()) o.max_depth_m = static_cast<float>(in.max_range_m());
  if (in.has_min_range_m()) o.min_depth_m = static_cast<float>(in.min_range_m());
  if (in.has_pixel_stride()) {
    if (in.pixel_stride() == 0 || in.pixel_stride() > 64) {
      return invalidArgumentError("map_options.pixel_stride " + std::to_string(in.pixel_stride()) +
                                  " must be in 1..64");
    }
    o.pixel_stride = static_cast<int>(in.pixel_stride());
  }
  if (in.has_update_rule()) {
    const auto rule = parseUpdateRule(in.update_rule());
    if (!rule) {
      return invalidArgumentError("map_options.update_rule '" + in.update_rule() +
                                  "' (use proper or thesis)");
    }
    o.update_rule = *rule;
  }
  if (in.has_observation_mode()) {
    const auto mode = parseObservationModel(in.observation_mode());
    if (!mode) {
      return invalidArgumentError("map_options.observation_mode '" + in.observation_mode() +
                                  "' (use average or independent)");
    }
    o.observation_model = *mode;
  }
  if (in.has_evidence_cap()) {
    // Clamped only to stay an int; MapOptions::validate below rejects what
    // is out of range.
    o.evidence_cap = static_cast<int>(
        std::min<std::uint32_t>(in.evidence_cap(), std::numeric_limits<int>::max()));
  }
  if (in.has_voxel_prior()) {
    const auto prior = parseVoxelPrior(in.voxel_prior());
    if (!prior) {
      return invalidArgumentError("map_options.voxel_prior '" + in.voxel_prior() +
                                  "' (use labeller or uniform)");
    }
    o.voxel_prior = *prior;
  }
  if (in.has_log_belief_floor()) o.min_log_belief = static_cast<float>(in.log_belief_floor());
  if (in.has_free_space()) o.free_space = in.free_space();
  if (in.has_free_space_mode()) {
    const auto mode = parseFreeSpaceMode(in.free_space_mode());
    if (!mode || *mode == FreeSpaceMode::kOff) {
      return invalidArgumentError("map_options.free_space_mode '" + in.free_space_mode() +
                                  "' (use clear_seen_surface or full_ray_cast; turn free space "
                                  "off with free_space = false)");
    }
    o.free_space_mode = *mode;
  }
  if (in.has_full_ray_pixel_stride()) {
    // Clamped only to stay an int; validate rejects what is out of range.
    o.full_ray_pixel_stride = static_cast<int>(
        std::min<std::uint32_t>(in.full_ray_pixel_stride(), std::numeric_limits<int>::max()));
  }
  const Status s = o.validate(num_classes);
  if (!s.isOk()) return s.withContext("map_options");
  return o;
}

v1::FreeSpaceMode freeSpaceModeToProto(FreeSpaceMode mode) {
  switch (mode) {
    case FreeSpaceMode::kOff:
      return v1::FREE_SPACE_OFF;
    case FreeSpaceMode::kClearSeenSurface:
      return v1::FREE_SPACE_CLEAR_SEEN_SURFACE;
    case FreeSpaceMode::kFullRayCast:
      return v1::FREE_SPACE_FULL_RAY_CAST;
  }
  return v1::FREE_SPACE_OFF;
}

FreeSpaceMode freeSpaceModeFromProto(v1::FreeSpaceMode mode) {
  switch (mode) {
    case v1::FREE_SPACE_CLEAR_SEEN_SURFACE:
      return FreeSpaceMode::kClearSeenSurface;
    case v1::FREE_SPACE_FULL_RAY_CAST:
      return FreeSpaceMode::kFullRayCast;
    default:
      return FreeSpaceMode::kOff;
  }
}

void classTableToProto(const ClassTable& table,
                       google::protobuf::RepeatedPtrField<v1::ClassInfo>* out) {
  out->Clear();
  for (const ClassInfo& c : table.classes()) {
    v1::ClassInfo* info = out->Add();
    info->set_index(c.index);
    info->set_name(c.name);
    info->set_r(c.rgb[0]);
    info->set_g(c.rgb[1]);
    info->set_b(c.rgb[2]);
  }
}

Result<ClassTable> classTableFromProto(
    const google::protobuf::RepeatedPtrField<v1::ClassInfo>& in) {
  std::vector<ClassInfo> classes;
  classes.reserve(static_cast<std::size_t>(in.size()));
  for (const v1::ClassInfo& c : in) {
    if (c.r() > 255 || c.g() > 255 || c.b() > 255 ||
        c.index() >= static_cast<std::uint32_t>(kMaxClasses)) {
      return invalidArgumentError("classes: entry '" + c.name() +
                                  "' has an out-of-range index or colour");
    }
    ClassInfo info;
    info.index = static_cast<ClassId>(c.index());
    info.name = c.name();
    info.rgb = {static_cast<std::uint8_t>(c.r()), static_cast<std::uint8_t>(c.g()),
                static_cast<std::uint8_t>(c.b())};
    classes.push_back(std::move(info));
  }
  return ClassTable::create(std::move(classes));
}

}  // namespace semmap::convert
