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
#include <string>
#include <vector>

#include "cli/cli_util.h"
#include "cli/forest_cli.h"
#include "cli/object_query_cli.h"
#include "cli/object_scene_cli.h"
#include "cli/paired_table.h"
#include "semmap/core/timer.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/eval/fusion_variant.h"
#include "semmap/eval/object_provenance.h"
#include "semmap/eval/pose_noise.h"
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

/// Every option of `semmap eval3d`, with its default.
ArgParser eval3dParser() {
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
  p.option("families", "F",
           "feature families when training (both, color, depth or a comma list with normal, "
           "world-normal, height, curvature)",
           "both");
  addFloorOptions(p);
  p.option("data", "DIR", "labelled, posed test sequence (TUM or frame-NNNNNN layout)");
  p.option("frames", "SEL", "frames of --data to fuse and evaluate (default: all)");
  p.option("labels", "DIR",
           "label folder for frame-NNNNNN datasets (default: <data>-labels if present)");
  p.option("synth-seed", "LIST",
           "test on the synthetic scene with this seed instead of --data (more seeds: extra "
           "scenes of --object-eval)");
  addSynthOptions(p);
  p.option("variants", "LIST",
           "map variants rule:model[:pose_mm:pose_deg][:cap=K][:prior=uniform|labeller] (rule "
           "proper|thesis, model "
           "independent|average; cap and prior default to the map's)",
           "proper:average,proper:independent,thesis:average,thesis:independent");
  addFusedMapOptions(p);
  p.flag("free-space", "clear free space along rays while fusing");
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
  return p;
}

/// One run of `semmap eval3d`: each step a method, called in order by
/// run(), each filling the members the later steps read. Any error ends
/// the run; run()'s caller reports it.
class Eval3d {
 public:
  explicit Eval3d(const ArgParser& p) : p_(p) {}

  Status run() {
    // Before the long part, so a bad folder fails in a second, not after
    // the fusion.
    if (p_.has("out-dir")) SEMMAP_RETURN_IF_ERROR(ensureDirectory(p_.get("out-dir")));
    SEMMAP_ASSIGN_OR_RETURN(threads_, p_.getInt("threads"));
    SEMMAP_RETURN_IF_ERROR(openTestSequence());
    SEMMAP_RETURN_IF_ERROR(loadOrTrainForest());
    SEMMAP_RETURN_IF_ERROR(makeMaps());
    SEMMAP_RETURN_IF_ERROR(readObjectOptions());
    SEMMAP_RETURN_IF_ERROR(labelAndFuse());
    for (const Mapper& mapper : mappers_) indexes_.push_back(MapIndex::build(mapper.map()));
    SEMMAP_RETURN_IF_ERROR(findWhereObjects());
    SEMMAP_RETURN_IF_ERROR(backProjectAndCompare());
    printTables();
    if (where_class_) SEMMAP_RETURN_IF_ERROR(printWhere());
    if (object_eval_) SEMMAP_RETURN_IF_ERROR(evaluateObjects());
    if (p_.has("out-dir")) SEMMAP_RETURN_IF_ERROR(writeOutputs(p_.get("out-dir")));
    return okStatus();
  }

 private:
  /// --synth-seed's first scene, or --data: labelled and posed.
  Status openTestSequence() {
    if (p_.has("synth-seed")) {
      SEMMAP_ASSIGN_OR_RETURN(const std::vector<std::uint64_t> seeds,
                              parseSeeds(p_.get("synth-seed"), "--synth-seed"));
      SEMMAP_ASSIGN_OR_RETURN(const synth::SequenceOptions so, synthOptions(p_));
      SEMMAP_ASSIGN_OR_RETURN(auto seq, synth::makeSequence(so, seeds.front()));
      test_ = synth::makeFrameSource(std::move(seq));
    } else if (p_.has("data")) {
      SEMMAP_ASSIGN_OR_RETURN(test_, openSelectedDataset(p_, "data", "frames"));
    } else {
      return invalidArgumentError("--data or --synth-seed: a test sequence is required");
    }
    if (test_->size() == 0) return invalidArgumentError("the test sequence has no frames");
    if (!test_->classTable()) return invalidArgumentError(test_->path() + ": no labels");
    if (!test_->hasPoses()) return invalidArgumentError(test_->path() + ": no poses");
    return okStatus();
  }

