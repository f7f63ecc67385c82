// The service end to end on loopback: a frame in, its ack out, labelling and
// fusion included. A small forest is trained at start-up on synthetic
// frames of the benchmark's size (no data needed), a server with that model
// runs in-process on 127.0.0.1:0, and frames stream through the client
// library as a robot would send them (raw RGB + uint16 mm depth).
//
//   bench_service --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Arguments: server worker threads, labeller stride, frames in flight
// (1 = one frame at a time: the latency; 4 = pipelined: the throughput).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>

#include "lib/mapping_client.h"
#include "semmap/forest/forest_io.h"
#include "semmap/forest/forest_trainer.h"
#include "semmap/server/server.h"
#include "semmap/synth/scene.h"
#include "semmap/synth/sequence.h"

namespace semmap {
namespace {

constexpr int kWidth = 640;
constexpr int kHeight = 480;

std::vector<RgbdFrame> framesOf(std::uint64_t seed, int count) {
  synth::SequenceOptions o;
  o.width_px = kWidth;
  o.height_px = kHeight;
  o.trajectory.num_frames = count;
  auto seq = synth::makeSequence(o, seed);
  if (!seq.isOk()) return {};
  auto frames = synth::renderAll(*seq);
  return frames.isOk() ? *frames : std::vector<RgbdFrame>{};
}

// One model and one set of frames for the whole run.
struct Fixture {
  std::filesystem::path model_dir;
  std::vector<RgbdFrame> frames;
  bool ok = false;

  static Fixture& get() {
    static Fixture f = make();
    return f;
  }

  static Fixture make() {
    Fixture f;
    f.model_dir = std::filesystem::temp_directory_path() / "semmap-bench-service-models";
    std::filesystem::create_directories(f.model_dir);
    const auto model = f.model_dir / "bench.forest";
    if (!std::filesystem::exists(model)) {
      std::vector<RgbdFrame> train;
      for (std::uint64_t seed : {501u, 502u, 503u}) {
        auto fr = framesOf(seed, 4);
        train.insert(train.end(), fr.begin(), fr.end());
      }
      TrainOptions o;
      o.trees.num_trees = 3;
      o.trees.pixels_per_image = 1000;
      o.trees.candidates_per_family = 200;
      o.trees.min_support = 20;
      o.trees.max_depth = 16;
      o.show_progress = false;
      auto forest = trainForest(trainingDataFromFrames(train, synth::classTable()), o);
      if (!forest.isOk() || !saveForest(*forest, model.string()).isOk()) return f;
    }
    f.frames = framesOf(504, 30);
    f.ok = !f.frames.empty();
    return f;
  }
};

void BM_StreamFrames(benchmark::State& state) {
  Fixture& fx = Fixture::get();
  if (!fx.ok) {
    state.SkipWithError("fixture failed");
    return;
  }
  const int threads = static_cast<int>(state.range(0));
  const int stride = static_cast<int>(state.range(1));
  const int inflight = static_cast<int>(state.range(2));
  server::ServerOptions options;
  options.listen_address = "127.0.0.1:0";
  options.metrics_address = "";
  options.model_dir = fx.model_dir.string();
  options.threads = threads;
  options.max_stream_inflight = inflight;
  options.log_level = "warn";
  auto server = server::Server::start(options);
  if (!server.isOk()) {
    state.SkipWithError(server.status().toString().c_str());
    return;
  }
  client::ClientOptions co;
  co.address = (*server)->address();
  auto c = client::MappingClient::connect(co);
  if (!c.isOk() || !(*c)->waitForReady(10).isOk()) {
    state.SkipWithError("no client");
    return;
  }
  v1::MapOptions map_options;
  map_options.set_voxel_size_m(0.02);
  auto session = (*c)->createSession("bench", "", map_options, stride);
  if (!session.isOk()) {
    state.SkipWithError(session.status().toString().c_str());
    return;
  }
  // Encode once: the client's encoding cost is not the server's.
  std::vector<v1::FrameRequest> requests;
  for (std::size_t i = 0; i < fx.frames.size(); ++i) {
    auto r = client::makeFrameRequest(fx.frames[i], i);
    r->set_session_id(session->session_id());
    requests.push_back(*r);
  }
  std::mutex mutex;
  std::condition_variable cv;
  std::size_t acked = 0;
  std::vector<double> label_ms, fuse_ms;
  auto stream = (*c)->openStream([&](const v1::FrameAck& ack) {
    std::lock_guard<std::mutex> lock(mutex);
    ++acked;
    label_ms.push_back(ack.timings().label_ms());
    fuse_ms.push_back(ack.timings().fuse_ms());
    cv.notify_all();
  });
  std::size_t sent = 0;
  for (auto _ : state) {
    {
      std::unique_lock<std::mutex> lock(mutex);
      cv.wait(lock, [&] { return sent - acked < static_cast<std::size_t>(inflight); });
    }
    v1::FrameRequest& r = requests[sent % requests.size()];
    r.set_sequence(sent);
    if (!(*stream)->write(r).isOk()) {
      state.SkipWithError("stream ended");
      break;
    }
    ++sent;
  }
  {
    std::unique_lock<std::mutex> lock(mutex);
    cv.wait(lock, [&] { return acked == sent; });
  }
  (void)(*stream)->finish();
  state.SetItemsProcessed(static_cast<std::int64_t>(sent));
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  state.counters["label_ms"] = median(label_ms);
  state.counters["fuse_ms"] = median(fuse_ms);
  (*server)->shutdown();
}

}  // namespace
}  // namespace semmap

BENCHMARK(semmap::BM_StreamFrames)
    ->ArgNames({"threads", "stride", "inflight"})
    ->Args({1, 1, 1})
    ->Args({2, 1, 1})
    ->Args({1, 1, 4})
    ->Args({2, 1, 4})
    ->Args({1, 2, 4})
    ->Args({2, 2, 4})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0);

BENCHMARK_MAIN();
