// `semmap calibrate`: fits the object calibration of a forest (issue 22).
// Fuses calibration sequences the forest was not trained on, queries every
// object class, labels each object true or false against the sequences'
// ground-truth instances and fits the logistic regression of
// ObjectCalibration; writes it beside the model (MODEL.calib).
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli/cli_util.h"
#include "cli/object_query_cli.h"
#include "cli/object_scene_cli.h"
#include "semmap/forest/forest_io.h"
#include "semmap/synth/sequence.h"

namespace semmap::cli {
namespace {

constexpr const char* kCmd = "calibrate";

/// Every option of `semmap calibrate`, with its default.
ArgParser calibrateParser() {
  ArgParser p("semmap calibrate",
              "Fit the object confidence of a forest's maps on calibration sequences the forest "
              "was not trained on (objects matched to ground-truth instances), and write it "
              "beside the model (MODEL.calib).");
  p.option("model", "MODEL", "forest model file");
  p.option("data", "DIR", "labelled, posed calibration sequence");
  p.option("frames", "SEL", "frames of --data (default: all)");
  p.option("labels", "DIR", "label folder for frame-NNNNNN datasets (default: <data>-labels)");
  p.option("synth-seeds", "LIST", "synthetic calibration scenes (comma-separated seeds)");
  addSynthOptions(p);
  addFusedMapOptions(p);
  p.option("free-space-mode", "MODE",
           "free space while fusing: off, clear_seen_surface or full_ray_cast (only "
           "full_ray_cast knows free space in front of objects, a feature of the fit; "
           "calibrate in the mode the queries' maps use)",
           "off");
  p.option("window-frames", "W",
           "besides each whole sequence, also fuse its consecutive windows of W frames as "
           "scenes of their own (more objects from the same frames, seen by fewer views); 0 = "
           "off",
           "0");
  p.option("l2", "L", "L2 penalty of the regression",
           std::to_string(CalibrationFitOptions::kDefaultL2));
  p.option("out", "FILE", "calibration file (default: MODEL.calib)");
  p.option("threads", "N", "labelling threads, 0 = all cores", "0");
  addObjectQueryOptions(p);
  addObjectMatchOptions(p);
  addProgressOptions(p);
  return p;
}

/// --voxel-size, --max-range and --free-space-mode: the fused maps' options.
Result<MapOptions> calibrationMapOptions(const ArgParser& p) {
  MapOptions map_options;
  SEMMAP_ASSIGN_OR_RETURN(map_options.voxel_size_m, p.getDouble("voxel-size"));
  SEMMAP_ASSIGN_OR_RETURN(const double range, p.getDouble("max-range"));
  map_options.max_range_m = static_cast<float>(range);
  const auto mode = parseFreeSpaceMode(p.get("free-space-mode"));
  if (!mode) {
    return invalidArgumentError("--free-space-mode: '" + p.get("free-space-mode") +
                                "' is not off, clear_seen_surface or full_ray_cast");
  }
  map_options.free_space = *mode != FreeSpaceMode::kOff;
  if (map_options.free_space) map_options.free_space_mode = *mode;
  return map_options;
}

/// One run of `semmap calibrate`: each step a method, called in order by
/// run(), each filling the members the later steps read. Any error ends the
/// run; run()'s caller reports it.
class Calibrate {
 public:
  explicit Calibrate(const ArgParser& p) : p_(p) {}

  Status run() {
    if (!p_.has("model")) return invalidArgumentError("--model is required");
    if (!p_.has("data") && !p_.has("synth-seeds"))
      return invalidArgumentError("--data or --synth-seeds is required");
    SEMMAP_RETURN_IF_ERROR(loadLabeller());
    SEMMAP_RETURN_IF_ERROR(readOptions());
    SEMMAP_RETURN_IF_ERROR(openSources());
    SEMMAP_ASSIGN_OR_RETURN(const std::vector<Scene> scenes, calibrationScenes());
    for (const Scene& scene : scenes) SEMMAP_RETURN_IF_ERROR(labelSceneObjects(scene));
    SEMMAP_ASSIGN_OR_RETURN(const ObjectCalibration cal, fit());
    printFit(cal);
    const std::string out = p_.has("out") ? p_.get("out") : calibrationPathFor(p_.get("model"));
    SEMMAP_RETURN_IF_ERROR(cal.save(out));
    std::printf("wrote %s\n", out.c_str());
    return okStatus();
  }

