// `semmap eval3d`: the thesis's headline experiment (SPEC §6). Labels a test
// sequence with a forest (2D), fuses the soft labels into one map per
// variant (update rule × observation model × pose noise), back-projects each
// map into the same frames (3D) and prints the 2D and 3D tables side by side
// on the pixels both predict, with each side's coverage.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <queue>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "cli/cli_util.h"
#include "cli/object_query_cli.h"
#include "cli/object_scene_cli.h"
#include "semmap/core/timer.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/eval/segmentation_metrics.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/forest/forest_io.h"
#include "semmap/forest/forest_labeller.h"
#include "semmap/forest/forest_trainer.h"
#include "semmap/map/map_export.h"
#include "semmap/map/map_index.h"
#include "semmap/map/map_query.h"
#include "semmap/map/map_view.h"
#include "semmap/map/semantic_map.h"
#include "semmap/mapper/mapper.h"
#include "semmap/synth/sequence.h"

namespace semmap::cli {
namespace {

constexpr const char* kCmd = "eval3d";

/// One map configuration evaluated against the same 2D labels.
struct Variant {
  std::string name;
  UpdateRule rule = UpdateRule::kProper;
  ObservationMode model = ObservationMode::kPerFrameAverage;
  int evidence_cap = MapOptions::kDefaultEvidenceCap;
  VoxelPrior voxel_prior = MapOptions{}.voxel_prior;
  double pose_sigma_m = 0.0;    ///< per-axis translation noise σ
  double pose_sigma_deg = 0.0;  ///< rotation noise σ (angle about a random axis)
};

/// "rule:model[:mm:deg][:cap=K][:prior=P]", e.g. "proper:average",
/// "thesis:independent:5:1" or "proper:average:cap=0:prior=uniform" (the map
/// before the evidence cap). Unset parts take the MapOptions defaults.
Result<Variant> parseVariant(const std::string& text) {
  constexpr const char* kForm = "rule:model[:mm:deg][:cap=K][:prior=uniform|labeller]";
  Variant v;
  v.name = text;
  std::vector<std::string> parts;
  for (const std::string& part : split(text, ':')) {
    if (part.rfind("cap=", 0) == 0) {
      // Range-checked by MapOptions::validate when the variant's map is made.
      SEMMAP_ASSIGN_OR_RETURN(const long long cap, parseInt(part.substr(4), "--variants cap"));
      v.evidence_cap = static_cast<int>(std::clamp<long long>(cap, std::numeric_limits<int>::min(),
                                                              std::numeric_limits<int>::max()));
    } else if (part.rfind("prior=", 0) == 0) {
      const auto prior = parseVoxelPrior(part.substr(6));
      if (!prior)
        return invalidArgumentError("--variants: '" + part +
                                    "' is not prior=uniform or prior=labeller");
      v.voxel_prior = *prior;
    } else {
      parts.push_back(part);
    }
  }
  if (parts.size() != 2 && parts.size() != 4) {
    return invalidArgumentError("--variants: '" + text + "' is not " + kForm);
  }
  const auto rule = parseUpdateRule(parts[0]);
  if (!rule)
    return invalidArgumentError("--variants: '" + parts[0] +
                                "' is not an update rule (proper, thesis)");
  const auto model = parseObservationMode(parts[1]);
  if (!model) {
    return invalidArgumentError("--variants: '" + parts[1] +
                                "' is not an observation model (independent, average)");
  }
  v.rule = *rule;
  v.model = *model;
  if (parts.size() == 4) {
    SEMMAP_ASSIGN_OR_RETURN(const double mm, parseDouble(parts[2], "--variants pose noise mm"));
    SEMMAP_ASSIGN_OR_RETURN(const double deg,
                            parseDouble(parts[3], "--variants pose noise degrees"));
    if (!(mm >= 0.0 && mm <= 1000.0) || !(deg >= 0.0 && deg <= 90.0)) {
      return invalidArgumentError("--variants: pose noise " + parts[2] + " mm, " + parts[3] +
                                  " deg is not in [0, 1000] mm × [0, 90] deg");
    }
    v.pose_sigma_m = mm * 1e-3;
    v.pose_sigma_deg = deg;
  }
  return v;
}

/// The pose the robot believes it had: the true pose perturbed by i.i.d.
/// Gaussian noise per frame (deterministic in seed and frame).
Eigen::Isometry3d noisyPose(const Eigen::Isometry3d& T_W_C, const Variant& v, std::size_t frame,
                            std::uint64_t seed) {
  if (v.pose_sigma_m == 0.0 && v.pose_sigma_deg == 0.0) return T_W_C;
  std::mt19937_64 rng(seed * 1000003u + frame * 7919u + 17u);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d dt(normal(rng), normal(rng), normal(rng));
  Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
  if (axis.norm() < 1e-9) axis = Eigen::Vector3d::UnitZ();
  const double angle = normal(rng) * v.pose_sigma_deg * M_PI / 180.0;
  Eigen::Isometry3d T = T_W_C;
  T.translation() += dt * v.pose_sigma_m;
  T.linear() = (Eigen::AngleAxisd(angle, axis.normalized()) * Eigen::Quaterniond(T_W_C.linear()))
                   .toRotationMatrix();
  return T;
}

std::string pct(double v) {
  if (!std::isfinite(v)) return "    -";
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%5.1f", 100.0 * v);
  return buf;
}

/// SPEC §6, 2D and 3D side by side, on the pixels both predict.
std::string sideBySide(const PairedEvaluation& eval, const ClassTable& classes,
                       const std::string& title) {
  const SegmentationReport a = computeReport(eval.commonA(), classes);
  const SegmentationReport b = computeReport(eval.commonB(), classes);
  const SegmentationReport all_a = computeReport(eval.allA(), classes);
  const SegmentationReport all_b = computeReport(eval.allB(), classes);
  std::string out = title + "\n";
  char line[256];
  std::snprintf(line, sizeof(line), "%-14s | %-23s | %-23s\n", "", "2D forest (%)", "3D fused (%)");
  out += line;
  std::snprintf(line, sizeof(line), "%-14s | %7s %7s %7s | %7s %7s %7s\n", "class", "prec",
                "recall", "acc", "prec", "recall", "acc");
  out += line;
  for (std::size_t c = 0; c < a.classes.size(); ++c) {
    std::snprintf(line, sizeof(line), "%-14s | %7s %7s %7s | %7s %7s %7s\n",
                  a.classes[c].name.c_str(), pct(a.classes[c].precision).c_str(),
                  pct(a.classes[c].recall).c_str(), pct(a.classes[c].accuracy).c_str(),
                  pct(b.classes[c].precision).c_str(), pct(b.classes[c].recall).c_str(),
                  pct(b.classes[c].accuracy).c_str());
    out += line;
  }
  auto meanLine = [&](const char* name, const MeanMetrics& ma, const MeanMetrics& mb) {
    std::snprintf(line, sizeof(line), "%-14s | %7s %7s %7s | %7s %7s %7s\n", name,
                  pct(ma.precision).c_str(), pct(ma.recall).c_str(), pct(ma.accuracy).c_str(),
                  pct(mb.precision).c_str(), pct(mb.recall).c_str(), pct(mb.accuracy).c_str());
    out += line;
  };
  meanLine("mean w/o bg", a.without_background, b.without_background);
  meanLine("mean with bg", a.with_background, b.with_background);
  std::snprintf(line, sizeof(line),
                "coverage: 2D %.1f %%, 3D %.1f %% of %llu labelled pixels; compared on %llu pixels "
                "both predict "
                "(%.1f %%)\n",
                100.0 * all_a.coverage, 100.0 * all_b.coverage,
                static_cast<unsigned long long>(all_a.truth_pixels),
                static_cast<unsigned long long>(a.predicted_pixels),
                all_a.truth_pixels == 0 ? 0.0
                                        : 100.0 * static_cast<double>(a.predicted_pixels) /
                                              static_cast<double>(all_a.truth_pixels));
  out += line;
  std::snprintf(line, sizeof(line),
                "3D - 2D mean accuracy: w/o bg %+.1f points, with bg %+.1f points\n",
                100.0 * (b.without_background.accuracy - a.without_background.accuracy),
                100.0 * (b.with_background.accuracy - a.with_background.accuracy));
  out += line;
  return out;
}

int runEval3d(const std::vector<std::string>& args) {
  ArgParser p("semmap eval3d",
              "Fuse a test sequence's forest labels into maps and compare the back-projected 3D "
              "labels with the "
              "2D labels on the same pixels (SPEC §6, thesis Tables 5.1-5.6).");
  p.option("model", "MODEL",
           "forest model file (else train one with --train-data or --train-synth-seeds)");
  p.option("train-data", "DIR", "labelled dataset to train the forest on");
  p.option("train-frames", "SEL", "frames of --train-data to train on (default: all)");
  p.option("train-synth-seeds", "LIST",
           "train on synthetic scenes with these seeds (comma-separated)");
  p.option("save-model", "FILE", "write the trained forest here");
  p.option("trees", "T", "trees when training",
           std::to_string(TreeTrainingParams::kDefaultNumTrees));
  p.option("pixels", "N", "training pixels per image",
           std::to_string(TreeTrainingParams::kDefaultPixelsPerImage));
  p.option("candidates", "M", "candidates per family per node",
           std::to_string(TreeTrainingParams::kDefaultCandidatesPerFamily));
  p.option("min-support", "S", "minimum pixels per node",
           std::to_string(TreeTrainingParams::kDefaultMinSupport));
  p.option("max-depth", "D", "maximum tree depth",
           std::to_string(TreeTrainingParams::kDefaultMaxDepth));
  p.option("train-seed", "N", "training seed", "1");
  p.option("data", "DIR", "labelled, posed test sequence (TUM or frame-NNNNNN layout)");
  p.option("frames", "SEL", "frames of --data to fuse and evaluate (default: all)");
  p.option("labels", "DIR",
           "label folder for frame-NNNNNN datasets (default: <data>-labels if present)");
  p.option("synth-seed", "LIST",
           "test on the synthetic scene with this seed instead of --data (more seeds: extra "
           "scenes of --object-eval)");
  p.option("synth-frames", "N", "frames per synthetic sequence", "60");
  p.option("synth-size", "WxH", "synthetic image size", "320x240");
  p.option("variants", "LIST",
           "map variants rule:model[:pose_mm:pose_deg][:cap=K][:prior=uniform|labeller] (rule "
           "proper|thesis, model "
           "independent|average; cap and prior default to the map's)",
           "proper:average,proper:independent,thesis:average,thesis:independent");
  p.option("voxel-size", "M", "map voxel size in metres",
           std::to_string(MapOptions::kDefaultVoxelSizeM));
  p.flag("free-space", "clear free space along rays while fusing");
  p.option("max-range", "M", "pixels deeper than this are not fused (metres)",
           std::to_string(MapOptions::kDefaultMaxRangeM));
  p.option("noise-seed", "N", "seed of the pose noise", "7");
  p.option("where", "CLASS",
           "after fusing, list the objects of this class in the first variant's map");
  p.option("where-count", "K",
           "number of true objects to compare --where with (largest label clusters)", "2");
  p.option("where-show", "K",
           "objects of --where to print, each with where its voxels' pixels came from", "8");
  addObjectQueryOptions(p);
  addConfidenceOptions(p, true);
  addObjectMatchOptions(p);
  p.flag("object-eval",
         "object-level evaluation: per class precision and recall at --min-confidence and the "
         "reliability curve, against the truth instances, over every --synth-seed scene");
  p.option("out-dir", "DIR",
           "write per-variant tables (JSON) and the first map's PLY, objects and top-down PNG");
  p.option("threads", "N", "worker threads for labelling and training, 0 = all cores", "0");
  addProgressOptions(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  // Before the long part, so a bad folder fails in a second, not after the
  // fusion.
  if (p.has("out-dir")) {
    if (const Status s = ensureDirectory(p.get("out-dir")); !s.isOk()) return reportError(kCmd, s);
  }

  auto threads = p.getInt("threads");
  if (!threads.isOk()) return reportError(kCmd, threads.status());

  // --- the test frames -------------------------------------------------
  std::unique_ptr<FrameSource> test;
  if (p.has("synth-seed")) {
    auto seeds = parseSeeds(p.get("synth-seed"), "--synth-seed");
    if (!seeds.isOk()) return reportError(kCmd, seeds.status());
    auto so = synthOptions(p);
    if (!so.isOk()) return reportError(kCmd, so.status());
    auto seq = synth::makeSequence(*so, seeds->front());
    if (!seq.isOk()) return reportError(kCmd, seq.status());
    test = synth::makeFrameSource(std::move(*seq));
  } else if (p.has("data")) {
    auto src = openSelectedDataset(p, "data", "frames");
    if (!src.isOk()) return reportError(kCmd, src.status());
    test = std::move(*src);
  } else {
    return reportError(kCmd,
                       invalidArgumentError("--data or --synth-seed: a test sequence is required"));
  }
  if (test->size() == 0)
    return reportError(kCmd, invalidArgumentError("the test sequence has no frames"));
  if (!test->classTable())
    return reportError(kCmd, invalidArgumentError(test->path() + ": no labels"));
  if (!test->hasPoses())
    return reportError(kCmd, invalidArgumentError(test->path() + ": no poses"));

  // --- the forest --------------------------------------------------------
  std::shared_ptr<const RandomForest> forest;
  Stopwatch clock;
  if (p.has("model")) {
    auto loaded = loadForest(p.get("model"));
    if (!loaded.isOk()) return reportError(kCmd, loaded.status());
    forest = *loaded;
  } else {
    std::vector<std::unique_ptr<FrameSource>> train_sources;
    if (p.has("train-synth-seeds")) {
      const Status s = appendSynthSources(p, "train-synth-seeds", train_sources);
      if (!s.isOk()) return reportError(kCmd, s);
    } else if (p.has("train-data")) {
      auto src = openSelectedDataset(p, "train-data", "train-frames");
      if (!src.isOk()) return reportError(kCmd, src.status());
      train_sources.push_back(std::move(*src));
    } else {
      return reportError(
          kCmd, invalidArgumentError("--model, --train-data or --train-synth-seeds is required"));
    }
    std::vector<const FrameSource*> raw;
    for (const auto& s : train_sources) raw.push_back(s.get());
    auto data = trainingDataFromSources(raw);
    if (!data.isOk()) return reportError(kCmd, data.status());
    TrainOptions to;
    auto get = [&](const char* name, int& field) -> Status {
      SEMMAP_ASSIGN_OR_RETURN(field, p.getInt(name));
      return okStatus();
    };
    for (const auto& [name, field] :
         std::vector<std::pair<const char*, int*>>{{"trees", &to.trees.num_trees},
                                                   {"pixels", &to.trees.pixels_per_image},
                                                   {"candidates", &to.trees.candidates_per_family},
                                                   {"min-support", &to.trees.min_support},
                                                   {"max-depth", &to.trees.max_depth}}) {
      if (const Status s = get(name, *field); !s.isOk()) return reportError(kCmd, s);
    }
    auto seed = p.getInt("train-seed");
    if (!seed.isOk()) return reportError(kCmd, seed.status());
    to.trees.seed = static_cast<std::uint64_t>(std::max(0, *seed));
    to.threads = *threads;
    to.show_progress = !p.flagSet("quiet");
    std::fprintf(stderr, "training on %zu images...\n", data->num_images);
    auto trained = trainForest(*data, to);
    if (!trained.isOk()) return reportError(kCmd, trained.status());
    forest = std::make_shared<const RandomForest>(std::move(*trained));
    std::fprintf(stderr, "trained in %.1f s\n", clock.elapsedS());
    if (p.has("save-model")) {
      if (const Status s = saveForest(*forest, p.get("save-model")); !s.isOk())
        return reportError(kCmd, s);
    }
  }
  const ClassTable& classes = forest->classes();
  if (classes.size() != test->classTable()->size()) {
    return reportError(kCmd, invalidArgumentError("the test set's class table (" +
                                                  std::to_string(test->classTable()->size()) +
                                                  " classes) differs from the model's (" +
                                                  std::to_string(classes.size()) + ")"));
  }

  // --- the maps ------------------------------------------------------------
  std::vector<Variant> variants;
  for (const std::string& text : split(p.get("variants"), ',')) {
    auto v = parseVariant(std::string(trim(text)));
    if (!v.isOk()) return reportError(kCmd, v.status());
    variants.push_back(*v);
  }
  if (variants.empty()) return reportError(kCmd, invalidArgumentError("--variants: none given"));
  auto voxel = p.getDouble("voxel-size");
  if (!voxel.isOk()) return reportError(kCmd, voxel.status());
  auto noise_seed = p.getInt("noise-seed");
  if (!noise_seed.isOk()) return reportError(kCmd, noise_seed.status());
  auto max_range = p.getDouble("max-range");
  if (!max_range.isOk()) return reportError(kCmd, max_range.status());
  // The fast labeller is bit-identical to the reference at stride 1.
  FastLabellerOptions lo;
  lo.threads = *threads;
  auto labeller = FastLabeller::create(forest, lo);
  if (!labeller.isOk()) return reportError(kCmd, labeller.status());
  const auto shared_labeller = std::make_shared<const FastLabeller>(std::move(*labeller));
  // One mapper per variant; the first one's labelling is fused into all.
  std::vector<Mapper> mappers;
  auto mapOptions = [&](const Variant& v) {
    MapOptions mo;
    mo.voxel_size_m = *voxel;
    mo.max_range_m = static_cast<float>(*max_range);
    mo.update_rule = v.rule;
    mo.observation_mode = v.model;
    mo.evidence_cap = v.evidence_cap;
    mo.voxel_prior = v.voxel_prior;
    mo.free_space = p.flagSet("free-space");
    return mo;
  };
  for (const Variant& v : variants) {
    auto map = SemanticMap::create(mapOptions(v), classes, ModelInfo{"forest", "eval3d"});
    if (!map.isOk()) return reportError(kCmd, map.status());
    mappers.emplace_back(std::move(*map), shared_labeller);
  }

  // Object confidence: --calibration, or MODEL.calib beside the model.
  auto calibration = loadCalibrationOption(p, p.has("model") ? p.get("model") : std::string());
  if (!calibration.isOk()) return reportError(kCmd, calibration.status());
  const ObjectCalibration* cal = *calibration ? &**calibration : nullptr;
  auto qopt = readObjectQueryOptions(p);
  if (!qopt.isOk()) return reportError(kCmd, qopt.status());
  auto conf = readConfidenceOptions(p);
  if (!conf.isOk()) return reportError(kCmd, conf.status());
  auto match_options = readObjectMatchOptions(p);
  if (!match_options.isOk()) return reportError(kCmd, match_options.status());
  const bool object_eval = p.flagSet("object-eval");
  TruthObjectOptions truth_options;
  truth_options.cell_m = *voxel;
  std::optional<TruthObjectAccumulator> truth;
  std::optional<ClassId> where_class;
  if (p.has("where")) {
    where_class = classes.find(p.get("where"));
    if (!where_class)
      return reportError(kCmd, invalidArgumentError("--where: no class '" + p.get("where") + "'"));
  }
  if (where_class || object_eval) truth.emplace(truth_options);

  std::vector<cv::Mat> labels_2d(test->size());
  double label_ms = 0.0, fuse_ms = 0.0;
  ProgressReporter progress("eval3d: fusing", test->size(), "frames", progressOptions(p));
  for (std::size_t i = 0; i < test->size(); ++i) {
    auto frame = test->read(i);
    if (!frame.isOk()) return reportError(kCmd, frame.status());
    Stopwatch t;
    auto labelling = mappers.front().label(*frame);
    if (!labelling.isOk()) return reportError(kCmd, labelling.status());
    label_ms += t.elapsedMs();
    labels_2d[i] = labelling->labels.clone();
    t.reset();
    for (std::size_t m = 0; m < mappers.size(); ++m) {
      RgbdFrame noisy = *frame;
      noisy.T_W_C =
          noisyPose(*frame->T_W_C, variants[m], i, static_cast<std::uint64_t>(*noise_seed));
      if (const Status s = mappers[m].fuse(noisy, *labelling); !s.isOk())
        return reportError(kCmd, s);
    }
    fuse_ms += t.elapsedMs();
    if (truth) truth->add(*frame);
    progress.update(i + 1);
  }
  progress.finish();

  std::vector<MapIndex> indexes;
  for (const Mapper& mapper : mappers) indexes.push_back(MapIndex::build(mapper.map()));

  // "Where is the <class>" on the first map, and for the objects shown, what
  // the labelled pixels that land in their voxels really are (the truth
  // projected with the poses the map was fused with), how many frames and
  // pixels saw them, from what range, and what the 2D forest said there.
  std::vector<MapObject> found;
  std::vector<std::vector<std::uint32_t>> found_voxels;
  std::size_t shown = 0;
  struct Diagnosis {
    std::vector<std::uint64_t> truth;   ///< per class, then one slot for unlabelled
    std::vector<std::uint64_t> forest;  ///< 2D labels, same layout
    std::uint64_t pixels = 0;
    std::size_t frames = 0;
    std::int64_t last_frame = -1;
    double range_sum_m = 0.0;
    double range_min_m = std::numeric_limits<double>::infinity();
    double range_max_m = 0.0;
  };
  std::vector<Diagnosis> diagnoses;
  std::vector<std::int32_t> shown_object_of;  // per voxel of the first map: shown object or -1
  if (where_class) {
    auto scored = scoredObjects(indexes.front(), *where_class, *qopt, cal, *conf);
    if (!scored.isOk()) return reportError(kCmd, scored.status());
    found = std::move(scored->objects);
    found_voxels = std::move(scored->voxels);
    auto show = p.getInt("where-show");
    if (!show.isOk()) return reportError(kCmd, show.status());
    shown = std::min<std::size_t>(found.size(), static_cast<std::size_t>(std::max(0, *show)));
    diagnoses.resize(shown);
    for (Diagnosis& d : diagnoses) {
      d.truth.assign(classes.size() + 1, 0);
      d.forest.assign(classes.size() + 1, 0);
    }
    shown_object_of.assign(indexes.front().size(), -1);
    for (std::size_t k = 0; k < shown; ++k) {
      for (const std::uint32_t v : found_voxels[k])
        shown_object_of[v] = static_cast<std::int32_t>(k);
    }
  }
  auto diagnose = [&](const RgbdFrame& frame, const cv::Mat& labels_2d_frame,
                      const Eigen::Isometry3d& T_W_C, std::size_t frame_index) {
    if (shown == 0) return;
    const auto slot = [&](std::uint16_t label) {
      return label < classes.size() ? static_cast<std::size_t>(label)
                                    : static_cast<std::size_t>(classes.size());
    };
    for (int v = 0; v < frame.depth_m.rows; ++v) {
      for (int u = 0; u < frame.depth_m.cols; ++u) {
        const float d = frame.depth_m.at<float>(v, u);
        if (!(d > 0.0f)) continue;
        const std::int32_t voxel =
            indexes.front().findPoint(T_W_C * frame.camera.backProject(u, v, d));
        if (voxel < 0) continue;
        const std::int32_t k = shown_object_of[static_cast<std::size_t>(voxel)];
        if (k < 0) continue;
        Diagnosis& g = diagnoses[static_cast<std::size_t>(k)];
        ++g.truth[slot(frame.labels.at<std::uint16_t>(v, u))];
        ++g.forest[slot(labels_2d_frame.at<std::uint16_t>(v, u))];
        ++g.pixels;
        g.range_sum_m += d;
        g.range_min_m = std::min<double>(g.range_min_m, d);
        g.range_max_m = std::max<double>(g.range_max_m, d);
        if (g.last_frame != static_cast<std::int64_t>(frame_index)) {
          g.last_frame = static_cast<std::int64_t>(frame_index);
          ++g.frames;
        }
      }
    }
  };
  std::vector<PairedEvaluation> evals(mappers.size(), PairedEvaluation(classes.size()));
  double bp_ms = 0.0;
  std::size_t bp_views = 0;
  for (std::size_t i = 0; i < test->size(); ++i) {
    auto frame = test->read(i);
    if (!frame.isOk()) return reportError(kCmd, frame.status());
    for (std::size_t m = 0; m < mappers.size(); ++m) {
      Stopwatch t;
      const Eigen::Isometry3d T =
          noisyPose(*frame->T_W_C, variants[m], i, static_cast<std::uint64_t>(*noise_seed));
      auto bp = backProject(indexes[m], frame->camera, T, frame->depth_m);
      if (!bp.isOk()) return reportError(kCmd, bp.status());
      bp_ms += t.elapsedMs();
      ++bp_views;
      if (m == 0) diagnose(*frame, labels_2d[i], T, i);
      if (const Status s =
              evals[m].accumulate(frame->labels, labels_2d[i], bp->labels, test->frameName(i));
          !s.isOk()) {
        return reportError(kCmd, s);
      }
    }
  }

  std::printf("test: %s (%zu frames), model: %s, voxel %.3f m, max range %.2f m%s\n",
              test->path().c_str(), test->size(),
              p.has("model") ? p.get("model").c_str() : "trained here", *voxel, *max_range,
              p.flagSet("free-space") ? ", free space on" : "");
  std::printf(
      "per frame: labelling %.1f ms, fusing all %zu maps %.1f ms, back-projection %.2f ms\n\n",
      label_ms / static_cast<double>(test->size()), mappers.size(),
      fuse_ms / static_cast<double>(test->size()),
      bp_ms / static_cast<double>(std::max<std::size_t>(1, bp_views)));
  for (std::size_t m = 0; m < mappers.size(); ++m) {
    std::printf("%s\n", sideBySide(evals[m], classes,
                                   "== variant " + variants[m].name + " (" +
                                       std::to_string(indexes[m].size()) + " occupied voxels)")
                            .c_str());
  }
  std::printf("summary (mean accuracy w/o background, with background; common pixels):\n");
  for (std::size_t m = 0; m < mappers.size(); ++m) {
    const SegmentationReport a = computeReport(evals[m].commonA(), classes);
    const SegmentationReport b = computeReport(evals[m].commonB(), classes);
    std::printf("  %-28s 2D %5.1f %5.1f  3D %5.1f %5.1f  gain %+5.1f %+5.1f\n",
                variants[m].name.c_str(), 100 * a.without_background.accuracy,
                100 * a.with_background.accuracy, 100 * b.without_background.accuracy,
                100 * b.with_background.accuracy,
                100 * (b.without_background.accuracy - a.without_background.accuracy),
                100 * (b.with_background.accuracy - a.with_background.accuracy));
  }

  if (where_class) {
    auto count = p.getInt("where-count");
    if (!count.isOk()) return reportError(kCmd, count.status());
    std::vector<TruthObject> truths = truth->objects(*where_class);
    if (truths.size() > static_cast<std::size_t>(std::max(1, *count)))
      truths.resize(static_cast<std::size_t>(std::max(1, *count)));
    std::printf("\nwhere is the %s (map of variant %s): %zu objects%s\n", p.get("where").c_str(),
                variants.front().name.c_str(), found.size(),
                cal == nullptr ? ""
                : conf->all    ? ", ranked by confidence (all shown)"
                               : ", ranked by confidence, those below --min-confidence dropped");
    if (cal == nullptr) std::printf("  %s\n", kNoCalibrationNote);
    for (std::size_t k = 0; k < truths.size(); ++k) {
      std::printf("  truth %zu: centroid (%.3f, %.3f, %.3f), %zu label voxels\n", k + 1,
                  truths[k].centroid_W.x(), truths[k].centroid_W.y(), truths[k].centroid_W.z(),
                  truths[k].cells.size());
    }
    auto className = [&](std::size_t slot) {
      return slot < static_cast<std::size_t>(classes.size())
                 ? classes.name(static_cast<ClassId>(slot))
                 : std::string("unlabelled");
    };
    auto histogram = [&](const std::vector<std::uint64_t>& h, std::uint64_t total) {
      std::string out;
      for (std::size_t c = 0; c < h.size(); ++c) {
        if (h[c] == 0) continue;
        char part[64];
        std::snprintf(part, sizeof(part), "%s%s %.0f%%", out.empty() ? "" : ", ",
                      className(c).c_str(),
                      100.0 * static_cast<double>(h[c]) /
                          static_cast<double>(std::max<std::uint64_t>(1, total)));
        out += part;
      }
      return out;
    };
    for (std::size_t k = 0; k < shown; ++k) {
      const MapObject& o = found[k];
      double best = std::numeric_limits<double>::infinity();
      std::size_t best_truth = 0;
      for (std::size_t t = 0; t < truths.size(); ++t) {
        const double d = (truths[t].centroid_W - o.centroid_W).norm();
        if (d < best) {
          best = d;
          best_truth = t + 1;
        }
      }
      const Eigen::Vector3d size = o.box_W.sizes();
      std::printf(
          "  #%zu centroid (%.3f, %.3f, %.3f) box %.2f x %.2f x %.2f m (principal %.2f x %.2f x "
          "%.2f), "
          "voxels %zu, %s, mean belief %.2f, mean margin %.2f, score %.1f -> truth %zu at %.1f "
          "cm\n",
          k + 1, o.centroid_W.x(), o.centroid_W.y(), o.centroid_W.z(), size.x(), size.y(), size.z(),
          o.principal_extents_m.x(), o.principal_extents_m.y(), o.principal_extents_m.z(),
          o.voxel_count, confidenceText(o).c_str(), o.mean_belief, o.mean_margin, o.score,
          best_truth, 100.0 * best);
      const Diagnosis& g = diagnoses[k];
      std::printf(
          "      seen by %zu frames, %llu pixels (%.0f per voxel, %llu fused observations), range "
          "%.2f-%.2f m "
          "(mean %.2f)\n      true labels: %s\n      2D forest: %s\n",
          g.frames, static_cast<unsigned long long>(g.pixels),
          static_cast<double>(g.pixels) /
              static_cast<double>(std::max<std::size_t>(1, o.voxel_count)),
          static_cast<unsigned long long>(o.observations), g.pixels > 0 ? g.range_min_m : 0.0,
          g.range_max_m, g.pixels > 0 ? g.range_sum_m / static_cast<double>(g.pixels) : 0.0,
          histogram(g.truth, g.pixels).c_str(), histogram(g.forest, g.pixels).c_str());
    }
    // The goal as a line a script can check: the first `count` objects are
    // the `count` true objects, each within 5 cm, in some order.
    std::vector<double> matched(truths.size(), std::numeric_limits<double>::infinity());
    for (std::size_t k = 0; k < std::min(found.size(), truths.size()); ++k) {
      for (std::size_t t = 0; t < truths.size(); ++t) {
        matched[t] = std::min(matched[t], (truths[t].centroid_W - found[k].centroid_W).norm());
      }
    }
    bool met = found.size() >= truths.size();
    for (std::size_t t = 0; t < truths.size(); ++t) {
      std::printf("  truth %zu: nearest of the first %zu objects at %.1f cm\n", t + 1,
                  truths.size(), 100.0 * matched[t]);
      met = met && matched[t] <= 0.05;
    }
    std::printf("  goal (the first %zu objects are the %zu true ones, each within 5 cm): %s\n",
                truths.size(), truths.size(), met ? "met" : "not met");
    if (cal != nullptr) {
      std::size_t others = 0;
      for (std::size_t k = truths.size(); k < found.size(); ++k)
        others += *found[k].confidence >= conf->min_confidence ? 1 : 0;
      std::printf(
          "  objects beyond the first %zu with confidence >= %.2f: %zu; calibrated goal "
          "(and none of those): %s\n",
          truths.size(), conf->min_confidence, others, met && others == 0 ? "met" : "not met");
    }
  }

  if (object_eval) {
    // Object level: the first map, then every further --synth-seed scene
    // fused with the first variant's options.
    auto class_ids = readObjectClasses(p, classes);
    if (!class_ids.isOk()) return reportError(kCmd, class_ids.status());
    ObjectEvaluation oe(classes, conf->min_confidence);
    auto addScene = [&](const MapIndex& index, const TruthObjectAccumulator& t) -> Status {
      SEMMAP_ASSIGN_OR_RETURN(std::vector<ClassSceneObjects> per_class,
                              sceneObjects(index, t, *class_ids, *qopt, cal, *match_options));
      for (const ClassSceneObjects& c : per_class)
        oe.add(c.class_id, c.scored.predicted, c.match, c.truth.size());
      return okStatus();
    };
    if (const Status s = addScene(indexes.front(), *truth); !s.isOk()) return reportError(kCmd, s);
    std::size_t scenes = 1;
    if (p.has("synth-seed")) {
      auto seeds = parseSeeds(p.get("synth-seed"), "--synth-seed");
      auto so = synthOptions(p);
      for (std::size_t k = 1; k < seeds->size(); ++k) {
        auto seq = synth::makeSequence(*so, (*seeds)[k]);
        if (!seq.isOk()) return reportError(kCmd, seq.status());
        const auto source = synth::makeFrameSource(std::move(*seq));
        auto scene = fuseScene(*source, shared_labeller, mapOptions(variants.front()), classes,
                               truth_options, progressOptions(p));
        if (!scene.isOk()) return reportError(kCmd, scene.status());
        if (const Status s = addScene(MapIndex::build(scene->mapper->map()), scene->truth);
            !s.isOk())
          return reportError(kCmd, s);
        ++scenes;
      }
    }
    std::printf(
        "\nobject-level evaluation (map of variant %s, %zu scene%s; %s; matched within "
        "%.2f m and %.0f %% overlap):\n%s",
        variants.front().name.c_str(), scenes, scenes == 1 ? "" : "s",
        cal == nullptr ? "no calibration, confidence = mean belief" : "calibrated confidence",
        match_options->max_distance_m, 100.0 * match_options->min_overlap, oe.toText().c_str());
  }

  if (p.has("out-dir")) {
    const std::string dir = p.get("out-dir");
    for (std::size_t m = 0; m < mappers.size(); ++m) {
      std::string name = variants[m].name;
      std::replace(name.begin(), name.end(), ':', '_');
      const std::string json =
          "{\"variant\": \"" + variants[m].name +
          "\",\n\"2d\": " + reportToJson(computeReport(evals[m].commonA(), classes), "2D") +
          ",\n\"3d\": " + reportToJson(computeReport(evals[m].commonB(), classes), "3D") + "}\n";
      if (const Status s = writeTextFile(dir + "/eval3d-" + name + ".json", json); !s.isOk()) {
        return reportError(kCmd, s);
      }
    }
    if (const Status s = writePly(indexes.front(), dir + "/map.ply"); !s.isOk())
      return reportError(kCmd, s);
    if (const Status s = mappers.front().map().save(dir + "/map.smap"); !s.isOk())
      return reportError(kCmd, s);
    // Every variant's map, so queries can be compared across fusion rules
    // without fusing again.
    for (std::size_t m = 0; m < mappers.size(); ++m) {
      std::string name = variants[m].name;
      std::replace(name.begin(), name.end(), ':', '_');
      if (const Status s = mappers[m].map().save(dir + "/map-" + name + ".smap"); !s.isOk())
        return reportError(kCmd, s);
    }
    if (where_class) {
      if (const Status s = writeObjectsJson(found, classes, *voxel, dir + "/objects.json");
          !s.isOk()) {
        return reportError(kCmd, s);
      }
    }
    if (const Status s = writeTopDownPng(indexes.front(), found, dir + "/topdown.png"); !s.isOk()) {
      return reportError(kCmd, s);
    }
  }
  return kExitOk;
}

static CommandRegistration reg(
    {"eval3d", "2D forest vs 3D fused map labels on the same pixels (SPEC §6), per fusion variant",
     &runEval3d});

}  // namespace
}  // namespace semmap::cli
