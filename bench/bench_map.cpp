// Semantic map integration speed (issue 6): SemanticMap::integrate on the
// first 200 kitchen frames (7-Scenes redkitchen via openDataset; generated
// frames of a synthetic room when ../shared/data is absent) at 2 and 5 cm,
// without and with free space, for both observation models; and, in the same
// run, OctoMap's ColorOcTree endpoint updates (updateNode per point, lazy,
// then updateInnerOccupancy) and insertPointCloud (ray casting) on the same
// points. One thread (and two for SemanticMap's default model: its per-pixel
// stage is parallel; OctoMap's are serial). Each benchmark integrates the whole sequence into a
// fresh map and reports median and p90 milliseconds per frame.
//
// Environment: SEMMAP_SHARED_DATA (the shared data folder),
// SEMMAP_BENCH_FRAMES (default 200), SEMMAP_BENCH_RAYCAST_EVERY (default 10:
// insertPointCloud takes 0.2–1.5 s a frame, so every ray casting row —
// insertPointCloud with and without discretize, and SemanticMap in both
// free-space modes, clear_seen_surface and full_ray_cast — runs on the same
// subset, every 10th frame, from an empty map). full_ray_cast is the
// like-for-like peer of insertPointCloud_discretize (the same rays: one per
// distinct endpoint voxel; tests/common/map/full_ray_cast_test.cpp checks
// the cell states agree).
//
// Memory: every map row reports heap_MB and bytes_per_occupied_voxel under
// one accounting, glibc's mallinfo2() bytes in use before and after a deep
// copy of the finished map (allocator overhead included, integration
// buffers excluded).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <malloc.h>
#include <time.h>

#include <benchmark/benchmark.h>
#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

#include "../tests/common/map/map_test_scene.h"
#include "semmap/core/timer.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/map/semantic_map.h"

namespace semmap {
namespace {

constexpr int kNumClasses = 5;  // the kitchen's: background table chair mug floor
constexpr float kMaxRangeM = 4.0f;

struct BenchFrame {
  RgbdFrame frame;
  ClassProbabilityImage distributions;
  octomap::Pointcloud points_W;
  octomap::point3d origin_W;
};

struct BenchData {
  std::string source;
  std::vector<BenchFrame> frames;
  ClassTable classes;
};

// CPU time of this thread: on a shared, overloaded 2-vCPU box wall time
// also counts the time other processes held the core.
double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

struct FrameTimer {
  Stopwatch wall;
  double cpu_start = threadCpuMs();
  void stop(std::vector<double>& wall_ms, std::vector<double>& cpu_ms) {
    wall_ms.push_back(wall.elapsedMs());
    cpu_ms.push_back(threadCpuMs() - cpu_start);
  }
};

// One memory accounting for every map: glibc's bytes in use (mallinfo2)
// before and after a deep copy of the finished map, so allocator overhead
// counts alike and integration buffers (which a copy does not carry) do not.
std::size_t heapInUse() {
  return mallinfo2().uordblks;
}

template <typename MakeCopy>
std::size_t heapBytesOfCopy(MakeCopy&& make_copy) {
  const std::size_t before = heapInUse();
  auto copy = make_copy();
  const std::size_t after = heapInUse();
  return after > before ? after - before : 0;
}

int envInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && std::atoi(v) > 0 ? std::atoi(v) : fallback;
}

// Labels (kIgnoreLabel where unknown) → soft distributions: 0.7 on the
// label, the rest shared; unlabelled pixels with depth get a uniform one, so
// every valid-depth pixel carries a distribution as the forest's output does.
ClassProbabilityImage distributionsFor(const RgbdFrame& f) {
  ClassProbabilityImage image = ClassProbabilityImage::create(f.width(), f.height(), kNumClasses);
  for (int v = 0; v < f.height(); ++v) {
    for (int u = 0; u < f.width(); ++u) {
      if (!isValidDepth(f.depth_m.at<float>(v, u))) continue;
      const ClassId cls = f.labels.empty() ? kIgnoreLabel : f.labels.at<std::uint16_t>(v, u);
      float* p = image.pixel(u, v);
      for (int c = 0; c < kNumClasses; ++c) {
        p[c] =
            cls < kNumClasses ? (c == cls ? 0.7f : 0.3f / (kNumClasses - 1)) : 1.0f / kNumClasses;
      }
      image.setPrediction(u, v);
    }
  }
  return image;
}

void addPoints(BenchFrame& bf) {
  const RgbdFrame& f = bf.frame;
  const Eigen::Isometry3d& T = *f.T_W_C;
  bf.origin_W = octomap::point3d(static_cast<float>(T.translation().x()),
                                 static_cast<float>(T.translation().y()),
                                 static_cast<float>(T.translation().z()));
  for (int v = 0; v < f.height(); ++v) {
    for (int u = 0; u < f.width(); ++u) {
      const float d = f.depth_m.at<float>(v, u);
      if (!isValidDepth(d) || d < MapOptions::kDefaultMinRangeM || d > kMaxRangeM) continue;
      const Eigen::Vector3d p = T * f.camera.backProject(u, v, d);
      bf.points_W.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                            static_cast<float>(p.z()));
    }
  }
}