  /// --model, else a forest trained on --train-synth-seeds or --train-data;
  /// its class table must be the test sequence's.
  Status loadOrTrainForest() {
    if (p_.has("model")) {
      SEMMAP_ASSIGN_OR_RETURN(forest_, loadForest(p_.get("model")));
    } else {
      SEMMAP_RETURN_IF_ERROR(trainForestHere());
    }
    const ClassTable& classes = forest_->classes();
    if (classes.size() != test_->classTable()->size()) {
      return invalidArgumentError(
          "the test set's class table (" + std::to_string(test_->classTable()->size()) +
          " classes) differs from the model's (" + std::to_string(classes.size()) + ")");
    }
    return okStatus();
  }

  Status trainForestHere() {
    Stopwatch clock;
    std::vector<std::unique_ptr<FrameSource>> train_sources;
    if (p_.has("train-synth-seeds")) {
      SEMMAP_RETURN_IF_ERROR(appendSynthSources(p_, "train-synth-seeds", train_sources));
    } else if (p_.has("train-data")) {
      SEMMAP_ASSIGN_OR_RETURN(auto src, openSelectedDataset(p_, "train-data", "train-frames"));
      train_sources.push_back(std::move(src));
    } else {
      return invalidArgumentError("--model, --train-data or --train-synth-seeds is required");
    }
    std::vector<const FrameSource*> raw;
    for (const auto& s : train_sources) raw.push_back(s.get());
    SEMMAP_ASSIGN_OR_RETURN(const TrainingData data, trainingDataFromSources(raw));
    TrainOptions to;
    SEMMAP_RETURN_IF_ERROR(readTreeSizeOptions(p_, to.trees));
    SEMMAP_ASSIGN_OR_RETURN(const int seed, p_.getInt("train-seed"));
    to.trees.seed = static_cast<std::uint64_t>(std::max(0, seed));
    SEMMAP_ASSIGN_OR_RETURN(to.features.families, parseFeatureFamilies(p_.get("families")));
    SEMMAP_ASSIGN_OR_RETURN(to.floor, readFloorOptions(p_));
    to.threads = threads_;
    to.show_progress = !p_.flagSet("quiet");
    std::fprintf(stderr, "training on %zu images...\n", data.num_images);
    SEMMAP_ASSIGN_OR_RETURN(RandomForest trained, trainForest(data, to));
    forest_ = std::make_shared<const RandomForest>(std::move(trained));
    std::fprintf(stderr, "trained in %.1f s\n", clock.elapsedS());
    if (p_.has("save-model")) SEMMAP_RETURN_IF_ERROR(saveForest(*forest_, p_.get("save-model")));
    return okStatus();
  }

  MapOptions mapOptions(const FusionVariant& v) const {
    MapOptions mo;
    mo.voxel_size_m = voxel_m_;
    mo.max_range_m = static_cast<float>(max_range_m_);
    mo.free_space = p_.flagSet("free-space");
    return v.applyTo(mo);
  }

  /// One mapper per --variants entry, all sharing one labeller.
  Status makeMaps() {
    SEMMAP_ASSIGN_OR_RETURN(variants_, parseFusionVariants(p_.get("variants")));
    SEMMAP_ASSIGN_OR_RETURN(voxel_m_, p_.getDouble("voxel-size"));
    SEMMAP_ASSIGN_OR_RETURN(const int noise_seed, p_.getInt("noise-seed"));
    noise_seed_ = static_cast<std::uint64_t>(noise_seed);
    SEMMAP_ASSIGN_OR_RETURN(max_range_m_, p_.getDouble("max-range"));
    // The fast labeller is bit-identical to the reference at stride 1.
    FastLabellerOptions lo;
    lo.threads = threads_;
    SEMMAP_ASSIGN_OR_RETURN(lo.floor, readFloorOptions(p_));
    SEMMAP_ASSIGN_OR_RETURN(FastLabeller labeller, FastLabeller::create(forest_, lo));
    labeller_ = std::make_shared<const FastLabeller>(std::move(labeller));
    for (const FusionVariant& v : variants_) {
      SEMMAP_ASSIGN_OR_RETURN(
          SemanticMap map,
          SemanticMap::create(mapOptions(v), forest_->classes(), ModelInfo{"forest", "eval3d"}));
      mappers_.emplace_back(std::move(map), labeller_);
    }
    return okStatus();
  }

