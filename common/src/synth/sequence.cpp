#include "semmap/synth/sequence.h"

#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <mutex>
#include <optional>
#include <system_error>
#include <thread>

#include "random.h"
#include "semmap/core/strings.h"
#include "semmap/core/timer.h"
#include "semmap/datasets/tum_writer.h"

namespace semmap::synth {
namespace {

std::string frameName(std::size_t index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "synth-%06zu", index);
  return buf;
}

class SyntheticFrameSource final : public FrameSource {
 public:
  explicit SyntheticFrameSource(SyntheticSequence sequence)
      : sequence_(std::move(sequence)), classes_(synth::classTable()) {}
  std::string format() const override { return "synth"; }
  std::string path() const override { return "synth:seed=" + std::to_string(sequence_.seed); }
  std::size_t size() const override { return sequence_.size(); }
  std::string frameName(std::size_t index) const override { return synth::frameName(index); }
  Result<RgbdFrame> read(std::size_t index) const override {
    if (index >= sequence_.size()) {
      return outOfRangeError("frame " + std::to_string(index) + " of a synthetic sequence of " +
                             std::to_string(sequence_.size()));
    }
    return sequence_.render(index);
  }
  const std::optional<ClassTable>& classTable() const override { return classes_; }
  bool hasPoses() const override { return true; }

 private:
  SyntheticSequence sequence_;
  std::optional<ClassTable> classes_;
};

}  // namespace

Result<ObjectMove> parseObjectMove(const std::string& text) {
  const auto colon = text.find(':');
  const auto bad = [&](const std::string& why) {
    return invalidArgumentError("--move-object '" + text + "': " + why +
                                " (expected INSTANCE:dx,dy,dz in metres)");
  };
  if (colon == std::string::npos) return bad("missing ':'");
  auto id = parseInt(trim(std::string_view(text).substr(0, colon)), "instance");
  if (!id.isOk()) return bad(id.status().message());
  if (*id <= 0 || *id >= 0xFFFF) return bad("instance must be in 1..65534");
  const auto parts = split(std::string_view(text).substr(colon + 1), ',');
  if (parts.size() != 3) return bad("need three comma-separated offsets");
  ObjectMove move;
  move.instance_id = static_cast<int>(*id);
  for (int i = 0; i < 3; ++i) {
    auto v = parseDouble(trim(parts[i]), "offset");
    if (!v.isOk()) return bad(v.status().message());
    if (!std::isfinite(*v)) return bad("offset is not finite");
    move.delta_W[i] = *v;
  }
  return move;
}

Status SequenceOptions::validate() const {
  SEMMAP_RETURN_IF_ERROR(scene.validate());
  SEMMAP_RETURN_IF_ERROR(trajectory.validate());
  SEMMAP_RETURN_IF_ERROR(noise.validate());
  SEMMAP_RETURN_IF_ERROR(render.validate());
  if (width_px < 8 || height_px < 8 || width_px > PinholeCamera::kMaxImageSidePx ||
      height_px > PinholeCamera::kMaxImageSidePx) {
    return invalidArgumentError("image size must be within 8.." +
                                std::to_string(PinholeCamera::kMaxImageSidePx) + " px, got " +
                                std::to_string(width_px) + "x" + std::to_string(height_px));
  }
  if (!std::isfinite(frame_rate_hz) || frame_rate_hz <= 0.0 || frame_rate_hz > 1e5) {
    return invalidArgumentError("frame_rate_hz must be in (0, 1e5], got " +
                                std::to_string(frame_rate_hz));
  }
  if (!std::isfinite(start_time_s) || start_time_s < 0.0) {
    return invalidArgumentError("start_time_s must be ≥ 0, got " + std::to_string(start_time_s));
  }
  return okStatus();
}

Result<RgbdFrame> SyntheticSequence::render(std::size_t index) const {
  if (index >= T_W_C.size()) {
    return outOfRangeError("frame " + std::to_string(index) + " of a synthetic sequence of " +
                           std::to_string(T_W_C.size()));
  }
  const std::uint64_t noise_seed = internal::hashCombine(seed, 0x6E6F697365ull + index);
  SEMMAP_ASSIGN_OR_RETURN(RgbdFrame frame, renderFrame(scene, camera, T_W_C[index], options.noise,
                                                       noise_seed, options.render));
  frame.name = frameName(index);
  frame.timestamp_s = options.start_time_s + static_cast<double>(index) / options.frame_rate_hz;
  return frame;
}

