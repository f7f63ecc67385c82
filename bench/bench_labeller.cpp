// Soft-labelling speed on 640×480 frames (issues 5 and 14): the fast
// labeller at stride 1 and 2 on 1 and 2 threads, the per-frame
// preprocessing, the whole frame from an RgbdFrame (preprocessing +
// labelling, the service's label stage) and the reference labeller.
//
// Frames: the 7-Scenes kitchen (../shared/data/7scenes-redkitchen beside the
// checkout, or $SEMMAP_SHARED_DATA) when present, otherwise rendered
// synthetic tabletop frames.
//
// Models: $SEMMAP_BENCH_MODELS as "name=path[,name=path...]". Without it,
// the forest the service streams with: the documented kitchen recipe
// (`semmap train --frames 0:499 --families depth --min-support 100
// --threshold-pixels 2`, ~15.7 k nodes, depth 20), trained here from the
// labelled kitchen frames when they are present (about 6 minutes on two
// cores; the result is cached as bench_labeller-kitchen-recipe.forest
// beside this binary, or in $SEMMAP_BENCH_CACHE, and retrained when the
// file is missing), or else a random forest of the same node count and
// depth.
//
// Besides the times, each row reports per frame: `minflt` (minor page
// faults of the process, getrusage) and `cpu_ms` (process CPU time, all
// threads).
//
//   bench_labeller --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Report medians: the machine is a noisy shared 2-vCPU box.
//
// Forests with geometric features (issue 23) are timed on the same frames
// preprocessed with their geometry planes; the frame/ rows include that
// preprocessing (normals, curvature, height with the floor estimated per
// frame), which is where those families cost.

#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "../tests/common/forest/random_forest_gen.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/forest/forest_io.h"
#include "semmap/forest/forest_labeller.h"
#include "semmap/forest/forest_trainer.h"
#include "semmap/synth/sequence.h"