  /// Object confidence (--calibration, or MODEL.calib beside the model),
  /// the query and match options, --where and --object-eval.
  Status readObjectOptions() {
    SEMMAP_ASSIGN_OR_RETURN(calibration_,
                            loadCalibrationOption(p_, p_.has("model") ? p_.get("model") : ""));
    SEMMAP_ASSIGN_OR_RETURN(qopt_, readObjectQueryOptions(p_));
    SEMMAP_ASSIGN_OR_RETURN(conf_, readConfidenceOptions(p_));
    SEMMAP_ASSIGN_OR_RETURN(match_options_, readObjectMatchOptions(p_));
    object_eval_ = p_.flagSet("object-eval");
    truth_options_.cell_m = voxel_m_;
    if (p_.has("where")) {
      where_class_ = forest_->classes().find(p_.get("where"));
      if (!where_class_) return invalidArgumentError("--where: no class '" + p_.get("where") + "'");
    }
    if (where_class_ || object_eval_) truth_.emplace(truth_options_);
    return okStatus();
  }

  const ObjectCalibration* calibration() const { return calibration_ ? &*calibration_ : nullptr; }

  /// The frame as the map of variant m believes it was posed.
  Eigen::Isometry3d believedPose(const RgbdFrame& frame, std::size_t m, std::size_t i) const {
    return perturbPose(*frame.T_W_C, variants_[m].pose_noise, i, noise_seed_);
  }

  /// Labels every test frame once (2D) and fuses that labelling into every
  /// variant's map with the variant's pose noise.
  Status labelAndFuse() {
    labels_2d_.resize(test_->size());
    ProgressReporter progress("eval3d: fusing", test_->size(), "frames", progressOptions(p_));
    for (std::size_t i = 0; i < test_->size(); ++i) {
      SEMMAP_ASSIGN_OR_RETURN(const RgbdFrame frame, test_->read(i));
      Stopwatch t;
      SEMMAP_ASSIGN_OR_RETURN(const ClassProbabilityImage labelling, mappers_.front().label(frame));
      label_ms_ += t.elapsedMs();
      labels_2d_[i] = labelling.labels.clone();
      t.reset();
      for (std::size_t m = 0; m < mappers_.size(); ++m) {
        RgbdFrame noisy = frame;
        noisy.T_W_C = believedPose(frame, m, i);
        SEMMAP_RETURN_IF_ERROR(mappers_[m].fuse(noisy, labelling));
      }
      fuse_ms_ += t.elapsedMs();
      if (truth_) truth_->add(frame);
      progress.update(i + 1);
    }
    progress.finish();
    return okStatus();
  }

  /// "Where is the <class>" on the first map, and for the --where-show
  /// objects shown, where their pixels come from (filled while comparing).
  Status findWhereObjects() {
    if (!where_class_) return okStatus();
    SEMMAP_ASSIGN_OR_RETURN(ScoredObjects scored, scoredObjects(indexes_.front(), *where_class_,
                                                                qopt_, calibration(), conf_));
    found_ = std::move(scored.objects);
    SEMMAP_ASSIGN_OR_RETURN(const int show, p_.getInt("where-show"));
    const std::size_t shown =
        std::min<std::size_t>(found_.size(), static_cast<std::size_t>(std::max(0, show)));
    scored.voxels.resize(shown);
    provenance_.emplace(indexes_.front(), scored.voxels, forest_->classes().size());
    return okStatus();
  }

  /// Back-projects every map into every test frame (with the pose it was
  /// fused with) and pairs its labels with the 2D labels.
  Status backProjectAndCompare() {
    const std::size_t num_classes = static_cast<std::size_t>(forest_->classes().size());
    evals_.assign(mappers_.size(), PairedEvaluation(static_cast<int>(num_classes)));
    for (std::size_t i = 0; i < test_->size(); ++i) {
      SEMMAP_ASSIGN_OR_RETURN(const RgbdFrame frame, test_->read(i));
      for (std::size_t m = 0; m < mappers_.size(); ++m) {
        Stopwatch t;
        const Eigen::Isometry3d T = believedPose(frame, m, i);
        SEMMAP_ASSIGN_OR_RETURN(const BackProjection bp,
                                backProject(indexes_[m], frame.camera, T, frame.depth_m));
        bp_ms_ += t.elapsedMs();
        ++bp_views_;
        if (m == 0 && provenance_) provenance_->add(frame, labels_2d_[i], T, i);
        SEMMAP_RETURN_IF_ERROR(
            evals_[m].accumulate(frame.labels, labels_2d_[i], bp.labels, test_->frameName(i)));
      }
    }
    return okStatus();
  }