 private:
  /// A calibration sequence, or a window [begin, end) of its frames, fused
  /// as a scene of its own.
  struct Scene {
    const FrameSource* source;
    std::size_t begin, end;
    bool whole() const { return begin == 0 && end == source->size(); }
  };
  /// A map object of a scene, positive when it matched a truth instance.
  struct Labelled {
    MapObject object;
    bool positive = false;
  };

  /// --model and one labeller on --threads for every scene.
  Status loadLabeller() {
    SEMMAP_ASSIGN_OR_RETURN(forest_, loadForest(p_.get("model")));
    SEMMAP_ASSIGN_OR_RETURN(const int threads, p_.getInt("threads"));
    FastLabellerOptions lo;
    lo.threads = threads;
    SEMMAP_ASSIGN_OR_RETURN(FastLabeller labeller, FastLabeller::create(forest_, lo));
    labeller_ = std::make_shared<const FastLabeller>(std::move(labeller));
    truth_of_.resize(static_cast<std::size_t>(classes().size()));
    return okStatus();
  }

  /// The object query and match options, the classes to query and the maps'
  /// options (the truth grid is the map's).
  Status readOptions() {
    SEMMAP_ASSIGN_OR_RETURN(qopt_, readObjectQueryOptions(p_));
    SEMMAP_ASSIGN_OR_RETURN(mopt_, readObjectMatchOptions(p_));
    SEMMAP_ASSIGN_OR_RETURN(class_ids_, readObjectClasses(p_, classes()));
    SEMMAP_ASSIGN_OR_RETURN(map_options_, calibrationMapOptions(p_));
    truth_options_.cell_m = map_options_.voxel_size_m;
    return okStatus();
  }

  /// --data, then one synthetic sequence per --synth-seeds seed.
  Status openSources() {
    if (p_.has("data")) {
      SEMMAP_ASSIGN_OR_RETURN(auto src, openSelectedDataset(p_, "data", "frames"));
      sources_.push_back(std::move(src));
    }
    if (p_.has("synth-seeds"))
      SEMMAP_RETURN_IF_ERROR(appendSynthSources(p_, "synth-seeds", sources_));
    return okStatus();
  }

  /// Every whole sequence, each followed by its consecutive windows of
  /// --window-frames frames; every sequence must have the model's classes.
  Result<std::vector<Scene>> calibrationScenes() const {
    SEMMAP_ASSIGN_OR_RETURN(const int window, p_.getInt("window-frames"));
    if (window < 0) return invalidArgumentError("--window-frames must be >= 0");
    std::vector<Scene> scenes;
    for (const auto& source : sources_) {
      if (!source->classTable() || *source->classTable() != classes())
        return invalidArgumentError(source->path() + ": its class table differs from the model's");
      scenes.push_back({source.get(), 0, source->size()});
      const auto w = static_cast<std::size_t>(window);
      if (w > 0 && w < source->size()) {
        for (std::size_t b = 0; b < source->size(); b += w)
          scenes.push_back({source.get(), b, std::min(source->size(), b + w)});
      }
    }
    return scenes;
  }

