// Map views and queries (issue 7): back-projection and rendering of a
// 640×480 view (surfels computed beforehand; their cost is
// BM_BuildIndexWithSurfels1M − BM_BuildIndex1M), object / point / box queries on a map with about
// one million occupied voxels, and the index build they all start from.
//
//   bench_views --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Two maps, built once per process:
//  - "scene": a synthetic tabletop sequence (30 frames, 640×480, Kinect
//    noise) fused at 2 cm from soft ground-truth labels: the realistic case
//    for views.
//  - "big": 40 overlapping downward views of a bumpy 25 × 16 m floor with a
//    grid of class discs, fused at 2 cm: ≈ 1 M occupied voxels, for queries.
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "semmap/core/check.h"
#include "semmap/map/map_index.h"
#include "semmap/map/map_query.h"
#include "semmap/map/map_view.h"
#include "semmap/map/semantic_map.h"
#include "semmap/synth/sequence.h"

namespace semmap {
namespace {

ClassProbabilityImage softTruth(const RgbdFrame& frame, int num_classes) {
  ClassProbabilityImage image =
      ClassProbabilityImage::create(frame.labels.cols, frame.labels.rows, num_classes);
  for (int y = 0; y < frame.labels.rows; ++y) {
    for (int x = 0; x < frame.labels.cols; ++x) {
      const ClassId c = frame.labels.at<std::uint16_t>(y, x);
      if (c == kIgnoreLabel || !(frame.depth_m.at<float>(y, x) > 0.0f)) continue;
      float* p = image.pixel(x, y);
      for (int k = 0; k < num_classes; ++k)
        p[k] = k == c ? 0.8f : 0.2f / static_cast<float>(num_classes - 1);
      image.setPrediction(x, y);
    }
  }
  return image;
}

struct SceneFixture {
  std::vector<RgbdFrame> frames;
  std::unique_ptr<SemanticMap> map;
  std::unique_ptr<MapIndex> index;
};

const SceneFixture& sceneFixture() {
  static const std::unique_ptr<SceneFixture> fixture = [] {
    auto f = std::make_unique<SceneFixture>();
    synth::SequenceOptions options;
    options.trajectory.kind = synth::TrajectoryKind::kHandheld;
    options.trajectory.num_frames = 30;
    auto seq = synth::makeSequence(options, 5);
    SEMMAP_CHECK(seq.isOk()) << seq.status().toString();
    auto frames = synth::renderAll(*seq);
    SEMMAP_CHECK(frames.isOk()) << frames.status().toString();
    f->frames = std::move(*frames);
    auto map = SemanticMap::create(MapOptions{}, synth::classTable());
    SEMMAP_CHECK(map.isOk());
    f->map = std::make_unique<SemanticMap>(std::move(*map));
    for (const RgbdFrame& frame : f->frames) {
      SEMMAP_CHECK(f->map->integrate(frame, softTruth(frame, synth::kNumClasses)).isOk());
    }
    f->index = std::make_unique<MapIndex>(MapIndex::build(*f->map));
    f->index->surfels();  // computed on first use; not part of a render
    std::fprintf(stderr, "scene map: %zu occupied voxels\n", f->index->size());
    return f;
  }();
  return *fixture;
}

struct BigFixture {
  std::unique_ptr<SemanticMap> map;
  std::unique_ptr<MapIndex> index;
};

/// Class of a floor point: discs of radius 0.25 m on a 1 m grid, classes
/// 1..4 in turn; background elsewhere.
int floorClass(double x, double y) {
  const double gx = std::round(x), gy = std::round(y);
  if (std::hypot(x - gx, y - gy) > 0.25) return 0;
  const long cell = static_cast<long>(gx) * 7 + static_cast<long>(gy) * 3;
  return 1 + static_cast<int>(((cell % 4) + 4) % 4);
}

const BigFixture& bigFixture() {
  static const std::unique_ptr<BigFixture> fixture = [] {
    auto f = std::make_unique<BigFixture>();
    MapOptions mo;
    mo.max_range_m = 6.0f;
    auto map = SemanticMap::create(mo, synth::classTable());
    SEMMAP_CHECK(map.isOk());
    f->map = std::make_unique<SemanticMap>(std::move(*map));
    auto camera = synth::kinectCamera(640, 480);
    SEMMAP_CHECK(camera.isOk());
    const double height = 5.2;
    for (int gx = 0; gx < 8; ++gx) {
      for (int gy = 0; gy < 5; ++gy) {
        RgbdFrame frame;
        frame.camera = *camera;
        // Looking straight down (camera z = −world z, x = world x).
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
        T.translation() = Eigen::Vector3d(gx * 3.2, gy * 3.2, height);
        frame.T_W_C = T;
        frame.depth_m = cv::Mat(480, 640, CV_32FC1);
        frame.labels = cv::Mat(480, 640, CV_16UC1);
        for (int v = 0; v < 480; ++v) {
          for (int u = 0; u < 640; ++u) {
            const Eigen::Vector3d ray = camera->rayAtUnitDepth(u, v);
            // First guess on the flat floor, one refinement on the bumps.
            double z = height;
            Eigen::Vector3d p = T * (ray * z);
            const double bump = 0.15 * std::sin(p.x() * 1.3) * std::cos(p.y() * 1.1);
            z = height - bump;
            p = T * (ray * z);
            frame.depth_m.at<float>(v, u) = static_cast<float>(z);
            frame.labels.at<std::uint16_t>(v, u) =
                static_cast<std::uint16_t>(floorClass(p.x(), p.y()));
          }
        }
        SEMMAP_CHECK(f->map->integrate(frame, softTruth(frame, synth::kNumClasses)).isOk());
      }
    }
    f->index = std::make_unique<MapIndex>(MapIndex::build(*f->map));
    f->index->surfels();
    std::fprintf(stderr, "big map: %zu occupied voxels, index %.1f MB\n", f->index->size(),
                 static_cast<double>(f->index->memoryBytes()) / 1e6);
    return f;
  }();
  return *fixture;
}

void BM_BackProject640x480(benchmark::State& state) {
  const SceneFixture& f = sceneFixture();
  BackProjectionOptions options;
  options.threads = static_cast<int>(state.range(0));
  std::size_t i = 0;
  double coverage = 0.0;
  for (auto _ : state) {
    const RgbdFrame& frame = f.frames[i++ % f.frames.size()];
    auto bp = backProject(*f.index, frame.camera, *frame.T_W_C, frame.depth_m, options);
    SEMMAP_CHECK(bp.isOk());
    coverage = bp->coverage();
    benchmark::DoNotOptimize(bp->labels.data);
  }
  state.counters["coverage"] = coverage;
}
BENCHMARK(BM_BackProject640x480)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Render640x480(benchmark::State& state) {
  const SceneFixture& f = sceneFixture();
  ViewRenderOptions options;
  options.threads = static_cast<int>(state.range(0));
  std::size_t i = 0;
  std::size_t drawn = 0;
  for (auto _ : state) {
    const RgbdFrame& frame = f.frames[i++ % f.frames.size()];
    auto view = renderView(*f.index, frame.camera, *frame.T_W_C, options);
    SEMMAP_CHECK(view.isOk());
    drawn = view->voxels_drawn;
    benchmark::DoNotOptimize(view->labels.data);
  }
  state.counters["voxels_drawn"] = static_cast<double>(drawn);
  state.counters["map_voxels"] = static_cast<double>(f.index->size());
}
BENCHMARK(BM_Render640x480)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Render640x480BigMap(benchmark::State& state) {
  const BigFixture& f = bigFixture();
  auto camera = synth::kinectCamera(640, 480);
  SEMMAP_CHECK(camera.isOk());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T.translation() = Eigen::Vector3d(11.0, 6.0, 5.0);
  ViewRenderOptions options;
  options.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto view = renderView(*f.index, *camera, T, options);
    SEMMAP_CHECK(view.isOk());
    benchmark::DoNotOptimize(view->labels.data);
  }
  state.counters["map_voxels"] = static_cast<double>(f.index->size());
}
BENCHMARK(BM_Render640x480BigMap)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_BuildIndex1M(benchmark::State& state) {
  const BigFixture& f = bigFixture();
  for (auto _ : state) {
    MapIndex index = MapIndex::build(*f.map);
    benchmark::DoNotOptimize(index.size());
  }
  state.counters["voxels"] = static_cast<double>(f.index->size());
}
BENCHMARK(BM_BuildIndex1M)->Unit(benchmark::kMillisecond)->UseRealTime();

// The renderer's surfels (mean points, plane fits over 27-neighbourhoods),
// computed on the first render of an index: build + surfels.
void BM_BuildIndexWithSurfels1M(benchmark::State& state) {
  const BigFixture& f = bigFixture();
  for (auto _ : state) {
    MapIndex index = MapIndex::build(*f.map);
    benchmark::DoNotOptimize(index.surfels().data());
  }
  state.counters["voxels"] = static_cast<double>(f.index->size());
}
BENCHMARK(BM_BuildIndexWithSurfels1M)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_FindObjects1M(benchmark::State& state) {
  const BigFixture& f = bigFixture();
  const auto c = static_cast<ClassId>(state.range(0));
  std::size_t found = 0;
  for (auto _ : state) {
    auto objects = findObjects(*f.index, c);
    SEMMAP_CHECK(objects.isOk());
    found = objects->size();
  }
  state.counters["objects"] = static_cast<double>(found);
  state.counters["class_voxels"] = static_cast<double>(f.index->voxelsOfClass(c).size());
}
BENCHMARK(BM_FindObjects1M)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same with every product feature of the query on (margin, core/halo,
// size and thickness priors), as the kitchen's "where is the mug" uses them.
void BM_FindObjectsWithPriors1M(benchmark::State& state) {
  const BigFixture& f = bigFixture();
  const auto c = static_cast<ClassId>(state.range(0));
  ObjectQueryOptions o;
  o.min_margin = 0.1f;
  o.core_belief = 0.8f;
  o.halo_voxels = 3;
  o.max_extent_m = 0.5;
  o.min_thickness_m = 0.04;
  std::size_t found = 0;
  for (auto _ : state) {
    auto objects = findObjects(*f.index, c, o);
    SEMMAP_CHECK(objects.isOk());
    found = objects->size();
  }
  state.counters["objects"] = static_cast<double>(found);
  state.counters["class_voxels"] = static_cast<double>(f.index->voxelsOfClass(c).size());
}
BENCHMARK(BM_FindObjectsWithPriors1M)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_NearestObject1M(benchmark::State& state) {
  const BigFixture& f = bigFixture();
  for (auto _ : state) {
    auto o = nearestObject(*f.index, 2, Eigen::Vector3d(10.3, 7.7, 0.0));
    SEMMAP_CHECK(o.isOk());
    benchmark::DoNotOptimize(o->centroid_W);
  }
}
BENCHMARK(BM_NearestObject1M)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ClassDistributionAt1M(benchmark::State& state) {
  const BigFixture& f = bigFixture();
  std::size_t i = 0;
  for (auto _ : state) {
    const IndexedVoxel& v = f.index->voxels()[(i++ * 7919) % f.index->size()];
    auto d = classDistributionAt(*f.index, v.center_W.cast<double>());
    benchmark::DoNotOptimize(d.isOk());
  }
}
BENCHMARK(BM_ClassDistributionAt1M)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_ClassHistogram1M(benchmark::State& state) {
  const BigFixture& f = bigFixture();
  const double half = static_cast<double>(state.range(0)) / 2.0;
  const Eigen::AlignedBox3d box(Eigen::Vector3d(11.0 - half, 6.0 - half, -1.0),
                                Eigen::Vector3d(11.0 + half, 6.0 + half, 1.0));
  std::size_t total = 0;
  for (auto _ : state) {
    auto h = classHistogram(*f.index, box);
    SEMMAP_CHECK(h.isOk());
    total = h->total;
  }
  state.counters["voxels_in_box"] = static_cast<double>(total);
}
BENCHMARK(BM_ClassHistogram1M)
    ->Arg(1)
    ->Arg(4)
    ->Arg(100)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace semmap

BENCHMARK_MAIN();
