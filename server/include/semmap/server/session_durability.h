#pragma once

/// @file
/// Durable sessions (`--data-dir`): every session's journal and snapshots
/// in a persist::SessionStore, and what the services do with them:
///
///   create/import   persistNew(): the first snapshot before the session
///                   is announced, so an acknowledged id always survives
///   fuse            fuse(): prepare the update, journal it (fsync per
///                   --fsync), then apply it; the ack follows, so nothing
///                   acknowledged is lost
///   snapshots       every --snapshot-every-frames / -journal-mb / -s, on
///                   SaveMap, when idle (then the session is unloaded) and
///                   at shutdown; always in the session's lane, so no frame
///                   sits between its journal record and the map meanwhile
///   start           restoreAll(): snapshot + journal replay of the most
///                   recently used sessions (up to --max-sessions) while
///                   health is NOT_SERVING; the others load on first use
///   retention       the files of sessions unused for --retention go
///
/// docs/operations.md "Durability" describes the behaviour for operators.
/// Disk errors turn one session read-only (its frames are refused with the
/// path and errno text; queries go on) instead of failing the server.
///
/// Thread safe: every method may be called from any thread; loads are
/// serialised by one mutex, snapshots of a session run in its lane.

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

#include "semmap/core/result.h"
#include "semmap/persist/session_store.h"
#include "semmap/server/session.h"
#include "semmap/server/session_manager.h"
#include "semmap/server/session_ownership.h"

namespace semmap::server {

struct ServiceContext;

class SessionDurability {
 public:
  /// Checks that --data-dir exists and is writable (the error names the
  /// path and the reason) and opens the store. The result starts in the
  /// "restoring" state until restoreAll() ran.
  static Result<std::unique_ptr<SessionDurability>> open(ServiceContext& context);

  /// True until restoreAll() finished: session calls are UNAVAILABLE.
  bool restoring() const { return restoring_.load(); }
  /// kUnavailable while restoring, else OK.
  Status checkRestored() const;

  /// The loaded session, or the persisted one loaded back (unloaded when
  /// idle, or not restored at start). kNotFound when unknown.
  Result<std::shared_ptr<Session>> find(const std::string& id,
                                        SessionAccess access = SessionAccess::kUse);
  /// True when `id` has files but is not loaded (an unloaded session keeps
  /// its id: CreateSession/ImportMap with it are ALREADY_EXISTS).
  bool holdsUnloaded(const std::string& id) const;

  /// Writes the new session's first snapshot and opens its journal.
  Status persistNew(Session& session);
  /// Removes a closed session's journal and snapshots (a SaveMap file in
  /// --map-dir stays); errors are logged.
  void remove(const std::string& id);
  /// Why frames cannot be fused into `session` now (not persisted yet,
  /// read-only after a disk error), or OK.
  Status checkWritable(const Session& session) const;
  /// The fuse stage with a journal: prepare, append (fsync per policy),
  /// apply. A journal error refuses the frame and leaves the map as it was.
  Status fuse(Session& session, std::uint64_t frame_sequence, const RgbdFrame& frame,
              const ClassProbabilityImage& probabilities, IntegrationStats* stats);

  /// Snapshot now; only from the session's lane or with no fusion running.
  Status snapshot(Session& session, std::string_view why);
  /// Snapshot in the session's lane, waiting for it (SaveMap: it also
  /// clears a read-only state once the disk accepts writes again).
  Status snapshotInLane(const std::shared_ptr<Session>& session, std::string_view why);
  /// Queues a snapshot in the session's lane when a trigger is due (frame
  /// count or journal size after each frame; the interval when
  /// `idle_check`, from the expiry thread).
  void maybeScheduleSnapshot(const std::shared_ptr<Session>& session, bool idle_check);

  /// The expiry thread's pass: idle sessions are snapshotted and unloaded
  /// (not deleted), busy ones get their time-based snapshot, and retention
  /// runs at most once a minute.
  void housekeeping();
  /// Restores the persisted sessions the restore policy picks (most
  /// recently used first, up to max_sessions). Called once at start.
  void restoreAll();
  /// Snapshots every loaded session that changed since its last snapshot
  /// (clean shutdown, after the worker pool drained) and syncs the store.
  void snapshotAll();

  persist::SessionStore& store() { return *store_; }

  // ---- cluster (--etcd): docs/operations.md "Replicas behind a proxy"
  /// Becomes one replica of a cluster: from now on a session is loaded,
  /// created or written only while this replica owns it in etcd (its
  /// generation fences the files), nothing is restored at start (each
  /// session on its first call), and a lost lease unloads every session.
  /// Called once by the server before restoreAll(), when its address is
  /// known.
  Status joinCluster(const std::string& advertise_address);
  bool clustered() const { return ownership_ != nullptr; }
  /// Drain: releases every ownership (after snapshotAll()).
  void leaveCluster();
  /// Sessions this replica owns (0 without a cluster).
  std::size_t ownedSessions() const;

 private:
  SessionDurability(ServiceContext& context, std::unique_ptr<persist::SessionStore> store);
  persist::SessionMetadata metadataOf(Session& session);
  Result<std::shared_ptr<Session>> load(const std::string& id, std::int64_t generation);
  /// Forgets the in-memory copy of a session this replica no longer owns
  /// (its files stay; its streams end).
  void evict(const std::shared_ptr<Session>& session, std::string_view why);
  void unloadIdle();
  /// Gives up the idle sessions a peer asked for (SessionOwnership
  /// hand-over): snapshot, unload, release.
  void handOver();
  void applyRetention();

  ServiceContext& ctx_;
  std::unique_ptr<persist::SessionStore> store_;
  std::unique_ptr<SessionOwnership> ownership_;
  std::mutex load_mutex_;  ///< one load (and retention pass) at a time
  std::atomic<bool> restoring_{true};
  std::chrono::steady_clock::time_point last_retention_check_{};
};

}  // namespace semmap::server
