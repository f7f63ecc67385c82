#pragma once

/// @file
/// Sessions: one semantic map each, labelled by the model it was created
/// with, plus the counters and the worker lane that serialises its frames.
///
/// Threads: Session counters are atomics. The map sits behind a
/// shared_mutex: fusion (in the session's lane, so one at a time) takes it
/// exclusively, queries and exports share it. SessionManager is thread safe
/// (one mutex held briefly); a Session stays alive while anyone holds its
/// shared_ptr, even after close (a closed session rejects new work).

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/map/map_index.h"
#include "semmap/map/semantic_map.h"
#include "semmap/mapper/mapper.h"
#include "semmap/server/model_registry.h"
#include "semmap/server/worker_pool.h"

namespace semmap::server {

class Session {
 public:
  Session(std::string id, std::shared_ptr<const Model> model, SemanticMap map,
          std::shared_ptr<WorkerPool::Lane> lane, bool imported, int label_stride = 1);
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const std::string& id() const { return id_; }
  /// The model frames are labelled with; null for an imported map without
  /// one (such a session answers queries but rejects frames).
  const std::shared_ptr<const Model>& model() const { return model_; }
  const std::shared_ptr<WorkerPool::Lane>& lane() const { return lane_; }
  bool imported() const { return imported_; }
  /// The fast labeller's stride for this session's frames (1 = every pixel).
  int labelStride() const { return label_stride_; }
  double createdUnixS() const { return created_unix_s_; }

  /// Stage 1 of a frame: labels it with the session's model and stride on
  /// `threads` threads (the caller's share). Takes no lock: it reads only
  /// the model's immutable labeller. kFailedPrecondition without a model.
  Result<ClassProbabilityImage> label(const RgbdFrame& frame, int threads) const;
  /// Gives a labelling label() made back to the labeller's pool when the
  /// caller is done with it; takes no lock.
  void recycle(ClassProbabilityImage&& labelling) const { mapper_.recycle(std::move(labelling)); }
  /// Stage 2: fuses the labelling under the exclusive lock and refreshes
  /// memory_bytes and voxels.
  Status fuse(const RgbdFrame& frame, const ClassProbabilityImage& labelling,
              IntegrationStats* stats);

  /// Exclusive access for writers (fusion), shared for readers. Writing
  /// drops the cached MapIndex (it points into the tree).
  template <typename F>
  decltype(auto) writeMap(F&& f) {
    std::unique_lock<std::shared_mutex> lock(map_mutex_);
    {
      std::lock_guard<std::mutex> index_lock(index_mutex_);
      index_.reset();
    }
    return std::forward<F>(f)(mapper_.map());
  }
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
  template <typename F>
  decltype(auto) readMap(F&& f) const {
    std::shared_lock<std::shared_mutex> lock(map_mutex_);
    return std::forward<F>(f)(mapper_.map());
  }

  void touch();
  double idleSeconds() const;

  bool closed() const { return closed_.load(); }
  void markClosed() { closed_.store(true); }

  /// Counters (updated by the service).
  std::atomic<std::uint64_t> frames_fused{0};
  std::atomic<std::uint64_t> frames_rejected{0};
  std::atomic<std::uint64_t> memory_bytes{0};  ///< cached after each change
  std::atomic<std::uint64_t> voxels{0};
  std::atomic<int> queue_depth{0};  ///< frames accepted and not yet finished
  std::atomic<int> active_streams{0};

 private:
  const std::string id_;
  const std::shared_ptr<const Model> model_;
  mutable std::shared_mutex map_mutex_;
  Mapper mapper_;
  const std::shared_ptr<WorkerPool::Lane> lane_;
  const bool imported_;
  const int label_stride_;
  const double created_unix_s_;
  mutable std::mutex index_mutex_;
  mutable std::shared_ptr<const MapIndex> index_;
  std::atomic<std::int64_t> last_used_ns_;
  std::atomic<bool> closed_{false};
};

class SessionManager {
 public:
  struct Options {
    static constexpr int kDefaultMaxSessions = 16;
    int max_sessions = kDefaultMaxSessions;
    double idle_timeout_s = 600.0;  ///< 0 = never expire
    Status validate() const;
  };

  SessionManager(Options options, WorkerPool& pool) : options_(options), pool_(pool) {}

  /// Ids are 1..64 characters of [A-Za-z0-9._-]; empty `requested_id` gets
  /// a server-assigned one. kAlreadyExists for a taken id, kResourceExhausted
  /// at max_sessions, kInvalidArgument for a malformed id.
  Result<std::shared_ptr<Session>> create(const std::string& requested_id,
                                          std::shared_ptr<const Model> model, SemanticMap map,
                                          bool imported, int label_stride = 1);
  /// kNotFound naming the id; touches the session.
  Result<std::shared_ptr<Session>> get(const std::string& id);
  std::vector<std::shared_ptr<Session>> list() const;
  /// Removes and marks closed; kNotFound when unknown.
  Result<std::shared_ptr<Session>> close(const std::string& id);
  /// Closes sessions idle longer than the timeout that have no open stream
  /// and no queued frame. Returns their ids.
  std::vector<std::string> expireIdle();
  /// Closes everything (shutdown).
  void closeAll();
  int size() const;

  /// kInvalidArgument unless `id` is a well-formed session id.
  static Status validateId(const std::string& id);

 private:
  std::string newIdLocked();

  Options options_;
  WorkerPool& pool_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::uint64_t next_serial_ = 1;
};

}  // namespace semmap::server