std::vector<RgbdFrame> kitchenFrames(int count, std::string& source) {
  std::filesystem::path dir;
  if (const char* env = std::getenv("SEMMAP_SHARED_DATA"))
    dir = env;
  else
    dir = std::filesystem::path(SEMMAP_SOURCE_DIR) / ".." / "shared" / "data";
  dir /= "7scenes-redkitchen";
  std::vector<RgbdFrame> frames;
  if (!std::filesystem::exists(dir)) return frames;
  DatasetOptions options;
  auto selection = FrameSelection::parse("0:" + std::to_string(count - 1));
  if (!selection.isOk()) return frames;
  options.frames = *selection;
  auto dataset = openDataset(dir.string(), options);
  if (!dataset.isOk()) {
    std::fprintf(stderr, "cannot open %s: %s\n", dir.c_str(), dataset.status().toString().c_str());
    return frames;
  }
  for (std::size_t i = 0; i < (*dataset)->size(); ++i) {
    auto frame = (*dataset)->read(i);
    if (!frame.isOk() || !frame->T_W_C) continue;
    frames.push_back(std::move(frame).value());
  }
  source = dir.string();
  return frames;
}

// A 5 × 4 m room with a table, boxes and a "mug", circled by a camera.
std::vector<RgbdFrame> syntheticFrames(int count) {
  testing::MapScene scene;
  scene.floor_class = 4;
  scene.boxes = {{{-2.5, -2.0, 0.0}, {-2.4, 2.0, 2.5}, 0}, {{2.4, -2.0, 0.0}, {2.5, 2.0, 2.5}, 0},
                 {{-2.5, 1.9, 0.0}, {2.5, 2.0, 2.5}, 0},   {{-2.5, -2.0, 0.0}, {2.5, -1.9, 2.5}, 0},
                 {{-0.6, -0.4, 0.7}, {0.6, 0.4, 0.75}, 1}, {{0.9, 0.5, 0.0}, {1.3, 0.9, 0.9}, 2},
                 {{0.1, 0.0, 0.75}, {0.18, 0.08, 0.85}, 3}};
  const PinholeCamera camera = testing::smallCamera(640, 480, 525.0);
  std::vector<RgbdFrame> frames;
  const auto poses = testing::orbitPoses({0.0, 0.0, 0.6}, 1.8, 0.9, count, 0.0, 1.5 * M_PI);
  for (const auto& T : poses) frames.push_back(testing::renderScene(scene, camera, T).frame);
  return frames;
}