  /// The run's header, the side-by-side table per variant and the summary.
  void printTables() const {
    const ClassTable& classes = forest_->classes();
    std::printf("test: %s (%zu frames), model: %s, voxel %.3f m, max range %.2f m%s\n",
                test_->path().c_str(), test_->size(),
                p_.has("model") ? p_.get("model").c_str() : "trained here", voxel_m_, max_range_m_,
                p_.flagSet("free-space") ? ", free space on" : "");
    std::printf(
        "per frame: labelling %.1f ms, fusing all %zu maps %.1f ms, back-projection %.2f ms\n\n",
        label_ms_ / static_cast<double>(test_->size()), mappers_.size(),
        fuse_ms_ / static_cast<double>(test_->size()),
        bp_ms_ / static_cast<double>(std::max<std::size_t>(1, bp_views_)));
    for (std::size_t m = 0; m < mappers_.size(); ++m) {
      std::printf("== variant %s (%zu occupied voxels)\n%s\n", variants_[m].name.c_str(),
                  indexes_[m].size(), pairedTable(evals_[m], classes, "3D fused (%)").c_str());
    }
    std::printf("summary (mean accuracy w/o background, with background; common pixels):\n");
    for (std::size_t m = 0; m < mappers_.size(); ++m) {
      const SegmentationReport a = computeReport(evals_[m].commonA(), classes);
      const SegmentationReport b = computeReport(evals_[m].commonB(), classes);
      std::printf("  %-28s 2D %5.1f %5.1f  3D %5.1f %5.1f  gain %+5.1f %+5.1f\n",
                  variants_[m].name.c_str(), 100 * a.without_background.accuracy,
                  100 * a.with_background.accuracy, 100 * b.without_background.accuracy,
                  100 * b.with_background.accuracy,
                  100 * (b.without_background.accuracy - a.without_background.accuracy),
                  100 * (b.with_background.accuracy - a.with_background.accuracy));
    }
  }

  /// "c1 60%, c2 40%" over the slots of an ObjectPixelStats histogram.
  std::string histogramText(const std::vector<std::uint64_t>& h, std::uint64_t total) const {
    const ClassTable& classes = forest_->classes();
    std::string out;
    for (std::size_t c = 0; c < h.size(); ++c) {
      if (h[c] == 0) continue;
      const std::string name = c < static_cast<std::size_t>(classes.size())
                                   ? classes.name(static_cast<ClassId>(c))
                                   : std::string("unlabelled");
      char part[64];
      std::snprintf(part, sizeof(part), "%s%s %.0f%%", out.empty() ? "" : ", ", name.c_str(),
                    100.0 * static_cast<double>(h[c]) /
                        static_cast<double>(std::max<std::uint64_t>(1, total)));
      out += part;
    }
    return out;
  }

  /// One shown object: its geometry and confidence, the nearest truth, and
  /// where its pixels came from.
  void printShownObject(std::size_t k, const std::vector<TruthObject>& truths) const {
    const MapObject& o = found_[k];
    const auto [nearest, best] = nearestTruth(truths, o.centroid_W);
    const std::size_t best_truth = nearest < truths.size() ? nearest + 1 : 0;
    const Eigen::Vector3d size = o.box_W.sizes();
    std::printf(
        "  #%zu centroid (%.3f, %.3f, %.3f) box %.2f x %.2f x %.2f m (principal %.2f x %.2f x "
        "%.2f), "
        "voxels %zu, %s, mean belief %.2f, mean margin %.2f, score %.1f -> truth %zu at %.1f "
        "cm\n",
        k + 1, o.centroid_W.x(), o.centroid_W.y(), o.centroid_W.z(), size.x(), size.y(), size.z(),
        o.principal_extents_m.x(), o.principal_extents_m.y(), o.principal_extents_m.z(),
        o.voxel_count, confidenceText(o).c_str(), o.mean_belief, o.mean_margin, o.score, best_truth,
        100.0 * best);
    const ObjectPixelStats& g = provenance_->stats(k);
    std::printf(
        "      seen by %zu frames, %llu pixels (%.0f per voxel, %llu fused observations), range "
        "%.2f-%.2f m "
        "(mean %.2f)\n      true labels: %s\n      2D forest: %s\n",
        g.frames, static_cast<unsigned long long>(g.pixels),
        static_cast<double>(g.pixels) /
            static_cast<double>(std::max<std::size_t>(1, o.voxel_count)),
        static_cast<unsigned long long>(o.observations), g.minRangeM(), g.range_max_m,
        g.meanRangeM(), histogramText(g.truth, g.pixels).c_str(),
        histogramText(g.forest, g.pixels).c_str());
  }

