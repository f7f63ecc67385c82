#pragma once

// The object-query options (ObjectQueryOptions) as command-line options,
// shared by `semmap map query|export`, `semmap eval3d --where` and
// `semmap query`, so every entry point asks the same question the same way.

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>

#include "semmap/args/arg_parser.h"
#include "semmap/map/map_query.h"
#include "semmap/map/object_calibration.h"

namespace semmap::cli {

/// One object-query option: its flag, metavar and help, and the
/// ObjectQueryOptions field it sets (float, int or double).
struct ObjectQueryOption {
  const char* name;
  const char* metavar;
  const char* help;
  std::variant<float ObjectQueryOptions::*, int ObjectQueryOptions::*, double ObjectQueryOptions::*>
      field;
};

/// Every object-query option, in the order they are declared and read.
inline constexpr ObjectQueryOption kObjectQueryOptions[] = {
    {"min-belief", "P", "a voxel counts for the class when its belief is at least this",
     &ObjectQueryOptions::min_belief},
    {"min-voxels", "N", "smallest object, in voxels", &ObjectQueryOptions::min_voxels},
    {"min-margin", "D",
     "a voxel counts only when its belief in the class beats the runner-up class by at least this",
     &ObjectQueryOptions::min_margin},
    {"core-belief", "P",
     "objects grow from voxels with at least this belief into weaker touching ones (0 = off)",
     &ObjectQueryOptions::core_belief},
    {"halo", "K", "with --core-belief: steps a core grows into weaker voxels",
     &ObjectQueryOptions::halo_voxels},
    {"min-extent", "M", "drop objects whose largest box side is below this, metres (0 = no bound)",
     &ObjectQueryOptions::min_extent_m},
    {"max-extent", "M", "drop objects whose largest box side is above this, metres (0 = no bound)",
     &ObjectQueryOptions::max_extent_m},
    {"min-thickness", "M",
     "drop objects thinner than this along their thinnest principal axis, metres (0 = off)",
     &ObjectQueryOptions::min_thickness_m},
    {"split-valley", "L",
     "split objects at belief valleys deeper than this, in logit units (0 = off)",
     &ObjectQueryOptions::split_valley},
    {"split-extent", "M",
     "cut objects longer than this along their principal axis in two, recursively, metres "
     "(0 = off)",
     &ObjectQueryOptions::split_extent_m},
};

/// Declares the options of kObjectQueryOptions, each defaulting to the
/// library's default of its field.
inline void addObjectQueryOptions(ArgParser& p) {
  const ObjectQueryOptions defaults;
  for (const ObjectQueryOption& o : kObjectQueryOptions) {
    std::visit(
        [&](auto field) { p.option(o.name, o.metavar, o.help, std::to_string(defaults.*field)); },
        o.field);
  }
}

/// Reads the options of kObjectQueryOptions (the first unparsable one is
/// the error) and validates them.
inline Result<ObjectQueryOptions> readObjectQueryOptions(const ArgParser& p) {
  ObjectQueryOptions options;
  for (const ObjectQueryOption& o : kObjectQueryOptions) {
    const Status read = std::visit(
        [&](auto field) -> Status {
          using Field = std::remove_reference_t<decltype(options.*field)>;
          if constexpr (std::is_same_v<Field, int>) {
            SEMMAP_ASSIGN_OR_RETURN(options.*field, p.getInt(o.name));
          } else {
            SEMMAP_ASSIGN_OR_RETURN(const double value, p.getDouble(o.name));
            options.*field = static_cast<Field>(value);
          }
          return okStatus();
        },
        o.field);
    SEMMAP_RETURN_IF_ERROR(read);
  }
  SEMMAP_RETURN_IF_ERROR(options.validate());
  return options;
}

/// Declares --calibration, --min-confidence and --all (calibrated object
/// confidence, issue 22).
inline void addConfidenceOptions(ArgParser& p, bool beside_model) {
  p.option("calibration", "FILE",
           beside_model
               ? "object calibration (semmap calibrate; default: MODEL.calib when it exists)"
               : "object calibration file (semmap calibrate)");
  p.option("min-confidence", "P",
           "with a calibration: drop objects whose calibrated confidence is below this",
           std::to_string(ConfidenceOptions::kDefaultMinConfidence));
  p.flag("all", "with a calibration: keep every object, still ranked by confidence");
}

inline Result<ConfidenceOptions> readConfidenceOptions(const ArgParser& p) {
  ConfidenceOptions o;
  SEMMAP_ASSIGN_OR_RETURN(o.min_confidence, p.getDouble("min-confidence"));
  o.all = p.flagSet("all");
  SEMMAP_RETURN_IF_ERROR(o.validate());
  return o;
}

/// The calibration to use: --calibration when given (it must load), else
/// MODEL.calib beside `model_path` when that file exists, else none.
inline Result<std::optional<ObjectCalibration>> loadCalibrationOption(
    const ArgParser& p, const std::string& model_path) {
  if (p.has("calibration")) {
    SEMMAP_ASSIGN_OR_RETURN(ObjectCalibration c, ObjectCalibration::load(p.get("calibration")));
    return std::optional<ObjectCalibration>(std::move(c));
  }
  if (!model_path.empty()) {
    const std::string beside = calibrationPathFor(model_path);
    std::error_code ec;
    if (std::filesystem::exists(beside, ec)) {
      SEMMAP_ASSIGN_OR_RETURN(ObjectCalibration c, ObjectCalibration::load(beside));
      return std::optional<ObjectCalibration>(std::move(c));
    }
  }
  return std::optional<ObjectCalibration>();
}

/// The line a query prints when it has no calibration.
inline const char* kNoCalibrationNote =
    "no object calibration: objects are ranked by belief mass, not by confidence, and none is "
    "dropped (semmap calibrate makes one)";

/// "confidence 0.93" or "confidence -" without a calibration.
inline std::string confidenceText(const MapObject& o) {
  if (!o.confidence) return "confidence -";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "confidence %.2f", static_cast<double>(*o.confidence));
  return buf;
}

}  // namespace semmap::cli