namespace {

using namespace semmap;

struct Fixture {
  std::string frame_source;
  std::vector<RgbdFrame> frames;
  std::vector<FeatureImage> images;
  std::vector<std::pair<std::string, std::shared_ptr<const RandomForest>>> models;
};

[[noreturn]] void die(const std::string& message) {
  std::fprintf(stderr, "bench_labeller: %s\n", message.c_str());
  std::exit(2);
}

std::filesystem::path sharedData() {
  if (const char* env = std::getenv("SEMMAP_SHARED_DATA")) return env;
  return std::filesystem::path(SEMMAP_SOURCE_DIR) / ".." / "shared" / "data";
}

constexpr int kNumFrames = 8;

void loadFrames(Fixture& f) {
  const std::filesystem::path kitchen = sharedData() / "7scenes-redkitchen";
  if (std::filesystem::exists(kitchen)) {
    DatasetOptions options;
    // Spread over the sequence: different views, different depth coverage.
    auto selection = FrameSelection::parse("0,125,250,375,500,625,750,875");
    if (!selection.isOk()) die(selection.status().toString());
    options.frames = *selection;
    auto source = openDataset(kitchen.string(), options);
    if (!source.isOk()) die(source.status().toString());
    for (std::size_t i = 0; i < (*source)->size(); ++i) {
      auto frame = (*source)->read(i);
      if (!frame.isOk()) die(frame.status().toString());
      f.frames.push_back(std::move(frame).value());
    }
    f.frame_source = "7scenes-redkitchen";
  } else {
    synth::SequenceOptions options;
    auto sequence = synth::makeSequence(options, 7);
    if (!sequence.isOk()) die(sequence.status().toString());
    for (int i = 0; i < kNumFrames && static_cast<std::size_t>(i) < sequence->size(); ++i) {
      auto frame = sequence->render(static_cast<std::size_t>(i) * (sequence->size() / kNumFrames));
      if (!frame.isOk()) die(frame.status().toString());
      f.frames.push_back(std::move(frame).value());
    }
    f.frame_source = "synthetic (seed 7)";
  }
  for (const RgbdFrame& frame : f.frames) {
    auto image = FeatureImage::create(frame);
    if (!image.isOk()) die(image.status().toString());
    f.images.push_back(std::move(image).value());
  }
}

// The forest the service streams with (docs/labelling.md, "Speed and
// quality"): the kitchen recipe on frames 0–499.
constexpr const char* kRecipeName = "kitchen-recipe";
constexpr const char* kRecipeFrames = "0:499";

TrainOptions recipeOptions() {
  TrainOptions o;
  o.features.families = FeatureFamilies::kDepth;
  o.trees.min_support = 100;
  o.trees.threshold_sample_pixels = 2;
  o.threads = 0;
  o.show_progress = false;
  return o;
}

std::filesystem::path g_binary_dir;

// The recipe forest, trained from the labelled kitchen frames (cached beside
// the binary so repeated runs do not train again); null without the labels.
std::shared_ptr<const RandomForest> recipeForest(std::string* origin) {
  const std::filesystem::path kitchen = sharedData() / "7scenes-redkitchen";
  const std::filesystem::path labels = sharedData() / "7scenes-redkitchen-labels";
  if (!std::filesystem::exists(kitchen) || !std::filesystem::exists(labels)) return nullptr;
  const char* cache_env = std::getenv("SEMMAP_BENCH_CACHE");
  const std::filesystem::path cache =
      (cache_env != nullptr ? std::filesystem::path(cache_env) : g_binary_dir) /
      "bench_labeller-kitchen-recipe.forest";
  if (std::filesystem::exists(cache)) {
    auto forest = loadForest(cache.string());
    if (!forest.isOk()) die(forest.status().toString() + " (delete it to retrain)");
    *origin =
        "trained on kitchen frames " + std::string(kRecipeFrames) + ", cached in " + cache.string();
    return *forest;
  }
  DatasetOptions options;
  auto selection = FrameSelection::parse(kRecipeFrames);
  if (!selection.isOk()) die(selection.status().toString());
  options.frames = *selection;
  options.labels_dir = labels.string();
  auto source = openDataset(kitchen.string(), options);
  if (!source.isOk()) die(source.status().toString());
  auto data = trainingDataFromSources({source->get()});
  if (!data.isOk()) die(data.status().toString());
  std::fprintf(stderr, "bench_labeller: training the kitchen recipe forest on frames %s...\n",
               kRecipeFrames);
  auto forest = trainForest(*data, recipeOptions());
  if (!forest.isOk()) die(forest.status().toString());
  std::fprintf(stderr, "bench_labeller: trained in %.1f s, cached in %s\n",
               forest->trainingStats().training_time_s, cache.string().c_str());
  if (const Status s = saveForest(*forest, cache.string()); !s.isOk()) {
    std::fprintf(stderr, "bench_labeller: not cached: %s\n", s.toString().c_str());
  }
  *origin = "trained on kitchen frames " + std::string(kRecipeFrames) + " in this run";
  return std::make_shared<const RandomForest>(std::move(forest).value());
}

void loadModels(Fixture& f) {
  if (const char* env = std::getenv("SEMMAP_BENCH_MODELS")) {
    std::string list = env;
    std::size_t start = 0;
    while (start < list.size()) {
      const std::size_t end = std::min(list.find(',', start), list.size());
      const std::string item = list.substr(start, end - start);
      start = end + 1;
      const std::size_t eq = item.find('=');
      if (eq == std::string::npos)
        die("SEMMAP_BENCH_MODELS: expected name=path, got '" + item + "'");
      auto forest = loadForest(item.substr(eq + 1));
      if (!forest.isOk()) die(forest.status().toString());
      f.models.emplace_back(item.substr(0, eq), *forest);
    }
    return;
  }
  std::string origin;
  if (auto forest = recipeForest(&origin)) {
    f.models.emplace_back(kRecipeName, std::move(forest));
    benchmark::AddCustomContext("model origin", origin);
    return;
  }
  // Without the labelled frames: a random forest of the recipe's shape, 3
  // trees of depth 20 and about 15.7 k nodes. A leaf chance of 0.28 per
  // node above the depth limit gives that size on average, with a wide
  // spread, so the seed of 1..16 whose forest comes closest is used.
  constexpr std::size_t kRecipeNodes = 15669;
  std::vector<const FeatureImage*> samples;
  for (const FeatureImage& image : f.images) samples.push_back(&image);
  std::optional<RandomForest> best;
  std::size_t best_gap = 0;
  for (std::uint64_t seed = 1; seed <= 16; ++seed) {
    testing::RandomForestSpec spec;
    spec.num_trees = 3;
    spec.max_depth = 20;
    spec.leaf_probability = 0.28;
    spec.seed = seed;
    auto forest = testing::makeRandomForest(spec, samples);
    if (!forest.isOk()) die(forest.status().toString());
    std::size_t nodes = 0;
    for (const DecisionTree& t : forest->trees()) nodes += t.nodes.size();
    const std::size_t gap = nodes > kRecipeNodes ? nodes - kRecipeNodes : kRecipeNodes - nodes;
    if (!best || gap < best_gap) {
      best = std::move(forest).value();
      best_gap = gap;
    }
  }
  f.models.emplace_back("random-recipe-shape",
                        std::make_shared<const RandomForest>(std::move(*best)));
}

// Minor page faults and CPU time of the whole process (all threads), per
// benchmark iteration.
class ProcessUsage {
 public:
  ProcessUsage() : start_(now()) {}
  void report(benchmark::State& state) const {
    const Sample end = now();
    state.counters["minflt"] = benchmark::Counter(static_cast<double>(end.minflt - start_.minflt),
                                                  benchmark::Counter::kAvgIterations);
    state.counters["cpu_ms"] =
        benchmark::Counter(1e3 * (end.cpu_s - start_.cpu_s), benchmark::Counter::kAvgIterations);
  }