  /// --where: the objects found, the true ones, and the goal as a line a
  /// script can check.
  Status printWhere() const {
    SEMMAP_ASSIGN_OR_RETURN(const int count, p_.getInt("where-count"));
    std::vector<TruthObject> truths = truth_->objects(*where_class_);
    if (truths.size() > static_cast<std::size_t>(std::max(1, count)))
      truths.resize(static_cast<std::size_t>(std::max(1, count)));
    const ObjectCalibration* cal = calibration();
    std::printf("\nwhere is the %s (map of variant %s): %zu objects%s\n", p_.get("where").c_str(),
                variants_.front().name.c_str(), found_.size(),
                cal == nullptr ? ""
                : conf_.all    ? ", ranked by confidence (all shown)"
                               : ", ranked by confidence, those below --min-confidence dropped");
    if (cal == nullptr) std::printf("  %s\n", kNoCalibrationNote);
    for (std::size_t k = 0; k < truths.size(); ++k) {
      std::printf("  truth %zu: centroid (%.3f, %.3f, %.3f), %zu label voxels\n", k + 1,
                  truths[k].centroid_W.x(), truths[k].centroid_W.y(), truths[k].centroid_W.z(),
                  truths[k].cells.size());
    }
    for (std::size_t k = 0; k < provenance_->size(); ++k) printShownObject(k, truths);
    // The goal: the first `count` objects are the `count` true objects, each
    // within 5 cm, in some order.
    const std::vector<double> matched = nearestOfFirstFound(truths, found_);
    bool met = found_.size() >= truths.size();
    for (std::size_t t = 0; t < truths.size(); ++t) {
      std::printf("  truth %zu: nearest of the first %zu objects at %.1f cm\n", t + 1,
                  truths.size(), 100.0 * matched[t]);
      met = met && matched[t] <= 0.05;
    }
    std::printf("  goal (the first %zu objects are the %zu true ones, each within 5 cm): %s\n",
                truths.size(), truths.size(), met ? "met" : "not met");
    if (cal != nullptr) {
      std::size_t others = 0;
      for (std::size_t k = truths.size(); k < found_.size(); ++k)
        others += *found_[k].confidence >= conf_.min_confidence ? 1 : 0;
      std::printf(
          "  objects beyond the first %zu with confidence >= %.2f: %zu; calibrated goal "
          "(and none of those): %s\n",
          truths.size(), conf_.min_confidence, others, met && others == 0 ? "met" : "not met");
    }
    return okStatus();
  }

  /// --object-eval: the first map, then every further --synth-seed scene
  /// fused with the first variant's options.
  Status evaluateObjects() const {
    const ClassTable& classes = forest_->classes();
    SEMMAP_ASSIGN_OR_RETURN(const std::vector<ClassId> class_ids, readObjectClasses(p_, classes));
    ObjectEvaluation oe(classes, conf_.min_confidence);
    auto addScene = [&](const MapIndex& index, const TruthObjectAccumulator& t) -> Status {
      SEMMAP_ASSIGN_OR_RETURN(
          std::vector<ClassSceneObjects> per_class,
          sceneObjects(index, t, class_ids, qopt_, calibration(), match_options_));
      for (const ClassSceneObjects& c : per_class)
        oe.add(c.class_id, c.scored.predicted, c.match, c.truth.size());
      return okStatus();
    };
    SEMMAP_RETURN_IF_ERROR(addScene(indexes_.front(), *truth_));
    std::size_t scenes = 1;
    if (p_.has("synth-seed")) {
      // Both parsed once already (openTestSequence).
      const std::vector<std::uint64_t> seeds = *parseSeeds(p_.get("synth-seed"), "--synth-seed");
      const synth::SequenceOptions so = *synthOptions(p_);
      for (std::size_t k = 1; k < seeds.size(); ++k) {
        SEMMAP_ASSIGN_OR_RETURN(auto seq, synth::makeSequence(so, seeds[k]));
        const auto source = synth::makeFrameSource(std::move(seq));
        SEMMAP_ASSIGN_OR_RETURN(const FusedScene scene,
                                fuseScene(*source, labeller_, mapOptions(variants_.front()),
                                          classes, truth_options_, progressOptions(p_)));
        SEMMAP_RETURN_IF_ERROR(addScene(MapIndex::build(scene.mapper->map()), scene.truth));
        ++scenes;
      }
    }
    std::printf(
        "\nobject-level evaluation (map of variant %s, %zu scene%s; %s; matched within "
        "%.2f m and %.0f %% overlap):\n%s",
        variants_.front().name.c_str(), scenes, scenes == 1 ? "" : "s",
        calibration() == nullptr ? "no calibration, confidence = mean belief"
                                 : "calibrated confidence",
        match_options_.max_distance_m, 100.0 * match_options_.min_overlap, oe.toText().c_str());
    return okStatus();
  }

