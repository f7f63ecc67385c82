#pragma once

/// @file
/// One mapping session: a semantic map, the model its frames are labelled
/// with, the worker lane that orders its frames, and its counters.
///
/// A frame goes through two stages, both owned here:
///   label()      the model's per-pixel class probabilities. Reads no map
///                state and takes no session lock, so it may run for frame
///                N+1 while integrate() fuses frame N.
///   integrate()  fuses one labelled frame into the map under the exclusive
///                map lock and refreshes the counters.
/// Today the frame service runs both in the session's lane, one frame at a
/// time; overlapping them only changes where label() is scheduled.
/// integrate() (or, for a persisted session, prepareUpdate() + applyUpdate()
/// around its journal record, see session_durability.h) and the creation of
/// the session are the only places the map changes.
///
/// Threads: counters are atomics. The map sits behind a shared_mutex:
/// integrate() takes it exclusively, queries and exports share it. A
/// Session stays alive while anyone holds its shared_ptr, even after close
/// (a closed session rejects new work). Not copyable or movable (the lane
/// and the streams refer to it).

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>

#include "semmap/camera/class_probability_image.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"
#include "semmap/forest/feature_image.h"
#include "semmap/map/map_frame_update.h"
#include "semmap/map/map_index.h"
#include "semmap/map/semantic_map.h"
#include "semmap/mapper/mapper.h"
#include "semmap/persist/session_store.h"
#include "semmap/server/model_registry.h"
#include "semmap/server/worker_pool.h"

namespace semmap::server {

/// What a session reports about itself (GetSession, ListSessions, close).
struct SessionSummary {
  std::string id;
  std::string owner;                ///< the creating tenant; empty without --auth-tokens
  std::string model;                ///< the model's name, or the map's for a model-less import
  std::uint64_t model_version = 0;  ///< 0 without a model
  ClassTable classes;
  double voxel_size_m = 0.0;
  /// What the map's free space does (what its "unknown" means).
  FreeSpaceMode free_space_mode = FreeSpaceMode::kOff;
  std::uint64_t voxels = 0;  ///< occupied
  std::uint64_t memory_bytes = 0;
  std::uint64_t frames_fused = 0;
  std::uint64_t frames_rejected = 0;
  double idle_s = 0.0;
  double created_unix_s = 0.0;
  int active_streams = 0;
  bool imported = false;
  int label_stride = 1;
  /// The floor given at creation (unset fields: estimated per frame).
  FloorOptions floor;
  std::uint64_t last_sequence = 0;  ///< highest FrameRequest.session_sequence fused
  bool persisted = false;           ///< has a journal and snapshots (--data-dir)
  bool read_only = false;           ///< persisted, but a disk error stopped its journal
  std::string persistence_error;    ///< why it is read-only
};

class Session {
 public:
  /// A snapshot of the counters (each read atomically, not all at once).
  struct Counters {
    std::uint64_t frames_fused = 0;
    std::uint64_t frames_rejected = 0;
    std::uint64_t memory_bytes = 0;  ///< the map's, as of its last change
    std::uint64_t voxels = 0;
    int queue_depth = 0;  ///< frames accepted and not yet finished
    int active_streams = 0;
  };

  /// `id` is the id its owner sees; `owner` the creating tenant (empty
  /// without --auth-tokens). `floor` is the up axis and floor height for
  /// models with the height feature family (validated by the caller).
  Session(std::string id, std::string owner, std::shared_ptr<const Model> model, SemanticMap map,
          std::shared_ptr<WorkerPool::Lane> lane, std::shared_ptr<WorkerPool::Lane> label_lane,
          bool imported, int label_stride = 1, FloorOptions floor = {});
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  /// The id as its owner asked for it or got it (ids are scoped per
  /// tenant: two tenants may each have a session "robot1").
  const std::string& id() const { return id_; }
  /// The tenant that created the session; empty without --auth-tokens.
  const std::string& owner() const { return owner_; }
  /// Unique over all tenants: the session table's key and the name of its
  /// folder in --data-dir. keyOf(owner, id).
  const std::string& key() const { return key_; }
  /// `id` without an owner, else "<owner>~<id>" ('~' is in neither
  /// charset, so the split is unambiguous).
  static std::string keyOf(const std::string& owner, const std::string& id);
  /// The id part of a key whose owner is `owner`.
  static std::string idOfKey(const std::string& owner, const std::string& key);
  /// The model frames are labelled with; null for an imported map without
  /// one (such a session answers queries but rejects frames).
  const std::shared_ptr<const Model>& model() const { return model_; }
  /// The fusion lane: frames are fused (and acknowledged) one at a time in
  /// arrival order; snapshots run here too.
  const std::shared_ptr<WorkerPool::Lane>& lane() const { return lane_; }
  /// The label lane: one labelling at a time, ahead of the fusion lane.
  const std::shared_ptr<WorkerPool::Lane>& labelLane() const { return label_lane_; }
  bool imported() const { return imported_; }
  /// The fast labeller's stride for this session's frames (1 = every pixel).
  int labelStride() const { return label_stride_; }
  /// Where the floor is for the height features (given at creation; unset
  /// fields are estimated on every frame).
  const FloorOptions& floor() const { return floor_; }
  double createdUnixS() const { return created_unix_s_.load(); }

