#pragma once

// The steps `semmap calibrate` and `semmap eval3d` share for object-level
// work (issue 22): fuse one labelled, posed sequence into a map while
// collecting its ground-truth objects; query a class's objects with their
// calibrated confidence; match them against the truth.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli/cli_util.h"
#include "semmap/core/progress.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/eval/object_eval.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/map/map_index.h"
#include "semmap/map/map_query.h"
#include "semmap/map/object_calibration.h"
#include "semmap/map/semantic_map.h"
#include "semmap/mapper/mapper.h"
#include "semmap/synth/sequence.h"

namespace semmap::cli {

/// One fused sequence and its truth.
struct FusedScene {
  std::unique_ptr<Mapper> mapper;
  TruthObjectAccumulator truth;
};

/// Labels and fuses frames [begin, end) of `source` (all by default; with
/// their own poses) into a new map of `map_options`, collecting the truth
/// objects of their labels.
inline Result<FusedScene> fuseScene(const FrameSource& source,
                                    const std::shared_ptr<const FastLabeller>& labeller,
                                    const MapOptions& map_options, const ClassTable& classes,
                                    const TruthObjectOptions& truth_options,
                                    const ProgressOptions& progress_options, std::size_t begin = 0,
                                    std::size_t end = static_cast<std::size_t>(-1)) {
  end = std::min(end, source.size());
  SEMMAP_RETURN_IF_ERROR(truth_options.validate());
  SEMMAP_ASSIGN_OR_RETURN(SemanticMap map,
                          SemanticMap::create(map_options, classes, ModelInfo{"forest", "scene"}));
  FusedScene scene{std::make_unique<Mapper>(std::move(map), labeller),
                   TruthObjectAccumulator(truth_options)};
  ProgressReporter progress("fusing " + source.path(), end - std::min(begin, end), "frames",
                            progress_options);
  for (std::size_t i = begin; i < end; ++i) {
    SEMMAP_ASSIGN_OR_RETURN(RgbdFrame frame, source.read(i));
    if (!frame.T_W_C) return invalidArgumentError(source.frameName(i) + ": no pose");
    SEMMAP_ASSIGN_OR_RETURN(ClassProbabilityImage labelling, scene.mapper->label(frame));
    SEMMAP_RETURN_IF_ERROR(scene.mapper->fuse(frame, labelling));
    scene.truth.add(frame);
    progress.update(i + 1 - begin);
  }
  progress.finish();
  return scene;
}

/// A class's objects as the query answers them, with their voxels, and as
/// the evaluation sees them (confidence = the calibrated one, or the mean
/// belief without a calibration).
struct ScoredObjects {
  std::vector<MapObject> objects;
  std::vector<std::vector<std::uint32_t>> voxels;  ///< per object, indices into the index
  std::vector<PredictedObject> predicted;
};

inline Result<ScoredObjects> scoredObjects(const MapIndex& index, ClassId class_id,
                                           const ObjectQueryOptions& query,
                                           const ObjectCalibration* calibration,
                                           const ConfidenceOptions& confidence) {
  ScoredObjects out;
  std::vector<std::vector<std::uint32_t>> voxels;
  SEMMAP_ASSIGN_OR_RETURN(out.objects, findObjects(index, class_id, query, &voxels));
  SEMMAP_ASSIGN_OR_RETURN(const std::vector<std::size_t> order,
                          rankByConfidence(calibration, confidence, &out.objects));
  for (std::size_t k = 0; k < order.size(); ++k) {
    out.voxels.push_back(std::move(voxels[order[k]]));
    const MapObject& o = out.objects[k];
    PredictedObject p;
    p.class_id = o.class_id;
    p.centroid_W = o.centroid_W;
    p.confidence = o.confidence ? static_cast<double>(*o.confidence) : o.mean_belief;
    for (const std::uint32_t v : out.voxels.back())
      p.voxel_centres_W.push_back(index.voxels()[v].center_W.cast<double>());
    out.predicted.push_back(std::move(p));
  }
  return out;
}

/// One class of one scene: its objects (every one, ranked), its truth
/// objects and, per object, the truth object it matches (or -1).
struct ClassSceneObjects {
  ClassId class_id = 0;
  ScoredObjects scored;
  std::vector<TruthObject> truth;
  std::vector<int> match;
};

/// Objects of each class in `class_ids` against the scene's truth. Every
/// object is kept (ConfidenceOptions::all): the evaluation applies the
/// threshold itself, and calibration needs the rejected ones too.
inline Result<std::vector<ClassSceneObjects>> sceneObjects(const MapIndex& index,
                                                           const TruthObjectAccumulator& truth,
                                                           const std::vector<ClassId>& class_ids,
                                                           const ObjectQueryOptions& query,
                                                           const ObjectCalibration* calibration,
                                                           const ObjectMatchOptions& match) {
  SEMMAP_RETURN_IF_ERROR(match.validate());
  ConfidenceOptions keep_all;
  keep_all.all = true;
  std::vector<ClassSceneObjects> out;
  for (const ClassId c : class_ids) {
    ClassSceneObjects s;
    s.class_id = c;
    SEMMAP_ASSIGN_OR_RETURN(s.scored, scoredObjects(index, c, query, calibration, keep_all));
    s.truth = truth.objects(c);
    s.match = matchObjects(s.scored.predicted, s.truth, truth, match);
    out.push_back(std::move(s));
  }
  return out;
}

/// The object classes of a table: every class but the background (0).
inline std::vector<ClassId> objectClasses(const ClassTable& classes) {
  std::vector<ClassId> out;
  for (int c = 1; c < classes.size(); ++c) out.push_back(static_cast<ClassId>(c));
  return out;
}

/// --object-classes LIST (names), or every class but the background.
inline Result<std::vector<ClassId>> readObjectClasses(const ArgParser& p,
                                                      const ClassTable& classes) {
  if (!p.has("object-classes")) return objectClasses(classes);
  std::vector<ClassId> out;
  for (const std::string& name : split(p.get("object-classes"), ',')) {
    const auto c = classes.find(std::string(trim(name)));
    if (!c) return invalidArgumentError("--object-classes: no class '" + name + "'");
    out.push_back(*c);
  }
  return out;
}

/// Declares --match-distance and --match-overlap.
inline void addObjectMatchOptions(ArgParser& p) {
  p.option("match-distance", "M", "an object matches a truth instance within this distance",
           std::to_string(ObjectMatchOptions::kDefaultMaxDistanceM));
  p.option("match-overlap", "F",
           "and when this fraction of its voxels lies on the instance's labelled cells (one cell "
           "of slack)",
           std::to_string(ObjectMatchOptions::kDefaultMinOverlap));
  p.option("object-classes", "LIST",
           "classes of the object-level evaluation (default: all but the background)");
}

inline Result<ObjectMatchOptions> readObjectMatchOptions(const ArgParser& p) {
  ObjectMatchOptions o;
  SEMMAP_ASSIGN_OR_RETURN(o.max_distance_m, p.getDouble("match-distance"));
  SEMMAP_ASSIGN_OR_RETURN(o.min_overlap, p.getDouble("match-overlap"));
  SEMMAP_RETURN_IF_ERROR(o.validate());
  return o;
}

/// The median principal extents of a class's truth objects (per axis), or
/// zero without any.
inline Eigen::Vector3d medianExtents(const std::vector<TruthObject>& truth) {
  if (truth.empty()) return Eigen::Vector3d::Zero();
  Eigen::Vector3d out;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> v;
    for (const TruthObject& t : truth) v.push_back(t.principal_extents_m[a]);
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    out[a] = v[v.size() / 2];
  }
  return out;
}