  /// --out-dir: per-variant tables (JSON) and maps, the first map's PLY,
  /// objects and top-down PNG.
  Status writeOutputs(const std::string& dir) const {
    const ClassTable& classes = forest_->classes();
    auto fileName = [](std::string name) {
      std::replace(name.begin(), name.end(), ':', '_');
      return name;
    };
    for (std::size_t m = 0; m < mappers_.size(); ++m) {
      const std::string json =
          "{\"variant\": \"" + variants_[m].name +
          "\",\n\"2d\": " + reportToJson(computeReport(evals_[m].commonA(), classes), "2D") +
          ",\n\"3d\": " + reportToJson(computeReport(evals_[m].commonB(), classes), "3D") + "}\n";
      SEMMAP_RETURN_IF_ERROR(
          writeTextFile(dir + "/eval3d-" + fileName(variants_[m].name) + ".json", json));
    }
    SEMMAP_RETURN_IF_ERROR(writePly(indexes_.front(), dir + "/map.ply"));
    SEMMAP_RETURN_IF_ERROR(mappers_.front().map().save(dir + "/map.smap"));
    // Every variant's map, so queries can be compared across fusion rules
    // without fusing again.
    for (std::size_t m = 0; m < mappers_.size(); ++m) {
      SEMMAP_RETURN_IF_ERROR(
          mappers_[m].map().save(dir + "/map-" + fileName(variants_[m].name) + ".smap"));
    }
    if (where_class_) {
      SEMMAP_RETURN_IF_ERROR(writeObjectsJson(found_, classes, voxel_m_, dir + "/objects.json"));
    }
    return writeTopDownPng(indexes_.front(), found_, dir + "/topdown.png");
  }

  const ArgParser& p_;
  int threads_ = 0;
  // Inputs.
  std::unique_ptr<FrameSource> test_;
  std::shared_ptr<const RandomForest> forest_;
  std::shared_ptr<const FastLabeller> labeller_;
  // The maps, one per variant.
  std::vector<FusionVariant> variants_;
  double voxel_m_ = 0.0;
  double max_range_m_ = 0.0;
  std::uint64_t noise_seed_ = 0;
  std::vector<Mapper> mappers_;
  std::vector<MapIndex> indexes_;
  // Object options.
  std::optional<ObjectCalibration> calibration_;
  ObjectQueryOptions qopt_;
  ConfidenceOptions conf_;
  ObjectMatchOptions match_options_;
  bool object_eval_ = false;
  TruthObjectOptions truth_options_;
  std::optional<TruthObjectAccumulator> truth_;
  std::optional<ClassId> where_class_;
  std::vector<MapObject> found_;
  std::optional<ObjectProvenance> provenance_;
  // Results.
  std::vector<cv::Mat> labels_2d_;
  double label_ms_ = 0.0, fuse_ms_ = 0.0, bp_ms_ = 0.0;
  std::size_t bp_views_ = 0;
  std::vector<PairedEvaluation> evals_;
};

int runEval3d(const std::vector<std::string>& args) {
  ArgParser p = eval3dParser();
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (const Status s = Eval3d(p).run(); !s.isOk()) return reportError(kCmd, s);
  return kExitOk;
}

static CommandRegistration reg(
    {"eval3d", "2D forest vs 3D fused map labels on the same pixels (SPEC §6), per fusion variant",
     &runEval3d});

}  // namespace
}  // namespace semmap::cli
