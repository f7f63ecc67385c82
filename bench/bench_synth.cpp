// Synthetic frame rendering speed: one 640×480 frame of the default tabletop
// scene (6 objects, orbit pose), with the Kinect noise model and noise-free,
// on 1 and 2 threads. `--benchmark_repetitions=5` gives medians.
#include <benchmark/benchmark.h>

#include "semmap/synth/render.h"
#include "semmap/synth/sequence.h"

namespace {

using namespace semmap::synth;

void renderBench(benchmark::State& state, bool noisy) {
  SequenceOptions options;
  options.trajectory.num_frames = 8;
  options.render.num_threads = static_cast<int>(state.range(0));
  if (!noisy) options.noise = SensorNoise::exact();
  auto sequence = makeSequence(options, 1);
  if (!sequence.isOk()) {
    state.SkipWithError(sequence.status().toString().c_str());
    return;
  }
  std::size_t i = 0;
  for (auto _ : state) {
    auto frame = sequence->render(i++ % sequence->size());
    if (!frame.isOk()) {
      state.SkipWithError(frame.status().toString().c_str());
      return;
    }
    benchmark::DoNotOptimize(frame->depth_m.data);
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_RenderFrame640x480Kinect(benchmark::State& state) {
  renderBench(state, true);
}
void BM_RenderFrame640x480Exact(benchmark::State& state) {
  renderBench(state, false);
}

BENCHMARK(BM_RenderFrame640x480Kinect)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_RenderFrame640x480Exact)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