/// Declares --synth-frames and --synth-size (read by synthOptions).
inline void addSynthOptions(ArgParser& p) {
  p.option("synth-frames", "N", "frames per synthetic sequence", "60");
  p.option("synth-size", "WxH", "synthetic image size", "320x240");
}

/// Declares --voxel-size and --max-range of the maps a command fuses, with
/// the map's defaults.
inline void addFusedMapOptions(ArgParser& p) {
  p.option("voxel-size", "M", "map voxel size in metres",
           std::to_string(MapOptions::kDefaultVoxelSizeM));
  p.option("max-range", "M", "pixels deeper than this are not fused (metres)",
           std::to_string(MapOptions::kDefaultMaxRangeM));
}

/// The synthetic sequence options of --synth-frames and --synth-size
/// (handheld trajectory).
inline Result<synth::SequenceOptions> synthOptions(const ArgParser& p) {
  synth::SequenceOptions o;
  SEMMAP_ASSIGN_OR_RETURN(o.trajectory.num_frames, p.getInt("synth-frames"));
  o.trajectory.kind = synth::TrajectoryKind::kHandheld;
  const std::vector<std::string> size = split(p.get("synth-size"), 'x');
  if (size.size() != 2)
    return invalidArgumentError("--synth-size: '" + p.get("synth-size") + "' is not WxH");
  SEMMAP_ASSIGN_OR_RETURN(const long long w, parseInt(size[0], "--synth-size width"));
  SEMMAP_ASSIGN_OR_RETURN(const long long h, parseInt(size[1], "--synth-size height"));
  o.width_px = static_cast<int>(w);
  o.height_px = static_cast<int>(h);
  o.render.num_threads = 0;
  SEMMAP_RETURN_IF_ERROR(o.validate());
  return o;
}

inline Result<std::vector<std::uint64_t>> parseSeeds(const std::string& text, const char* what) {
  std::vector<std::uint64_t> seeds;
  for (const std::string& s : split(text, ',')) {
    SEMMAP_ASSIGN_OR_RETURN(const long long v, parseInt(s, what));
    if (v < 0) return invalidArgumentError(std::string(what) + ": seed " + s + " is negative");
    seeds.push_back(static_cast<std::uint64_t>(v));
  }
  return seeds;
}

/// Opens the labelled dataset of --<data_flag>, restricted to the frames of
/// --<frames_flag> when given, with the label folder of --labels (the
/// layout's default when empty).
inline Result<std::unique_ptr<FrameSource>> openSelectedDataset(const ArgParser& p,
                                                                const std::string& data_flag,
                                                                const std::string& frames_flag) {
  DatasetOptions options;
  if (p.has(frames_flag)) {
    SEMMAP_ASSIGN_OR_RETURN(options.frames, FrameSelection::parse(p.get(frames_flag)));
  }
  options.labels_dir = p.get("labels");
  return openDataset(p.get(data_flag), options);
}

/// One synthetic sequence (synthOptions) per seed of --<seeds_flag>,
/// appended to `sources`.
inline Status appendSynthSources(const ArgParser& p, const std::string& seeds_flag,
                                 std::vector<std::unique_ptr<FrameSource>>& sources) {
  const std::string what = "--" + seeds_flag;
  SEMMAP_ASSIGN_OR_RETURN(const std::vector<std::uint64_t> seeds,
                          parseSeeds(p.get(seeds_flag), what.c_str()));
  SEMMAP_ASSIGN_OR_RETURN(const synth::SequenceOptions options, synthOptions(p));
  for (const std::uint64_t seed : seeds) {
    SEMMAP_ASSIGN_OR_RETURN(auto sequence, synth::makeSequence(options, seed));
    sources.push_back(synth::makeFrameSource(std::move(sequence)));
  }
  return okStatus();
}

}  // namespace semmap::cli