 private:
  struct Sample {
    long minflt = 0;
    double cpu_s = 0.0;
  };
  static Sample now() {
    rusage r{};
    getrusage(RUSAGE_SELF, &r);
    auto seconds = [](const timeval& t) {
      return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
    };
    return {r.ru_minflt, seconds(r.ru_utime) + seconds(r.ru_stime)};
  }
  Sample start_;
};

std::string describe(const RandomForest& forest) {
  std::size_t nodes = 0;
  std::size_t kinds[kNumFeatureKinds] = {};
  int depth = 0;
  for (const DecisionTree& t : forest.trees()) {
    nodes += t.nodes.size();
    depth = std::max(depth, t.depth());
    for (const ForestNode& n : t.nodes)
      if (!n.isLeaf()) ++kinds[static_cast<int>(n.feature.kind)];
  }
  std::string text = std::to_string(forest.numTrees()) + " trees, " + std::to_string(nodes) +
                     " nodes, max depth " + std::to_string(depth) + ", split kinds";
  for (int k = 0; k < kNumFeatureKinds; ++k) {
    text +=
        " " + std::string(toString(static_cast<FeatureKind>(k))) + " " + std::to_string(kinds[k]);
  }
  return text;
}

// The fixture's feature images, or for a forest with geometric features
// (issue 23) the same frames preprocessed with its geometry planes.
std::vector<FeatureImage> imagesFor(const Fixture* f, const RandomForest& forest) {
  std::vector<FeatureImage> images;
  if (forest.geometryPlanes() == 0) return f->images;
  for (const RgbdFrame& frame : f->frames) {
    auto image = FeatureImage::create(frame, forest.geometrySpec());
    if (!image.isOk()) die(image.status().toString());
    images.push_back(std::move(image).value());
  }
  return images;
}

void labelBench(benchmark::State& state, const Fixture* f,
                std::shared_ptr<const RandomForest> forest, int stride, int threads, SimdPath simd,
                GatherPath gather) {
  FastLabellerOptions options;
  options.stride = stride;
  options.threads = threads;
  options.simd = simd;
  options.gather = gather;
  const std::vector<FeatureImage> images = imagesFor(f, *forest);
  auto labeller = FastLabeller::create(std::move(forest), options);
  if (!labeller.isOk()) die(labeller.status().toString());
  // One call before timing fills the labeller's buffer pool, as the first
  // frame of a stream does.
  labeller->recycle(labeller->label(images[0]));
  std::size_t i = 0;
  const ProcessUsage usage;
  for (auto _ : state) {
    ClassProbabilityImage out = labeller->label(images[i++ % images.size()]);
    benchmark::DoNotOptimize(out.probabilities.data());
    labeller->recycle(std::move(out));  // as a stream does: the next frame reuses the buffers
  }
  usage.report(state);
  state.SetLabel(FastLabeller::simdTargetName(simd));
}

void frameBench(benchmark::State& state, const Fixture* f,
                std::shared_ptr<const RandomForest> forest, int stride, int threads) {
  FastLabellerOptions options;
  options.stride = stride;
  options.threads = threads;
  auto labeller = FastLabeller::create(std::move(forest), options);
  if (!labeller.isOk()) die(labeller.status().toString());
  if (auto first = labeller->label(f->frames[0]); first.isOk()) {
    labeller->recycle(std::move(first).value());  // fills the pool, as a stream's first frame
  }
  std::size_t i = 0;
  const ProcessUsage usage;
  for (auto _ : state) {
    auto out = labeller->label(f->frames[i++ % f->frames.size()]);
    if (!out.isOk()) die(out.status().toString());
    benchmark::DoNotOptimize(out->probabilities.data());
    labeller->recycle(std::move(out).value());
  }
  usage.report(state);
  state.SetLabel(FastLabeller::simdTargetName());
}

void referenceBench(benchmark::State& state, const Fixture* f,
                    std::shared_ptr<const RandomForest> forest, int threads) {
  LabellerOptions options;
  options.threads = threads;
  const std::vector<FeatureImage> images = imagesFor(f, *forest);
  const ForestLabeller labeller(std::move(forest), options);
  std::size_t i = 0;
  const ProcessUsage usage;
  for (auto _ : state) {
    ClassProbabilityImage out = labeller.label(images[i++ % images.size()]);
    benchmark::DoNotOptimize(out.probabilities.data());
  }
  usage.report(state);
}

void preprocessBench(benchmark::State& state, const Fixture* f) {
  std::size_t i = 0;
  const ProcessUsage usage;
  for (auto _ : state) {
    auto image = FeatureImage::create(f->frames[i++ % f->frames.size()]);
    benchmark::DoNotOptimize(image);
  }
  usage.report(state);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  g_binary_dir = std::filesystem::absolute(argv[0]).parent_path();
  static Fixture fixture;
  loadFrames(fixture);
  loadModels(fixture);
  benchmark::AddCustomContext("frames", fixture.frame_source + ", " +
                                            std::to_string(fixture.images.size()) + " of " +
                                            std::to_string(fixture.images[0].width()) + "x" +
                                            std::to_string(fixture.images[0].height()));
  benchmark::AddCustomContext("simd_target", FastLabeller::simdTargetName());
  for (const auto& [name, forest] : fixture.models) {
    benchmark::AddCustomContext("model " + name, describe(*forest));
  }
  const Fixture* f = &fixture;
  benchmark::RegisterBenchmark("preprocess/feature_image", preprocessBench, f)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  for (const auto& [name, forest] : fixture.models) {
    for (int stride : {1, 2, 3, 4}) {
      for (int threads : {1, 2}) {
        const std::string id = "label/" + name + "/stride:" + std::to_string(stride) +
                               "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark(id.c_str(), labelBench, f, forest, stride, threads,
                                     SimdPath::kAuto, GatherPath::kAuto)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
      }
    }
    benchmark::RegisterBenchmark(("label/" + name + "/stride:1/threads:1/baseline").c_str(),
                                 labelBench, f, forest, 1, 1, SimdPath::kBaseline,
                                 GatherPath::kAuto)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    // Both ways of reading the probes (kAuto picks one per CPU).
    for (const auto& [gather, suffix] : {std::pair{GatherPath::kHardware, "gather"},
                                         std::pair{GatherPath::kScalarLoads, "loads"}}) {
      benchmark::RegisterBenchmark(("label/" + name + "/stride:1/threads:1/" + suffix).c_str(),
                                   labelBench, f, forest, 1, 1, SimdPath::kAuto, gather)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    }
    // The service's label stage: preprocessing + labelling from an RgbdFrame.
    for (int stride : {1, 2, 3, 4}) {
      for (int threads : {1, 2}) {
        const std::string id = "frame/" + name + "/stride:" + std::to_string(stride) +
                               "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark(id.c_str(), frameBench, f, forest, stride, threads)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
      }
    }
    benchmark::RegisterBenchmark(("reference/" + name + "/threads:2").c_str(), referenceBench, f,
                                 forest, 2)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
