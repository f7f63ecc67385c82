#include "convert/maps.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "convert/geometry.h"

namespace semmap::convert {
namespace {

/// "map_options.X_value N" for an enum value this build does not know.
Status unknownEnum(const char* field, int value) {
  return invalidArgumentError(std::string("map_options.") + field + " " + std::to_string(value) +
                              " is not a known value");
}

/// Both the string field and its enum were set and name different values.
Status disagree(const char* name, const std::string& text, const char* value_field,
                std::string_view value) {
  return invalidArgumentError(std::string("map_options.") + name + " '" + text + "' and " +
                              value_field + " (" + std::string(value) + ") disagree");
}

/// The *_value enum fields (v1 since issue 21) over the deprecated strings,
/// which `o` already holds when they were set.
Status applyEnumOptions(const v1::MapOptions& in, MapOptions& o) {
  if (in.has_update_rule_value() && in.update_rule_value() != v1::UPDATE_RULE_UNSPECIFIED) {
    UpdateRule rule = UpdateRule::kProper;
    switch (in.update_rule_value()) {
      case v1::UPDATE_RULE_PROPER:
        rule = UpdateRule::kProper;
        break;
      case v1::UPDATE_RULE_THESIS:
        rule = UpdateRule::kThesis;
        break;
      default:
        return unknownEnum("update_rule_value", in.update_rule_value());
    }
    if (in.has_update_rule() && o.update_rule != rule)
      return disagree("update_rule", in.update_rule(), "update_rule_value", toString(rule));
    o.update_rule = rule;
  }
  if (in.has_observation_mode_value() &&
      in.observation_mode_value() != v1::OBSERVATION_MODE_UNSPECIFIED) {
    ObservationMode mode = ObservationMode::kPerFrameAverage;
    switch (in.observation_mode_value()) {
      case v1::OBSERVATION_MODE_AVERAGE:
        mode = ObservationMode::kPerFrameAverage;
        break;
      case v1::OBSERVATION_MODE_INDEPENDENT:
        mode = ObservationMode::kIndependent;
        break;
      default:
        return unknownEnum("observation_mode_value", in.observation_mode_value());
    }
    if (in.has_observation_mode() && o.observation_mode != mode) {
      return disagree("observation_mode", in.observation_mode(), "observation_mode_value",
                      toString(mode));
    }
    o.observation_mode = mode;
  }
  if (in.has_voxel_prior_value() && in.voxel_prior_value() != v1::VOXEL_PRIOR_UNSPECIFIED) {
    VoxelPrior prior = VoxelPrior::kLabeller;
    switch (in.voxel_prior_value()) {
      case v1::VOXEL_PRIOR_LABELLER:
        prior = VoxelPrior::kLabeller;
        break;
      case v1::VOXEL_PRIOR_UNIFORM:
        prior = VoxelPrior::kUniform;
        break;
      default:
        return unknownEnum("voxel_prior_value", in.voxel_prior_value());
    }
    if (in.has_voxel_prior() && o.voxel_prior != prior)
      return disagree("voxel_prior", in.voxel_prior(), "voxel_prior_value", toString(prior));
    o.voxel_prior = prior;
  }
  if (in.has_free_space_mode_value()) {
    const v1::FreeSpaceMode value = in.free_space_mode_value();
    if (!v1::FreeSpaceMode_IsValid(value))
      return unknownEnum("free_space_mode_value", static_cast<int>(value));
    const FreeSpaceMode mode = freeSpaceModeFromProto(value);
    // What the old fields say, where they say it: the string names a mode,
    // the bool alone only on or off.
    const bool on = mode != FreeSpaceMode::kOff;
    const bool string_disagrees = in.has_free_space_mode() && (!on || o.free_space_mode != mode);
    const bool bool_disagrees = in.has_free_space() && in.free_space() != on;
    if (string_disagrees || bool_disagrees) {
      const std::string stated =
          in.has_free_space_mode()
              ? "free_space_mode '" + in.free_space_mode() + "'"
              : std::string("free_space ") + (in.free_space() ? "true" : "false");
      return invalidArgumentError("map_options." + stated + " and free_space_mode_value (" +
                                  std::string(toString(mode)) + ") disagree");
    }
    o.free_space = mode != FreeSpaceMode::kOff;
    if (mode != FreeSpaceMode::kOff) o.free_space_mode = mode;
  }
  return okStatus();
}

}  // namespace

Result<MapOptions> mapOptionsFromProto(const v1::MapOptions& in, int num_classes) {
  MapOptions o;
  if (in.has_voxel_size_m()) o.voxel_size_m = in.voxel_size_m();
  if (in.has_max_range_m()) o.max_range_m = static_cast<float>(in.max_range_m());
  if (in.has_min_range_m()) o.min_range_m = static_cast<float>(in.min_range_m());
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
    const auto mode = parseObservationMode(in.observation_mode());
    if (!mode) {
      return invalidArgumentError("map_options.observation_mode '" + in.observation_mode() +
                                  "' (use average or independent)");
    }
    o.observation_mode = *mode;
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
  if (in.has_log_belief_floor()) o.log_belief_floor = static_cast<float>(in.log_belief_floor());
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
  SEMMAP_RETURN_IF_ERROR(applyEnumOptions(in, o));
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

Result<FloorOptions> floorFromProto(const v1::FloorSpec& floor, std::string_view field) {
  FloorOptions out;
  const std::string name(field);
  if (floor.has_up_w()) {
    SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d up,
                            finiteVecFromProto(floor.up_w(), name + ".up_w"));
    out.up_W = up;
  }
  if (floor.has_floor_height_m()) out.floor_height_m = floor.floor_height_m();
  SEMMAP_RETURN_IF_ERROR(out.validate().withContext(name));
  return out;
}

void floorToProto(const FloorOptions& floor, v1::FloorSpec* out) {
  if (floor.up_W.has_value()) vecToProto(*floor.up_W, out->mutable_up_w());
  if (floor.floor_height_m.has_value()) out->set_floor_height_m(*floor.floor_height_m);
}

}  // namespace semmap::convert
