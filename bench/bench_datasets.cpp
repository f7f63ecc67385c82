// Dataset I/O: TUM write and read of 640x480 labelled frames, and reads of
// the shared real sets (7-Scenes with labels, OSD) on 1 and 2 threads.
// Run: bench_datasets --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <unistd.h>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

#include <benchmark/benchmark.h>

#include "semmap/core/parallel.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/datasets/tum_writer.h"

namespace semmap {
namespace {
namespace fs = std::filesystem;

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr int kSequenceFrames = 8;

// A frame with smooth structure plus sensor-like noise, so PNG sizes and
// decode costs resemble real data (a constant image compresses to nothing).
RgbdFrame makeBenchFrame(int index) {
  std::mt19937 rng(static_cast<unsigned>(index));
  std::normal_distribution<float> noise(0.0f, 0.004f);
  RgbdFrame f =
      RgbdFrame::allocate(PinholeCamera::create(kWidth, kHeight, 525, 525, 319.5, 239.5).value());
  f.name = std::to_string(index);
  f.timestamp_s = 1.0 + index / 30.0;
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) {
      const int object = ((r / 60) * 7 + (c / 80) + index) % 5;
      f.color.at<cv::Vec3b>(r, c) =
          cv::Vec3b(static_cast<uchar>((c + index) % 256), static_cast<uchar>(r % 256),
                    static_cast<uchar>(40 * object + (rng() & 15)));
      f.depth_m.at<float>(r, c) =
          (r * c) % 97 == 0 ? 0.0f : 0.8f + 0.003f * r + 0.1f * object + noise(rng);
      f.labels.at<std::uint16_t>(r, c) = static_cast<std::uint16_t>(object);
      f.instances.at<std::uint16_t>(r, c) =
          static_cast<std::uint16_t>(object == 0 ? 0 : object + 1);
    }
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.01 * index, 0, 0);
  f.T_W_C = T;
  return f;
}

ClassTable benchClasses() {
  return ClassTable::create({{0, "background", {128, 128, 128}},
                             {1, "table", {1, 2, 3}},
                             {2, "chair", {4, 5, 6}},
                             {3, "mug", {7, 8, 9}},
                             {4, "floor", {10, 11, 12}}})
      .value();
}

fs::path benchDir(const std::string& name) {
  return fs::temp_directory_path() / ("semmap-bench-" + std::to_string(::getpid()) + "-" + name);
}

// One synthetic TUM sequence per process, written on first use.
const std::string& syntheticSequence() {
  static const std::string dir = [] {
    const fs::path path = benchDir("tum");
    auto writer = TumWriter::open(path.string(), benchClasses(), true);
    for (int i = 0; i < kSequenceFrames; ++i) (void)(*writer)->write(makeBenchFrame(i));
    (void)(*writer)->close();
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(benchDir("tum"), ec);
    });
    return path.string();
  }();
  return dir;
}

std::string sharedData(const std::string& set) {
  if (const char* env = std::getenv("SEMMAP_SHARED_DATA")) return (fs::path(env) / set).string();
  return (fs::path(SEMMAP_SOURCE_DIR).parent_path() / "shared" / "data" / set).string();
}

void BM_TumWrite(benchmark::State& state) {
  const fs::path dir = benchDir("write");
  const RgbdFrame frame = makeBenchFrame(0);
  auto writer = TumWriter::open(dir.string(), benchClasses(), true);
  if (!writer.isOk()) {
    state.SkipWithError(writer.status().toString().c_str());
    return;
  }
  RgbdFrame f = frame;
  int i = 0;
  for (auto _ : state) {
    f.timestamp_s = 1.0 + (i++) / 30.0;
    Status s = (*writer)->write(f);
    if (!s.isOk()) state.SkipWithError(s.toString().c_str());
  }
  (void)(*writer)->close();
  std::error_code ec;
  fs::remove_all(dir, ec);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TumWrite)->Unit(benchmark::kMillisecond);

// Reads frames of `source` on `threads` threads; items = frames.
void readFrames(benchmark::State& state, const FrameSource& source, std::size_t count) {
  const int threads = static_cast<int>(state.range(0));
  count = std::min(count, source.size());
  for (auto _ : state) {
    std::atomic<int> failures{0};
    parallelFor(0, count, threads, [&](std::size_t i, int) {
      auto f = source.read(i);
      if (!f.isOk()) failures.fetch_add(1);
      benchmark::DoNotOptimize(f);
    });
    if (failures.load() > 0) state.SkipWithError("a frame failed to read");
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(count));
}

void BM_TumRead(benchmark::State& state) {
  auto source = openDataset(syntheticSequence());
  if (!source.isOk()) {
    state.SkipWithError(source.status().toString().c_str());
    return;
  }
  readFrames(state, **source, kSequenceFrames);
}
BENCHMARK(BM_TumRead)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SevenScenesRead(benchmark::State& state) {
  DatasetOptions options;
  options.frames = FrameSelection::parse("0:7").value();
  auto source = openDataset(sharedData("7scenes-redkitchen"), options);
  if (!source.isOk()) {
    state.SkipWithError(("no shared data: " + source.status().toString()).c_str());
    return;
  }
  readFrames(state, **source, 8);
}
BENCHMARK(BM_SevenScenesRead)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_OsdRead(benchmark::State& state) {
  DatasetOptions options;
  options.frames = FrameSelection::parse("0:7").value();
  auto source = openDataset(sharedData("osd"), options);
  if (!source.isOk()) {
    state.SkipWithError(("no shared data: " + source.status().toString()).c_str());
    return;
  }
  readFrames(state, **source, 8);
}
BENCHMARK(BM_OsdRead)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SevenScenesOpen(benchmark::State& state) {
  for (auto _ : state) {
    auto source = openDataset(sharedData("7scenes-redkitchen"));
    if (!source.isOk()) {
      state.SkipWithError(("no shared data: " + source.status().toString()).c_str());
      return;
    }
    benchmark::DoNotOptimize(source);
  }
}
BENCHMARK(BM_SevenScenesOpen)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace semmap

BENCHMARK_MAIN();