BenchData& data() {
  static BenchData d = [] {
    BenchData out;
    const int count = envInt("SEMMAP_BENCH_FRAMES", 200);
    std::vector<RgbdFrame> frames = kitchenFrames(count, out.source);
    if (frames.empty()) {
      out.source = "synthetic room (no shared data)";
      frames = syntheticFrames(count);
    }
    std::vector<ClassInfo> classes;
    const char* names[kNumClasses] = {"background", "table", "chair", "mug", "floor"};
    for (int c = 0; c < kNumClasses; ++c)
      classes.push_back({static_cast<ClassId>(c), names[c], {0, 0, 0}});
    out.classes = *ClassTable::create(classes);
    for (RgbdFrame& f : frames) {
      BenchFrame bf;
      bf.frame = std::move(f);
      bf.distributions = distributionsFor(bf.frame);
      addPoints(bf);
      out.frames.push_back(std::move(bf));
    }
    std::fprintf(stderr, "bench_map: %zu frames from %s\n", out.frames.size(), out.source.c_str());
    return out;
  }();
  return d;
}

void reportPerFrame(benchmark::State& state, std::vector<double> ms, std::vector<double> cpu_ms) {
  std::sort(ms.begin(), ms.end());
  std::sort(cpu_ms.begin(), cpu_ms.end());
  double total = 0;
  for (double x : ms) total += x;
  state.SetIterationTime(total * 1e-3);
  const auto p90 = [](const std::vector<double>& v) {
    return v[std::min(v.size() - 1, v.size() * 9 / 10)];
  };
  state.counters["median_ms"] = ms[ms.size() / 2];
  state.counters["p90_ms"] = p90(ms);
  state.counters["cpu_median_ms"] = cpu_ms[cpu_ms.size() / 2];
  state.counters["cpu_p90_ms"] = p90(cpu_ms);
  state.counters["frames"] = static_cast<double>(ms.size());
}

// The ray casting frame subset: frames 0, k, 2k, … (k =
// SEMMAP_BENCH_RAYCAST_EVERY, default 10).
std::size_t raycastEvery() {
  return static_cast<std::size_t>(envInt("SEMMAP_BENCH_RAYCAST_EVERY", 10));
}

double meanPoints(const std::vector<BenchFrame>& frames, std::size_t every) {
  double n = 0, k = 0;
  for (std::size_t i = 0; i < frames.size(); i += every, ++k)
    n += static_cast<double>(frames[i].points_W.size());
  return k > 0 ? n / k : 0;
}

