#pragma once

// What `semmap annotate` (batch) and `semmap-annotate-gui` (the window)
// share: the options, opening the sequence, the class table and the
// operation file.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semmap/annotate/annotator.h"
#include "semmap/annotate/operation_script.h"
#include "semmap/args/arg_parser.h"
#include "semmap/datasets/frame_source.h"

namespace semmap::cli {

inline void addAnnotateOptions(ArgParser& p) {
  p.option("data", "DIR", "posed sequence (TUM or frame-NNNNNN layout)");
  p.option("frames", "SEL", "frames to annotate (ranges a:b, indices; default all)");
  p.option("labels", "DIR",
           "ground-truth labels for --eval (frame-NNNNNN: default <data>-labels if present)");
  p.option("ops", "FILE", "operation file (JSON, docs/annotation.md)");
  p.option("classes", "FILE",
           "class table (classes.txt); default: the operation file's, else the dataset's");
  p.option("propagation", "MODE",
           "how operations reach the other frames: seeds (eq. 4.11), map, or seeds+map; default "
           "the operation file's, else seeds");
  p.option("color-offset", "DX,DY",
           "read the colour of depth pixel (u,v) at (u+DX, v+DY); default the operation file's, "
           "else 0,0");
  p.option("map-voxel", "M", "voxel edge of the label map (map propagation)",
           std::to_string(annotate::AnnotatorOptions::kDefaultMapVoxelSizeM));
}

struct AnnotateSetup {
  std::unique_ptr<FrameSource> source;
  ClassTable classes;
  annotate::AnnotatorOptions options;
  annotate::OperationScript script;
};

inline Result<Eigen::Vector2i> parseOffset(const std::string& text) {
  const auto parts = split(text, ',');
  if (parts.size() != 2)
    return invalidArgumentError("--color-offset: expected DX,DY, got '" + text + "'");
  SEMMAP_ASSIGN_OR_RETURN(const long long dx, parseInt(trim(parts[0]), "--color-offset DX"));
  SEMMAP_ASSIGN_OR_RETURN(const long long dy, parseInt(trim(parts[1]), "--color-offset DY"));
  return Eigen::Vector2i(static_cast<int>(dx), static_cast<int>(dy));
}

/// Opens --data, reads --ops (when given or `ops_required`) and settles the
/// class table and the annotator options: command line over file over
/// defaults.
inline Result<AnnotateSetup> openAnnotateSetup(const ArgParser& p, bool ops_required) {
  AnnotateSetup s;
  if (!p.has("data")) return invalidArgumentError("--data: a posed sequence is required");
  DatasetOptions dopt;
  if (p.has("frames")) {
    SEMMAP_ASSIGN_OR_RETURN(dopt.frames, FrameSelection::parse(p.get("frames")));
  }
  dopt.labels_dir = p.get("labels");
  SEMMAP_ASSIGN_OR_RETURN(s.source, openDataset(p.get("data"), dopt));
  std::optional<ClassTable> classes;
  if (p.has("classes")) {
    SEMMAP_ASSIGN_OR_RETURN(classes, ClassTable::readFile(p.get("classes")));
  }
  const FrameSource* source = s.source.get();
  std::map<std::string, std::size_t> names;
  for (std::size_t i = 0; i < source->size(); ++i) names.emplace(source->frameName(i), i);
  auto resolver = [names](const std::string& name) -> std::optional<std::size_t> {
    const auto it = names.find(name);
    return it == names.end() ? std::nullopt : std::optional<std::size_t>(it->second);
  };
  if (p.has("ops")) {
    const ClassTable* fallback =
        classes ? &*classes : (source->classTable() ? &*source->classTable() : nullptr);
    SEMMAP_ASSIGN_OR_RETURN(s.script,
                            annotate::readOperationScript(p.get("ops"), fallback, resolver));
  } else if (ops_required) {
    return invalidArgumentError("--ops: an operation file is required");
  }
  if (classes) {
    s.classes = *classes;
  } else if (s.script.classes) {
    s.classes = *s.script.classes;
  } else if (source->classTable()) {
    s.classes = *source->classTable();
  } else {
    return invalidArgumentError(
        "no class table: give --classes, \"classes\" in the operation file, or a labelled dataset");
  }
  if (s.script.propagation) s.options.propagation = *s.script.propagation;
  if (p.has("propagation")) {
    const auto mode = annotate::parsePropagation(p.get("propagation"));
    if (!mode)
      return invalidArgumentError("--propagation: '" + p.get("propagation") +
                                  "' is not seeds, map or seeds+map");
    s.options.propagation = *mode;
  }
  if (s.script.color_offset_px) s.options.color_offset_px = *s.script.color_offset_px;
  if (p.has("color-offset")) {
    SEMMAP_ASSIGN_OR_RETURN(s.options.color_offset_px, parseOffset(p.get("color-offset")));
  }
  if (s.script.unset_is_background) s.options.unset_is_background = *s.script.unset_is_background;
  SEMMAP_ASSIGN_OR_RETURN(s.options.map_voxel_size_m, p.getDouble("map-voxel"));
  SEMMAP_RETURN_IF_ERROR(s.options.validate());
  return s;
}

}  // namespace semmap::cli