  // ---- the two stages of a frame

  /// kFailedPrecondition naming the session when it has no model.
  Status checkCanLabel() const;

  /// Stage 1: the model's class probabilities for `frame` with `threads`
  /// labeller threads and the session's stride. kFailedPrecondition without
  /// a model (checkCanLabel). Thread safe; touches no map state.
  Result<ClassProbabilityImage> label(const RgbdFrame& frame, int threads) const;
  /// Stage 2: fuses a labelled, posed frame (exclusive map lock), refreshes
  /// memory and voxel counters and counts the frame as fused. One at a time
  /// per session (the caller's lane guarantees it).
  /// With `max_memory_bytes` > 0 the frame is refused (kResourceExhausted,
  /// map unchanged) when checkMemoryFor() says it would take the map over.
  Result<IntegrationStats> integrate(const RgbdFrame& frame,
                                     const ClassProbabilityImage& probabilities,
                                     std::size_t max_memory_bytes = 0);
  /// Gives a labelling label() made back to the labeller's pool once the
  /// caller is done with it (fused and encoded), so the next frame writes
  /// into its buffers instead of faulting in 10 MB of fresh pages. Takes no
  /// lock.
  void recycle(ClassProbabilityImage&& labelling) const { mapper_.recycle(std::move(labelling)); }

  // ---- stage 2 split for a journal (persisted sessions)

  /// The update `frame` would make (SemanticMap::prepareUpdate), into the
  /// session's reused update buffer. Uses the map's scratch buffers, never
  /// the tree, so readers holding the shared lock are unaffected; only from
  /// the session's lane (one task at a time).
  Result<const MapFrameUpdate*> prepareUpdate(const RgbdFrame& frame,
                                              const ClassProbabilityImage& probabilities,
                                              IntegrationStats* stats);
  /// The per-session memory limit, checked before `update` is applied so a
  /// frame cannot overshoot it: the map's bytes now (with the scratch the
  /// update was prepared in) plus an estimate of the tree's growth,
  /// kMaxGrowthPerEntryBytes per surface voxel and free cell of the update
  /// (each may add a leaf and, where the frame leaves known space, a new
  /// parent with its children array). kResourceExhausted naming
  /// max-session-memory-mb; OK when `max_bytes` is 0. Lane only.
  Status checkMemoryFor(const MapFrameUpdate& update, std::size_t max_bytes);
  static constexpr std::size_t kMaxGrowthPerEntryBytes = 64 + 64 + 80;
  /// Applies an update (exclusive map lock), refreshes the counters and
  /// counts the frame as fused; errors leave the map unchanged. Lane only.
  Status applyUpdate(const MapFrameUpdate& update, IntegrationStats* stats);

  // ---- persistence state (--data-dir; see session_durability.h)

