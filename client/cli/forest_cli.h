#pragma once

// Helpers shared by `semmap train`, `label` and `eval`: opening datasets
// from the common options and reading training options; --up and
// --floor-height (the world's up axis and floor height for the height
// feature family, issue 23), which train, eval, label, map, eval3d and the
// session-creating remote commands share.

#include <memory>
#include <string>
#include <vector>

#include "semmap/args/arg_parser.h"
#include "semmap/core/strings.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/datasets/frames_reader.h"
#include "semmap/forest/feature_image.h"
#include "semmap/forest/forest_trainer.h"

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

/// Declares --data (repeatable), --frames, --scheme, --labels.
inline void addDatasetOptions(ArgParser& p) {
  p.option("data", "DIR",
           "dataset folder (TUM, frame-NNNNNN or OSD layout; repeatable; a 3DMatch scene root "
           "with seq-NN/ folders is every sequence in it)");
  p.option("frames", "SEL",
           "frames to use: ranges a:b, indices, name patterns like learn* (comma-separated)");
  p.option("scheme", "S",
           "OSD class scheme: shape ({table, box, cylinder}) or object ({table, object})");
  p.option("labels", "DIR",
           "label folder (frame-NNNNNN: default <data>-labels if present; TUM: label.txt, "
           "classes.txt as written by `semmap annotate`)");
}

inline Result<std::vector<std::unique_ptr<FrameSource>>> openDatasets(const ArgParser& p) {
  const std::vector<std::string> dirs = p.getAll("data");
  if (dirs.empty()) return invalidArgumentError("--data: at least one dataset folder is required");
  DatasetOptions options;
  if (p.has("frames")) {
    SEMMAP_ASSIGN_OR_RETURN(options.frames, FrameSelection::parse(p.get("frames")));
  }
  options.scheme = p.get("scheme");
  options.labels_dir = p.get("labels");
  std::vector<std::unique_ptr<FrameSource>> sources;
  for (const std::string& given : dirs) {
    // A scene root stands for each of its sequences, one source per folder.
    std::vector<std::string> expanded = sceneSequenceFolders(given);
    if (expanded.empty()) expanded.push_back(given);
    for (const std::string& dir : expanded) {
      SEMMAP_ASSIGN_OR_RETURN(auto source, openDataset(dir, options));
      if (source->size() == 0)
        return invalidArgumentError("--data " + dir + ": no frames selected");
      sources.push_back(std::move(source));
    }
  }
  return sources;
}

/// Declares every training option with its default.
inline void addTrainOptions(ArgParser& p) {
  const TreeTrainingParams t;
  const FeatureParams f;
  p.option("trees", "T", "number of trees", std::to_string(t.num_trees));
  p.option("pixels", "N", "training pixels drawn per image", std::to_string(t.pixels_per_image));
  p.option("candidates", "M", "(feature, threshold) candidates per family per node",
           std::to_string(t.candidates_per_family));
  p.option("thresholds", "K", "thresholds drawn per candidate feature",
           std::to_string(t.thresholds_per_feature));
  p.option("threshold-pixels", "S", "node pixels used to find a feature's min/max",
           std::to_string(t.threshold_sample_pixels));
  p.option("min-support", "S", "nodes with fewer pixels become leaves",
           std::to_string(t.min_support));
  p.option("max-depth", "D", "maximum tree depth (root = 0)", std::to_string(t.max_depth));
  p.option("sampling", "MODE", "even (same count per class present) or uneven", "even");
  p.flag("class-weights", "weight the entropy by inverse class frequency of each tree's sample");
  p.option("prior", "MODE", "leaf prior correction target: dataset (p(c|D)), uniform, or none",
           "dataset");
  p.option("seed", "N", "random seed (training is deterministic for a seed)", "1");
  p.option("max-offset", "U", "maximum probe offset per axis (px*m, or px with --unnormalized)",
           std::to_string(f.max_offset));
  p.option("max-region", "W", "maximum region extent per axis (px*m, or px)",
           std::to_string(f.max_region));
  p.option("families", "F",
           "feature families: both, color, depth, or a comma list of color, depth, normal, "
           "world-normal, height, curvature (e.g. both,normal,curvature; world-normal and "
           "height need posed frames)",
           "both");
  p.option("normal-block", "PX",
           "block (odd px) the normals and curvature of the geometric families are smoothed over",
           std::to_string(f.normals.block_px));
  p.flag("unnormalized", "offsets in plain pixels (no 1/d(q) scaling; ablation)");
  addFloorOptions(p);
  p.option("threads", "N", "worker threads, 0 = all cores", "0");
  p.flag("quiet", "no progress display");
}

/// --trees, --pixels, --candidates, --min-support and --max-depth into `t`:
/// the training options `semmap train` and `semmap eval3d` both take.
inline Status readTreeSizeOptions(const ArgParser& p, TreeTrainingParams& t) {
  SEMMAP_ASSIGN_OR_RETURN(t.num_trees, p.getInt("trees"));
  SEMMAP_ASSIGN_OR_RETURN(t.pixels_per_image, p.getInt("pixels"));
  SEMMAP_ASSIGN_OR_RETURN(t.candidates_per_family, p.getInt("candidates"));
  SEMMAP_ASSIGN_OR_RETURN(t.min_support, p.getInt("min-support"));
  SEMMAP_ASSIGN_OR_RETURN(t.max_depth, p.getInt("max-depth"));
  return okStatus();
}

inline Result<TrainOptions> readTrainOptions(const ArgParser& p) {
  TrainOptions o;
  SEMMAP_RETURN_IF_ERROR(readTreeSizeOptions(p, o.trees));
  SEMMAP_ASSIGN_OR_RETURN(o.trees.thresholds_per_feature, p.getInt("thresholds"));
  SEMMAP_ASSIGN_OR_RETURN(o.trees.threshold_sample_pixels, p.getInt("threshold-pixels"));
  SEMMAP_ASSIGN_OR_RETURN(o.trees.sampling, parseSamplingMode(p.get("sampling")));
  o.trees.class_weights = p.flagSet("class-weights");
  SEMMAP_ASSIGN_OR_RETURN(o.trees.prior, parsePriorMode(p.get("prior")));
  SEMMAP_ASSIGN_OR_RETURN(const long long seed, parseInt(p.get("seed"), "--seed"));
  if (seed < 0) return invalidArgumentError("--seed: must be ≥ 0, got " + p.get("seed"));
  o.trees.seed = static_cast<std::uint64_t>(seed);
  SEMMAP_ASSIGN_OR_RETURN(o.features.max_offset, p.getInt("max-offset"));
  SEMMAP_ASSIGN_OR_RETURN(o.features.max_region, p.getInt("max-region"));
  SEMMAP_ASSIGN_OR_RETURN(o.features.families, parseFeatureFamilies(p.get("families")));
  o.features.depth_normalized = !p.flagSet("unnormalized");
  SEMMAP_ASSIGN_OR_RETURN(o.features.normals.block_px, p.getInt("normal-block"));
  SEMMAP_ASSIGN_OR_RETURN(o.floor, readFloorOptions(p));
  SEMMAP_ASSIGN_OR_RETURN(o.threads, p.getInt("threads"));
  o.show_progress = !p.flagSet("quiet");
  SEMMAP_RETURN_IF_ERROR(o.validate());
  return o;
}

}  // namespace semmap::cli