void BM_SemanticMap(benchmark::State& state, double res, FreeSpaceMode free_mode,
                    ObservationMode model, int threads,
                    int evidence_cap = MapOptions::kDefaultEvidenceCap) {
  BenchData& d = data();
  MapOptions options;
  options.evidence_cap = evidence_cap;
  options.voxel_size_m = res;
  options.max_range_m = kMaxRangeM;
  const bool free_space = free_mode != FreeSpaceMode::kOff;
  options.free_space = free_space;
  if (free_space) options.free_space_mode = free_mode;
  options.observation_mode = model;
  options.num_threads = threads;
  // Ray casting rows share one frame subset (every k-th frame) with
  // OctoMap's insertPointCloud rows, from an empty map.
  const std::size_t every = free_space ? raycastEvery() : 1;
  for (auto _ : state) {
    auto map = SemanticMap::create(options, d.classes);
    if (!map.isOk()) {
      state.SkipWithError(map.status().toString().c_str());
      return;
    }
    std::vector<double> ms, cpu_ms, keys_ms, tree_ms, free_ms, cells, voxels, update_bytes, rays;
    double free_created = 0;
    for (std::size_t i = 0; i < d.frames.size(); i += every) {
      const BenchFrame& bf = d.frames[i];
      FrameTimer timer;
      IntegrationStats stats;
      const Status s = map->integrate(bf.frame, bf.distributions, &stats);
      timer.stop(ms, cpu_ms);
      keys_ms.push_back(stats.keys_ms);
      tree_ms.push_back(stats.tree_ms);
      free_ms.push_back(stats.free_space_ms);
      cells.push_back(static_cast<double>(stats.free_space_cells));
      rays.push_back(static_cast<double>(stats.free_space_rays));
      free_created += static_cast<double>(stats.free_voxels_created);
      voxels.push_back(static_cast<double>(stats.voxels_updated));
      // The journal's raw input: what a MapFrameUpdate of this frame holds
      // before delta coding and compression.
      update_bytes.push_back(static_cast<double>(
          stats.voxels_updated * (8 + 4 + 2 * (kNumClasses + 3)) + stats.free_space_cells * 8));
      if (!s.isOk()) {
        state.SkipWithError(s.toString().c_str());
        return;
      }
    }
    reportPerFrame(state, ms, cpu_ms);
    const auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    state.counters["keys_median_ms"] = median(keys_ms);
    state.counters["tree_median_ms"] = median(tree_ms);
    state.counters["voxels_per_frame"] = median(voxels);
    state.counters["update_raw_kB_per_frame"] = median(update_bytes) / 1e3;
    if (free_space) {
      state.counters["free_median_ms"] = median(free_ms);
      state.counters["free_cells_per_frame"] = median(cells);
      state.counters["rays_per_frame"] = median(rays);
      state.counters["free_voxels_created"] = free_created;
    }
    state.counters["occupied_voxels"] = static_cast<double>(map->counts().occupied_voxels);
    state.counters["leaf_voxels"] = static_cast<double>(map->counts().leaf_voxels);
    const std::size_t heap = heapBytesOfCopy([&] { return map->clone(); });
    state.counters["heap_MB"] = static_cast<double>(heap) / 1e6;
    state.counters["bytes_per_occupied_voxel"] =
        static_cast<double>(heap) / static_cast<double>(map->counts().occupied_voxels);
    state.counters["estimated_bytes_per_occupied_voxel"] = map->bytesPerOccupiedVoxel();
    state.counters["memory_MB"] = static_cast<double>(map->memoryUsageBytes()) / 1e6;
  }
  state.counters["points_per_frame"] = meanPoints(d.frames, every);
}

void BM_ColorOcTreeEndpoints(benchmark::State& state, double res) {
  BenchData& d = data();
  for (auto _ : state) {
    octomap::ColorOcTree tree(res);
    std::vector<double> ms, cpu_ms;
    for (const BenchFrame& bf : d.frames) {
      FrameTimer timer;
      for (const octomap::point3d& p : bf.points_W) {
        octomap::ColorOcTreeNode* node = tree.updateNode(p, true, /*lazy_eval=*/true);
        if (node != nullptr) node->setColor(200, 100, 50);
      }
      tree.updateInnerOccupancy();
      timer.stop(ms, cpu_ms);
    }
    reportPerFrame(state, ms, cpu_ms);
    state.counters["memory_MB"] = static_cast<double>(tree.memoryUsage()) / 1e6;
    std::size_t occupied = 0;
    for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
      occupied += tree.isNodeOccupied(*it) ? 1 : 0;
    const std::size_t heap =
        heapBytesOfCopy([&] { return std::make_unique<octomap::ColorOcTree>(tree); });
    state.counters["heap_MB"] = static_cast<double>(heap) / 1e6;
    state.counters["occupied_voxels"] = static_cast<double>(occupied);
    state.counters["bytes_per_occupied_voxel"] =
        static_cast<double>(heap) / static_cast<double>(std::max<std::size_t>(occupied, 1));
  }
  state.counters["points_per_frame"] = meanPoints(d.frames, 1);
}

