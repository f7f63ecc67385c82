#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/annotate/annotator.h"
#include "semmap/annotate/tools.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"

namespace semmap::annotate {

/// An operation file (JSON, docs/annotation.md):
///
///   {"version": 1,
///    "classes": [{"index": 0, "name": "background", "color": [0, 0, 0]}, ...],  (optional)
///    "propagation": "seeds" | "map" | "seeds+map",                            (optional)
///    "color_offset_px": [dx, dy],                                             (optional)
///    "unset": "background" | "unlabelled",                                    (optional)
///    "operations": [
///      {"image": 12, "tool": "rectangle", "from": [u, v], "to": [u, v]},
///      {"image": 12, "tool": "extract_plane", "seed": [u, v],
///       "distance_m": 0.02, "angle_deg": 15, "block_px": 25},
///      {"image": 12, "tool": "depth_grow", "target": "foreground", "seed": [u, v],
///       "low_m": 0.05, "high_m": 0.05, "step_m": 0.01},
///      {"image": 12, "tool": "color_grow", "target": "background", "seed": [u, v],
///       "low": [20, 20, 20], "high": [20, 20, 20]},
///      {"image": 12, "tool": "assign_class", "class": "mug"},
///      {"image": 12, "tool": "pixel", "target": "background", "seed": [u, v], "radius_px": 2}]}
///
/// "image" is the frame's index in the sequence; "frame" (its name, e.g.
/// "frame-000012") may stand instead. "class" is a name or an index.
/// Unknown fields are errors (a misspelt threshold would otherwise silently
/// fall back to its default).
struct OperationScript {
  std::optional<ClassTable> classes;  ///< the file's own table, when it has one
  std::optional<Propagation> propagation;
  std::optional<Eigen::Vector2i> color_offset_px;
  /// "unset": "background" | "unlabelled" (AnnotatorOptions::unset_is_background).
  std::optional<bool> unset_is_background;
  std::vector<Operation> operations;
};

/// Resolves a frame name to its index (for "frame"); nullopt when unknown.
using FrameNameResolver = std::function<std::optional<std::size_t>(const std::string&)>;

/// Parses an operation file. Classes are resolved in the file's own table,
/// else in `fallback_classes` (the dataset's); kInvalidArgument naming
/// `source`, the operation and the field for malformed JSON, wrong types,
/// unknown fields or tools, missing required fields, unknown classes or
/// frame names, and parameters out of range.
Result<OperationScript> parseOperationScript(std::string_view json, std::string_view source,
                                             const ClassTable* fallback_classes,
                                             const FrameNameResolver& frames = {});
Result<OperationScript> readOperationScript(const std::string& path,
                                            const ClassTable* fallback_classes,
                                            const FrameNameResolver& frames = {});

/// The inverse: every field of every operation written out (so a replay
/// does not depend on defaults changing), classes by name.
std::string operationScriptToJson(const OperationScript& script, const ClassTable& classes);

}  // namespace semmap::annotate
