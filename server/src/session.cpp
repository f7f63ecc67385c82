#include "semmap/server/session.h"

#include <algorithm>
#include <chrono>

namespace semmap::server {
namespace {

std::int64_t steadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

double unixNowS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

std::string Session::keyOf(const std::string& owner, const std::string& id) {
  if (owner.empty()) return id;
  std::string key = owner;
  key.push_back('~');
  key.append(id);
  return key;
}

std::string Session::idOfKey(const std::string& owner, const std::string& key) {
  if (owner.empty() || key.size() <= owner.size() + 1 || key.compare(0, owner.size(), owner) != 0 ||
      key[owner.size()] != '~')
    return key;
  return key.substr(owner.size() + 1);
}

Session::Session(std::string id, std::string owner, std::shared_ptr<const Model> model,
                 SemanticMap map, std::shared_ptr<WorkerPool::Lane> lane,
                 std::shared_ptr<WorkerPool::Lane> label_lane, bool imported, int label_stride,
                 FloorOptions floor)
    : id_(std::move(id)),
      owner_(std::move(owner)),
      key_(keyOf(owner_, id_)),
      model_(std::move(model)),
      mapper_(std::move(map), model_ ? model_->labeller : nullptr),
      lane_(std::move(lane)),
      label_lane_(std::move(label_lane)),
      imported_(imported),
      label_stride_(label_stride),
      floor_(std::move(floor)),
      created_unix_s_(unixNowS()),
      last_used_ns_(steadyNowNs()) {
  memory_bytes_.store(mapper_.map().memoryUsageBytes());
  voxels_.store(mapper_.map().counts().occupied_voxels);
  // An imported map brings the frames fused into it.
  frames_fused_.store(mapper_.map().framesFused());
}

Status Session::checkCanLabel() const {
  if (model_) return okStatus();
  return failedPreconditionError("session '" + id_ +
                                 "' was imported without a model and cannot label frames");
}

Result<ClassProbabilityImage> Session::label(const RgbdFrame& frame, int threads) const {
  SEMMAP_RETURN_IF_ERROR(checkCanLabel());
  FastLabellerOptions options = model_->labeller->options();
  options.threads = threads;
  options.stride = label_stride_;
  options.floor = floor_;
  return mapper_.label(frame, options);
}

Result<IntegrationStats> Session::integrate(const RgbdFrame& frame,
                                            const ClassProbabilityImage& probabilities,
                                            std::size_t max_memory_bytes) {
  // prepare + check + apply is what Mapper::fuse does (SemanticMap::integrate),
  // with the memory limit checked between the two halves.
  IntegrationStats stats;
  SEMMAP_ASSIGN_OR_RETURN(const MapFrameUpdate* update,
                          prepareUpdate(frame, probabilities, &stats));
  SEMMAP_RETURN_IF_ERROR(checkMemoryFor(*update, max_memory_bytes));
  SEMMAP_RETURN_IF_ERROR(applyUpdate(*update, &stats));
  return stats;
}

Status Session::checkMemoryFor(const MapFrameUpdate& update, std::size_t max_bytes) {
  if (max_bytes == 0) return okStatus();
  // No lock: the lane is the only writer, and these are O(1) reads.
  const std::size_t now = mapper_.map().memoryUsageBytes();
  memory_bytes_.store(now);  // the prepared scratch counts from now on
  const std::size_t entries = update.voxelCount() + update.free_cells.size();
  const std::size_t projected = now + entries * kMaxGrowthPerEntryBytes;
  if (projected <= max_bytes) return okStatus();
  return resourceExhaustedError(
      "session '" + id_ + "' map uses " + std::to_string(now) +
      " bytes and this frame could add up to " + std::to_string(projected - now) + " (" +
      std::to_string(entries) + " voxels and free cells), over the per-session limit of " +
      std::to_string(max_bytes) + " (max-session-memory-mb); frame not fused");
}

Result<const MapFrameUpdate*> Session::prepareUpdate(const RgbdFrame& frame,
                                                     const ClassProbabilityImage& probabilities,
                                                     IntegrationStats* stats) {
  // No lock: prepareUpdate reads the tree only through const paths that
  // readers share, and writes only the map's scratch buffers, which no
  // reader touches; the lane runs one such task at a time.
  SEMMAP_RETURN_IF_ERROR(mapper_.map().prepareUpdate(frame, probabilities, update_scratch_, stats));
  return &update_scratch_;
}

Status Session::applyUpdate(const MapFrameUpdate& update, IntegrationStats* stats) {
  {
    std::unique_lock<std::shared_mutex> lock(map_mutex_);
    {
      std::lock_guard<std::mutex> index_lock(index_mutex_);
      index_.reset();
    }
    const Status s = mapper_.map().applyUpdate(update, stats);
    memory_bytes_.store(mapper_.map().memoryUsageBytes());
    voxels_.store(mapper_.map().counts().occupied_voxels);
    if (!s.isOk()) return s;
  }
  frames_fused_.fetch_add(1);
  return okStatus();
}

void Session::restoreCounters(std::uint64_t frames_fused, std::uint64_t frames_rejected,
                              double created_unix_s) {
  frames_fused_.store(frames_fused);
  frames_rejected_.store(frames_rejected);
  created_unix_s_.store(created_unix_s);
}

SessionSummary Session::summary() const {
  SessionSummary s;
  s.id = id_;
  s.owner = owner_;
  if (model_) {
    s.model = model_->name;
    s.model_version = model_->version;
  }
  readMap([&](const SemanticMap& map) {
    s.classes = map.classTable();
    s.voxel_size_m = map.voxelSizeM();
    s.free_space_mode = map.options().activeFreeSpaceMode();
    s.voxels = map.counts().occupied_voxels;
    s.memory_bytes = map.memoryUsageBytes();
    if (!model_) s.model = map.model().name;
  });
  s.frames_fused = frames_fused_.load();
  s.frames_rejected = frames_rejected_.load();
  s.idle_s = idleSeconds();
  s.created_unix_s = created_unix_s_.load();
  s.active_streams = std::max(0, active_streams_.load());
  s.imported = imported_;
  s.label_stride = label_stride_;
  s.floor = floor_;
  s.last_sequence = last_frame_sequence_.load();
  if (const std::shared_ptr<persist::SessionLog> log = this->log()) {
    s.persisted = true;
    const Status failure = log->failure();
    s.read_only = !failure.isOk();
    if (!failure.isOk()) s.persistence_error = failure.message();
  }
  return s;
}

Session::Counters Session::counters() const {
  return Counters{.frames_fused = frames_fused_.load(),
                  .frames_rejected = frames_rejected_.load(),
                  .memory_bytes = memory_bytes_.load(),
                  .voxels = voxels_.load(),
                  .queue_depth = queue_depth_.load(),
                  .active_streams = active_streams_.load()};
}

bool Session::tryEnterQueue(int max_queue) {
  if (queue_depth_.fetch_add(1) + 1 > max_queue) {
    queue_depth_.fetch_sub(1);
    return false;
  }
  return true;
}

void Session::leaveQueue() {
  queue_depth_.fetch_sub(1);
}

void Session::touch() {
  last_used_ns_.store(steadyNowNs());
}

double Session::idleSeconds() const {
  return static_cast<double>(steadyNowNs() - last_used_ns_.load()) * 1e-9;
}

}  // namespace semmap::server
