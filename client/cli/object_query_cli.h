#pragma once

// The object-query options (ObjectQueryOptions) as command-line options,
// shared by `semmap map query|export`, `semmap eval3d --where` and
// `semmap query`, so every entry point asks the same question the same way.

#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "semmap/args/arg_parser.h"
#include "semmap/map/map_query.h"
#include "semmap/map/object_calibration.h"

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
  p.option("split-valley", "L",
           "split objects at belief valleys deeper than this, in logit units (0 = off)",
           std::to_string(ObjectQueryOptions::kDefaultSplitValley));
  p.option("split-extent", "M",
           "cut objects longer than this along their principal axis in two, recursively, metres "
           "(0 = off)",
           std::to_string(ObjectQueryOptions::kDefaultSplitExtentM));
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
  SEMMAP_ASSIGN_OR_RETURN(const double valley, p.getDouble("split-valley"));
  o.split_valley = static_cast<float>(valley);
  SEMMAP_ASSIGN_OR_RETURN(o.split_extent_m, p.getDouble("split-extent"));
  SEMMAP_RETURN_IF_ERROR(o.validate());
  return o;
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