Result<SyntheticSequence> makeSequence(const SequenceOptions& options, std::uint64_t seed) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SyntheticSequence sequence;
  sequence.seed = seed;
  sequence.options = options;
  SEMMAP_ASSIGN_OR_RETURN(sequence.scene, generateScene(options.scene, seed));
  for (const ObjectMove& move : options.moves) {
    const SceneObject* object = sequence.scene.findObject(move.instance_id);
    if (object == nullptr) {
      return notFoundError("cannot move object " + std::to_string(move.instance_id) +
                           ": the scene has " + std::to_string(sequence.scene.objects.size()) +
                           " objects (ids 1.." + std::to_string(sequence.scene.objects.size()) +
                           ")");
    }
    SEMMAP_ASSIGN_OR_RETURN(sequence.scene, withObjectMoved(sequence.scene, move.instance_id,
                                                            object->position_W + move.delta_W));
  }
  SEMMAP_ASSIGN_OR_RETURN(sequence.camera, kinectCamera(options.width_px, options.height_px));
  SEMMAP_ASSIGN_OR_RETURN(sequence.T_W_C, makeTrajectory(sequence.scene, options.trajectory, seed));
  return sequence;
}

Result<std::vector<RgbdFrame>> renderAll(const SyntheticSequence& sequence) {
  std::vector<RgbdFrame> frames;
  frames.reserve(sequence.size());
  for (std::size_t i = 0; i < sequence.size(); ++i) {
    SEMMAP_ASSIGN_OR_RETURN(RgbdFrame frame, sequence.render(i));
    frames.push_back(std::move(frame));
  }
  return frames;
}

std::unique_ptr<FrameSource> makeFrameSource(SyntheticSequence sequence) {
  return std::make_unique<SyntheticFrameSource>(std::move(sequence));
}

Result<WriteSummary> writeSequence(const SyntheticSequence& sequence, const std::string& dir,
                                   bool overwrite) {
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<TumWriter> writer,
                          TumWriter::open(dir, classTable(), overwrite));
  WriteSummary summary;
  std::size_t valid = 0, total = 0;

  // PNG encoding is single-threaded and costs about as much as rendering,
  // so one thread renders ahead (at most kAhead frames) while this one
  // writes. Frames still come out in order, so output is unchanged.
  constexpr std::size_t kAhead = 2;
  std::mutex mutex;
  std::condition_variable changed;
  std::deque<Result<RgbdFrame>> ready;
  bool stop = false;
  double render_s = 0.0;
  const auto renderLoop = [&] {
    for (std::size_t i = 0; i < sequence.size(); ++i) {
      {
        std::unique_lock lock(mutex);
        changed.wait(lock, [&] { return stop || ready.size() < kAhead; });
        if (stop) return;
      }
      Stopwatch timer;
      Result<RgbdFrame> frame = sequence.render(i);
      const bool failed = !frame.isOk();
      {
        std::lock_guard lock(mutex);
        render_s += timer.elapsedS();
        ready.push_back(std::move(frame));
      }
      changed.notify_all();
      if (failed) return;
    }
  };
  std::thread renderer;
  try {
    renderer = std::thread(renderLoop);
  } catch (const std::system_error& e) {
    return internalError(std::string("cannot start the render thread: ") + e.what());
  }
  const auto finish = [&](Status status) {
    {
      std::lock_guard lock(mutex);
      stop = true;
    }
    changed.notify_all();
    renderer.join();
    return status;
  };
  for (std::size_t i = 0; i < sequence.size(); ++i) {
    std::optional<Result<RgbdFrame>> next;
    {
      std::unique_lock lock(mutex);
      changed.wait(lock, [&] { return !ready.empty(); });
      next.emplace(std::move(ready.front()));
      ready.pop_front();
    }
    changed.notify_all();
    if (!next->isOk()) return finish(next->status());
    const RgbdFrame& frame = next->value();
    valid += static_cast<std::size_t>(cv::countNonZero(frame.depth_m));
    total += frame.depth_m.total();
    Stopwatch write_timer;
    const Status written = writer->write(frame);
    summary.write_s += write_timer.elapsedS();
    if (!written.isOk()) return finish(written);
  }
  SEMMAP_RETURN_IF_ERROR(finish(okStatus()));
  summary.render_s = render_s;
  Stopwatch write_timer;
  SEMMAP_RETURN_IF_ERROR(writer->close());
  const std::filesystem::path root(dir);
  SEMMAP_RETURN_IF_ERROR(writeObjectsJson(sequence.scene, (root / "objects.json").string()));
  SEMMAP_RETURN_IF_ERROR(writeObjectsCsv(sequence.scene, (root / "objects.csv").string()));
  summary.write_s += write_timer.elapsedS();
  summary.frames = sequence.size();
  summary.valid_depth_fraction = total ? static_cast<double>(valid) / total : 0.0;
  return summary;
}

}  // namespace semmap::synth
