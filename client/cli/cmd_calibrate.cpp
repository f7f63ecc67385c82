// `semmap calibrate`: fits the object calibration of a forest (issue 22).
// Fuses calibration sequences the forest was not trained on, queries every
// object class, labels each object true or false against the sequences'
// ground-truth instances and fits the logistic regression of
// ObjectCalibration; writes it beside the model (MODEL.calib).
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

int runCalibrate(const std::vector<std::string>& args) {
  ArgParser p("semmap calibrate",
              "Fit the object confidence of a forest's maps on calibration sequences the forest "
              "was not trained on (objects matched to ground-truth instances), and write it "
              "beside the model (MODEL.calib).");
  p.option("model", "MODEL", "forest model file");
  p.option("data", "DIR", "labelled, posed calibration sequence");
  p.option("frames", "SEL", "frames of --data (default: all)");
  p.option("labels", "DIR", "label folder for frame-NNNNNN datasets (default: <data>-labels)");
  p.option("synth-seeds", "LIST", "synthetic calibration scenes (comma-separated seeds)");
  p.option("synth-frames", "N", "frames per synthetic sequence", "60");
  p.option("synth-size", "WxH", "synthetic image size", "320x240");
  p.option("voxel-size", "M", "map voxel size in metres",
           std::to_string(MapOptions::kDefaultVoxelSizeM));
  p.option("max-range", "M", "pixels deeper than this are not fused (metres)",
           std::to_string(MapOptions::kDefaultMaxRangeM));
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
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (!p.has("model")) return reportError(kCmd, invalidArgumentError("--model is required"));
  if (!p.has("data") && !p.has("synth-seeds"))
    return reportError(kCmd, invalidArgumentError("--data or --synth-seeds is required"));

  auto forest = loadForest(p.get("model"));
  if (!forest.isOk()) return reportError(kCmd, forest.status());
  const ClassTable& classes = (*forest)->classes();
  auto threads = p.getInt("threads");
  if (!threads.isOk()) return reportError(kCmd, threads.status());
  FastLabellerOptions lo;
  lo.threads = *threads;
  auto labeller = FastLabeller::create(*forest, lo);
  if (!labeller.isOk()) return reportError(kCmd, labeller.status());
  const auto shared = std::make_shared<const FastLabeller>(std::move(*labeller));
  auto qopt = readObjectQueryOptions(p);
  if (!qopt.isOk()) return reportError(kCmd, qopt.status());
  auto mopt = readObjectMatchOptions(p);
  if (!mopt.isOk()) return reportError(kCmd, mopt.status());
  auto class_ids = readObjectClasses(p, classes);
  if (!class_ids.isOk()) return reportError(kCmd, class_ids.status());
  MapOptions map_options;
  {
    auto voxel = p.getDouble("voxel-size");
    if (!voxel.isOk()) return reportError(kCmd, voxel.status());
    auto range = p.getDouble("max-range");
    if (!range.isOk()) return reportError(kCmd, range.status());
    map_options.voxel_size_m = *voxel;
    map_options.max_range_m = static_cast<float>(*range);
    const auto mode = parseFreeSpaceMode(p.get("free-space-mode"));
    if (!mode) {
      return reportError(kCmd,
                         invalidArgumentError("--free-space-mode: '" + p.get("free-space-mode") +
                                              "' is not off, clear_seen_surface or "
                                              "full_ray_cast"));
    }
    map_options.free_space = *mode != FreeSpaceMode::kOff;
    if (map_options.free_space) map_options.free_space_mode = *mode;
  }
  TruthObjectOptions topt;
  topt.cell_m = map_options.voxel_size_m;

  std::vector<std::unique_ptr<FrameSource>> sources;
  if (p.has("data")) {
    auto src = openSelectedDataset(p, "data", "frames");
    if (!src.isOk()) return reportError(kCmd, src.status());
    sources.push_back(std::move(*src));
  }
  if (p.has("synth-seeds")) {
    const Status s = appendSynthSources(p, "synth-seeds", sources);
    if (!s.isOk()) return reportError(kCmd, s);
  }

  // Objects and truth of every scene first: the class extents (a feature's
  // reference) come from all scenes' truth.
  struct Labelled {
    MapObject object;
    bool positive = false;
  };
  std::vector<Labelled> labelled;
  std::vector<std::vector<TruthObject>> truth_of(static_cast<std::size_t>(classes.size()));
  auto window = p.getInt("window-frames");
  if (!window.isOk()) return reportError(kCmd, window.status());
  if (*window < 0) return reportError(kCmd, invalidArgumentError("--window-frames must be >= 0"));
  struct Range {
    const FrameSource* source;
    std::size_t begin, end;
  };
  std::vector<Range> ranges;
  for (const auto& source : sources) {
    if (!source->classTable() || *source->classTable() != classes) {
      return reportError(kCmd, invalidArgumentError(source->path() +
                                                    ": its class table differs from the model's"));
    }
    ranges.push_back({source.get(), 0, source->size()});
    const auto w = static_cast<std::size_t>(*window);
    if (w > 0 && w < source->size()) {
      for (std::size_t b = 0; b < source->size(); b += w)
        ranges.push_back({source.get(), b, std::min(source->size(), b + w)});
    }
  }
  for (const Range& range : ranges) {
    const FrameSource* source = range.source;
    auto scene = fuseScene(*source, shared, map_options, classes, topt, progressOptions(p),
                           range.begin, range.end);
    if (!scene.isOk()) return reportError(kCmd, scene.status());
    const MapIndex index = MapIndex::build(scene->mapper->map());
    auto per_class = sceneObjects(index, scene->truth, *class_ids, *qopt, nullptr, *mopt);
    if (!per_class.isOk()) return reportError(kCmd, per_class.status());
    std::size_t objects = 0, positives = 0, truths = 0;
    for (ClassSceneObjects& s : *per_class) {
      for (std::size_t k = 0; k < s.scored.objects.size(); ++k) {
        labelled.push_back({s.scored.objects[k], s.match[k] >= 0});
        positives += s.match[k] >= 0 ? 1 : 0;
      }
      objects += s.scored.objects.size();
      truths += s.truth.size();
      // A class's size comes from whole sequences; a window sees part of it.
      if (range.begin == 0 && range.end == source->size()) {
        for (TruthObject& t : s.truth) truth_of[s.class_id].push_back(std::move(t));
      }
    }
    std::printf("%s frames %zu-%zu: %zu objects (%zu true), %zu truth instances\n",
                source->path().c_str(), range.begin, range.end - 1, objects, positives, truths);
  }
  std::vector<Eigen::Vector3d> extents;
  for (const auto& t : truth_of) extents.push_back(medianExtents(t));
  std::vector<CalibrationSample> samples;
  for (const Labelled& l : labelled) {
    CalibrationSample s;
    s.class_id = l.object.class_id;
    s.features = objectFeatures(l.object, extents[l.object.class_id]);
    s.positive = l.positive;
    samples.push_back(s);
  }
  CalibrationFitOptions fo;
  {
    auto l2 = p.getDouble("l2");
    if (!l2.isOk()) return reportError(kCmd, l2.status());
    fo.l2 = *l2;
  }
  auto cal = ObjectCalibration::fit(classes, extents, samples, fo);
  if (!cal.isOk()) return reportError(kCmd, cal.status());
  for (std::size_t c = 0; c < cal->classes().size(); ++c) {
    const ObjectCalibration::ClassEntry& e = cal->classes()[c];
    std::size_t pos = 0, neg = 0;
    for (const CalibrationSample& s : samples) {
      if (s.class_id != c) continue;
      (s.positive ? pos : neg)++;
    }
    if (pos + neg == 0 && e.extents_m.isZero()) continue;
    std::printf("  %-12s extents %.2f x %.2f x %.2f m, %zu true and %zu false objects, %s\n",
                e.name.c_str(), e.extents_m.x(), e.extents_m.y(), e.extents_m.z(), pos, neg,
                e.regression.fitted ? "own regression" : "pooled regression");
  }
  std::printf("  pooled over %zu objects (%zu true)\n",
              cal->pooled().positives + cal->pooled().negatives, cal->pooled().positives);
  const std::string out = p.has("out") ? p.get("out") : calibrationPathFor(p.get("model"));
  if (const Status s = cal->save(out); !s.isOk()) return reportError(kCmd, s);
  std::printf("wrote %s\n", out.c_str());
  return kExitOk;
}

static CommandRegistration reg({"calibrate",
                                "fit calibrated object confidence for a forest's maps (writes "
                                "MODEL.calib)",
                                &runCalibrate});

}  // namespace
}  // namespace semmap::cli