  /// The session's journal and snapshots; null for memory-only sessions and,
  /// with --data-dir, until its first snapshot is written.
  std::shared_ptr<persist::SessionLog> log() const {
    std::lock_guard<std::mutex> lock(persist_mutex_);
    return log_;
  }
  void setLog(std::shared_ptr<persist::SessionLog> log) {
    std::lock_guard<std::mutex> lock(persist_mutex_);
    log_ = std::move(log);
  }
  /// SaveMap wrote the map under this name (kept in the metadata).
  std::string savedName() const {
    std::lock_guard<std::mutex> lock(persist_mutex_);
    return saved_name_;
  }
  void setSavedName(std::string name) {
    std::lock_guard<std::mutex> lock(persist_mutex_);
    saved_name_ = std::move(name);
  }
  /// Highest FrameRequest.session_sequence fused (0 = none): a resend at or
  /// below it is acknowledged as a duplicate, not fused twice.
  std::uint64_t lastFrameSequence() const { return last_frame_sequence_.load(); }
  void setLastFrameSequence(std::uint64_t sequence) { last_frame_sequence_.store(sequence); }
  /// At most one snapshot task is queued per session: true when this caller
  /// may queue one (and must call endSnapshot() when it ran or was dropped).
  bool tryBeginSnapshot() { return !snapshot_pending_.exchange(true); }
  void endSnapshot() { snapshot_pending_.store(false); }
  /// Steady-clock seconds of the last snapshot (the time-based trigger).
  double lastSnapshotS() const { return last_snapshot_s_.load(); }
  void setLastSnapshotS(double t) { last_snapshot_s_.store(t); }
  /// The counters and creation time a restored session had when it was
  /// persisted (from its metadata and journal).
  void restoreCounters(std::uint64_t frames_fused, std::uint64_t frames_rejected,
                       double created_unix_s);

  // ---- readers

  /// Runs f(const MapIndex&) under the shared lock; the index snapshot is
  /// built on first use after a change and shared by later readers.
  template <typename F>
  decltype(auto) withIndex(F&& f) const {
    std::shared_lock<std::shared_mutex> lock(map_mutex_);
    std::shared_ptr<const MapIndex> index;
    {
      std::lock_guard<std::mutex> index_lock(index_mutex_);
      if (!index_) index_ = std::make_shared<const MapIndex>(MapIndex::build(mapper_.map()));
      index = index_;
    }
    return std::forward<F>(f)(*index);
  }
  /// Runs f(const SemanticMap&) under the shared lock.
  template <typename F>
  decltype(auto) readMap(F&& f) const {
    std::shared_lock<std::shared_mutex> lock(map_mutex_);
    return std::forward<F>(f)(mapper_.map());
  }

  SessionSummary summary() const;

  // ---- counters and admission

  Counters counters() const;
  /// Takes a place in the frame queue unless `max_queue` frames already
  /// wait; false when full. Every true is matched by one leaveQueue().
  bool tryEnterQueue(int max_queue);
  void leaveQueue();
  void countRejected() { frames_rejected_.fetch_add(1); }
  void streamOpened() { active_streams_.fetch_add(1); }
  /// streamOpened() unless `max_streams` streams are open (0 = no limit);
  /// false when full. Every true is matched by one streamClosed().
  bool tryOpenStream(int max_streams) {
    int open = active_streams_.load();
    do {
      if (max_streams > 0 && open >= max_streams) return false;
    } while (!active_streams_.compare_exchange_weak(open, open + 1));
    return true;
  }
  void streamClosed() { active_streams_.fetch_sub(1); }

  void touch();
  double idleSeconds() const;
  bool closed() const { return closed_.load(); }
  void markClosed() { closed_.store(true); }

 private:
  const std::string id_;
  const std::string owner_;
  const std::string key_;
  const std::shared_ptr<const Model> model_;
  mutable std::shared_mutex map_mutex_;
  Mapper mapper_;  ///< the map and the model's labeller
  const std::shared_ptr<WorkerPool::Lane> lane_;
  const std::shared_ptr<WorkerPool::Lane> label_lane_;
  const bool imported_;
  const int label_stride_;
  const FloorOptions floor_;
  std::atomic<double> created_unix_s_;
  MapFrameUpdate update_scratch_;  ///< lane only; keeps its capacity
  mutable std::mutex persist_mutex_;
  std::shared_ptr<persist::SessionLog> log_;
  std::string saved_name_;
  std::atomic<std::uint64_t> last_frame_sequence_{0};
  std::atomic<bool> snapshot_pending_{false};
  std::atomic<double> last_snapshot_s_{0.0};
  mutable std::mutex index_mutex_;
  mutable std::shared_ptr<const MapIndex> index_;
  std::atomic<std::int64_t> last_used_ns_;
  std::atomic<bool> closed_{false};

  std::atomic<std::uint64_t> frames_fused_{0};
  std::atomic<std::uint64_t> frames_rejected_{0};
  std::atomic<std::uint64_t> memory_bytes_{0};
  std::atomic<std::uint64_t> voxels_{0};
  std::atomic<int> queue_depth_{0};
  std::atomic<int> active_streams_{0};
};

}  // namespace semmap::server
