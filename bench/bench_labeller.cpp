// Soft-labelling speed on 640×480 frames (issue 5): the fast labeller at
// stride 1 and 2 on 1 and 2 threads, the per-frame preprocessing, the whole
// frame (preprocessing + labelling) and the reference labeller.
//
// Frames: the 7-Scenes kitchen (../shared/data/7scenes-redkitchen beside the
// checkout, or $SEMMAP_SHARED_DATA) when present, otherwise rendered
// synthetic tabletop frames. Models: $SEMMAP_BENCH_MODELS as
// "name=path[,name=path...]" (see docs/labelling.md for the models the
// figures came from); without it, a random 3-tree depth-20 forest.
//
//   bench_labeller --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Report medians: the machine is a noisy shared 2-vCPU box.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "../tests/common/fastlabel/random_forest_gen.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/forest/forest_io.h"
#include "semmap/forest/forest_labeller.h"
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
  // A stand-in of the default shape: 3 trees, depth 20, a few thousand
  // leaves per tree like a trained one (min support 1000).
  testing::RandomForestSpec spec;
  spec.num_trees = 3;
  spec.max_depth = 20;
  spec.leaf_probability = 0.35;
  spec.seed = 3;
  std::vector<const FeatureImage*> samples;
  for (const FeatureImage& image : f.images) samples.push_back(&image);
  auto forest = testing::makeRandomForest(spec, samples);
  if (!forest.isOk()) die(forest.status().toString());
  f.models.emplace_back("random-3x20",
                        std::make_shared<const RandomForest>(std::move(forest).value()));
}

std::string describe(const RandomForest& forest) {
  std::size_t nodes = 0;
  std::size_t kinds[kNumFeatureKinds] = {0, 0, 0, 0};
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

void labelBench(benchmark::State& state, const Fixture* f,
                std::shared_ptr<const RandomForest> forest, int stride, int threads,
                SimdPath simd) {
  FastLabellerOptions options;
  options.stride = stride;
  options.threads = threads;
  options.simd = simd;
  auto labeller = FastLabeller::create(std::move(forest), options);
  if (!labeller.isOk()) die(labeller.status().toString());
  std::size_t i = 0;
  for (auto _ : state) {
    SoftLabelling out = labeller->label(f->images[i++ % f->images.size()]);
    benchmark::DoNotOptimize(out.probabilities.data());
  }
  state.SetLabel(FastLabeller::simdTargetName(simd));
}

void frameBench(benchmark::State& state, const Fixture* f,
                std::shared_ptr<const RandomForest> forest, int stride, int threads) {
  FastLabellerOptions options;
  options.stride = stride;
  options.threads = threads;
  auto labeller = FastLabeller::create(std::move(forest), options);
  if (!labeller.isOk()) die(labeller.status().toString());
  std::size_t i = 0;
  for (auto _ : state) {
    auto out = labeller->label(f->frames[i++ % f->frames.size()]);
    if (!out.isOk()) die(out.status().toString());
    benchmark::DoNotOptimize(out->probabilities.data());
  }
  state.SetLabel(FastLabeller::simdTargetName());
}

void referenceBench(benchmark::State& state, const Fixture* f,
                    std::shared_ptr<const RandomForest> forest, int threads) {
  LabellerOptions options;
  options.threads = threads;
  const ForestLabeller labeller(std::move(forest), options);
  std::size_t i = 0;
  for (auto _ : state) {
    SoftLabelling out = labeller.label(f->images[i++ % f->images.size()]);
    benchmark::DoNotOptimize(out.probabilities.data());
  }
}

void preprocessBench(benchmark::State& state, const Fixture* f) {
  std::size_t i = 0;
  for (auto _ : state) {
    auto image = FeatureImage::create(f->frames[i++ % f->frames.size()]);
    benchmark::DoNotOptimize(image);
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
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
      ->Unit(benchmark::kMillisecond);
  for (const auto& [name, forest] : fixture.models) {
    for (int stride : {1, 2}) {
      for (int threads : {1, 2}) {
        const std::string id = "label/" + name + "/stride:" + std::to_string(stride) +
                               "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark(id.c_str(), labelBench, f, forest, stride, threads,
                                     SimdPath::kAuto)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
      }
    }
    benchmark::RegisterBenchmark(("label/" + name + "/stride:1/threads:1/baseline").c_str(),
                                 labelBench, f, forest, 1, 1, SimdPath::kBaseline)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("frame/" + name + "/stride:1/threads:2").c_str(), frameBench, f,
                                 forest, 1, 2)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("reference/" + name + "/threads:2").c_str(), referenceBench, f,
                                 forest, 2)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