  /// Fuses the scene, queries every class and labels each object against
  /// the scene's truth. The class extents (a feature's reference) come from
  /// whole sequences only: a window sees part of an object.
  Status labelSceneObjects(const Scene& scene) {
    SEMMAP_ASSIGN_OR_RETURN(FusedScene fused,
                            fuseScene(*scene.source, labeller_, map_options_, classes(),
                                      truth_options_, progressOptions(p_), scene.begin, scene.end));
    const MapIndex index = MapIndex::build(fused.mapper->map());
    SEMMAP_ASSIGN_OR_RETURN(std::vector<ClassSceneObjects> per_class,
                            sceneObjects(index, fused.truth, class_ids_, qopt_, nullptr, mopt_));
    std::size_t objects = 0, positives = 0, truths = 0;
    for (ClassSceneObjects& s : per_class) {
      for (std::size_t k = 0; k < s.scored.objects.size(); ++k) {
        labelled_.push_back({s.scored.objects[k], s.match[k] >= 0});
        positives += s.match[k] >= 0 ? 1 : 0;
      }
      objects += s.scored.objects.size();
      truths += s.truth.size();
      if (scene.whole()) {
        for (TruthObject& t : s.truth) truth_of_[s.class_id].push_back(std::move(t));
      }
    }
    std::printf("%s frames %zu-%zu: %zu objects (%zu true), %zu truth instances\n",
                scene.source->path().c_str(), scene.begin, scene.end - 1, objects, positives,
                truths);
    return okStatus();
  }

  /// The per-class extents and the regression on every labelled object.
  Result<ObjectCalibration> fit() {
    std::vector<Eigen::Vector3d> extents;
    for (const auto& t : truth_of_) extents.push_back(medianExtents(t));
    for (const Labelled& l : labelled_) {
      CalibrationSample s;
      s.class_id = l.object.class_id;
      s.features = objectFeatures(l.object, extents[l.object.class_id]);
      s.positive = l.positive;
      samples_.push_back(s);
    }
    CalibrationFitOptions fo;
    SEMMAP_ASSIGN_OR_RETURN(fo.l2, p_.getDouble("l2"));
    return ObjectCalibration::fit(classes(), extents, samples_, fo);
  }

  /// One line per class with samples or extents, and the pooled counts.
  void printFit(const ObjectCalibration& cal) const {
    for (std::size_t c = 0; c < cal.classes().size(); ++c) {
      const ObjectCalibration::ClassEntry& e = cal.classes()[c];
      std::size_t pos = 0, neg = 0;
      for (const CalibrationSample& s : samples_) {
        if (s.class_id != c) continue;
        (s.positive ? pos : neg)++;
      }
      if (pos + neg == 0 && e.extents_m.isZero()) continue;
      std::printf("  %-12s extents %.2f x %.2f x %.2f m, %zu true and %zu false objects, %s\n",
                  e.name.c_str(), e.extents_m.x(), e.extents_m.y(), e.extents_m.z(), pos, neg,
                  e.regression.fitted ? "own regression" : "pooled regression");
    }
    std::printf("  pooled over %zu objects (%zu true)\n",
                cal.pooled().positives + cal.pooled().negatives, cal.pooled().positives);
  }

  const ClassTable& classes() const { return forest_->classes(); }

  const ArgParser& p_;
  std::shared_ptr<const RandomForest> forest_;
  std::shared_ptr<const FastLabeller> labeller_;
  ObjectQueryOptions qopt_;
  ObjectMatchOptions mopt_;
  std::vector<ClassId> class_ids_;
  MapOptions map_options_;
  TruthObjectOptions truth_options_;
  std::vector<std::unique_ptr<FrameSource>> sources_;
  std::vector<Labelled> labelled_;
  /// Truth instances of whole sequences, by class.
  std::vector<std::vector<TruthObject>> truth_of_;
  std::vector<CalibrationSample> samples_;
};

int runCalibrate(const std::vector<std::string>& args) {
  ArgParser p = calibrateParser();
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  const Status s = Calibrate(p).run();
  return s.isOk() ? kExitOk : reportError(kCmd, s);
}

static CommandRegistration reg({"calibrate",
                                "fit calibrated object confidence for a forest's maps (writes "
                                "MODEL.calib)",
                                &runCalibrate});

}  // namespace
}  // namespace semmap::cli