void BM_OcTreeInsertPointCloud(benchmark::State& state, double res, bool discretize) {
  BenchData& d = data();
  const std::size_t every = raycastEvery();
  for (auto _ : state) {
    octomap::OcTree tree(res);
    std::vector<double> ms, cpu_ms;
    for (std::size_t i = 0; i < d.frames.size(); i += every) {
      const BenchFrame& bf = d.frames[i];
      FrameTimer timer;
      tree.insertPointCloud(bf.points_W, bf.origin_W, /*maxrange=*/-1.0, /*lazy_eval=*/false,
                            discretize);
      timer.stop(ms, cpu_ms);
    }
    reportPerFrame(state, ms, cpu_ms);
    std::size_t leaves = 0;
    std::size_t occupied = 0;
    for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
      ++leaves;
      occupied += tree.isNodeOccupied(*it) ? 1 : 0;
    }
    state.counters["leaf_voxels"] = static_cast<double>(leaves);
    state.counters["occupied_voxels"] = static_cast<double>(occupied);
    const std::size_t heap =
        heapBytesOfCopy([&] { return std::make_unique<octomap::OcTree>(tree); });
    state.counters["heap_MB"] = static_cast<double>(heap) / 1e6;
  }
  state.counters["points_per_frame"] = meanPoints(d.frames, every);
}

const char* rowName(FreeSpaceMode mode) {
  switch (mode) {
    case FreeSpaceMode::kOff:
      return "surface";
    case FreeSpaceMode::kClearSeenSurface:
      return "clear_seen_surface";
    case FreeSpaceMode::kFullRayCast:
      return "full_ray_cast";
  }
  return "?";
}

void registerAll() {
  for (const double res : {0.02, 0.05}) {
    const std::string cm = std::to_string(static_cast<int>(res * 100 + 0.5)) + "cm";
    for (const FreeSpaceMode free_mode :
         {FreeSpaceMode::kOff, FreeSpaceMode::kClearSeenSurface, FreeSpaceMode::kFullRayCast}) {
      const bool free_space = free_mode != FreeSpaceMode::kOff;
      for (const ObservationMode model :
           {ObservationMode::kPerFrameAverage, ObservationMode::kIndependent}) {
        // The full mode's cost is the ray casting, the same for both models.
        if (free_mode == FreeSpaceMode::kFullRayCast && model != ObservationMode::kPerFrameAverage)
          continue;
        // Two threads only for the default model: the per-pixel stage is
        // what they share, the same for both models.
        for (const int threads : {1, 2}) {
          if (threads == 2 && model != ObservationMode::kPerFrameAverage) continue;
          if (threads == 2 && free_mode == FreeSpaceMode::kFullRayCast) continue;
          const std::string name = "SemanticMap/" + cm + "/" + rowName(free_mode) + "/" +
                                   std::string(toString(model)) +
                                   "/threads:" + std::to_string(threads);
          benchmark::RegisterBenchmark(name.c_str(), BM_SemanticMap, res, free_mode, model, threads,
                                       MapOptions::kDefaultEvidenceCap)
              ->Iterations(1)
              ->UseManualTime()
              ->Unit(benchmark::kMillisecond);
        }
        // The evidence cap's cost: the same run without it (paired with the
        // row above; only the leaf update differs).
        if (!free_space && model == ObservationMode::kPerFrameAverage) {
          benchmark::RegisterBenchmark(
              ("SemanticMap/" + cm + "/surface/average/no_cap/threads:1").c_str(), BM_SemanticMap,
              res, FreeSpaceMode::kOff, model, 1, 0)
              ->Iterations(1)
              ->UseManualTime()
              ->Unit(benchmark::kMillisecond);
        }
      }
    }
    benchmark::RegisterBenchmark(("ColorOcTree_endpoints/" + cm).c_str(), BM_ColorOcTreeEndpoints,
                                 res)
        ->Iterations(1)
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
    for (const bool discretize : {false, true}) {
      benchmark::RegisterBenchmark(
          ("OcTree_insertPointCloud" + std::string(discretize ? "_discretize" : "") + "/" + cm)
              .c_str(),
          BM_OcTreeInsertPointCloud, res, discretize)
          ->Iterations(1)
          ->UseManualTime()
          ->Unit(benchmark::kMillisecond);
    }
  }
}

}  // namespace
}  // namespace semmap

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  semmap::registerAll();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
