#pragma once

/// @file
/// A data folder holding persisted sessions, one sub-folder each:
///   <data-dir>/sessions/<id>/snapshot.smsnap   the last snapshot
///   <data-dir>/sessions/<id>/journal.smj       records since that snapshot
///
/// Writing a session: SessionLog::appendFrame() for every fused frame
/// (before it is acknowledged), SessionLog::snapshot() now and then, which
/// writes a new snapshot atomically and then starts an empty journal. A
/// crash between the two leaves the old journal beside the new snapshot;
/// its records are at or below the snapshot's journal_sequence and replay
/// skips them. Restoring: SessionStore::load() reads the snapshot and the
/// journal's valid records after it, drops a torn or corrupt tail with a
/// warning naming the session, and reopens the journal for appending.

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/file_system.h"
#include "semmap/core/result.h"
#include "semmap/persist/journal.h"
#include "semmap/persist/snapshot.h"

namespace semmap::persist {

/// Journal record types.
enum class RecordType : std::uint32_t {
  /// u64 client frame sequence (0 = none), then the frame's map update.
  kFrameUpdate = 1,
};

std::string encodeFrameRecord(std::uint64_t frame_sequence, std::string_view update_bytes);
struct FrameRecord {
  std::uint64_t frame_sequence = 0;
  std::string_view update_bytes;  ///< points into the record's payload
};
/// kDataLoss when the payload is too short.
Result<FrameRecord> decodeFrameRecord(std::string_view payload);

/// One persisted session's files. Thread safe: appendFrame() and snapshot()
/// are called by the session's writer (one at a time), the accessors from
/// anywhere.
class SessionLog {
 public:
  const std::string& sessionId() const { return id_; }
  const std::string& folder() const { return folder_; }

  /// Journals one fused frame; returns the record's sequence. Under
  /// FsyncPolicy::kAlways the record is on disk when this returns. The
  /// first failure makes the log failed (see JournalWriter).
  Result<std::uint64_t> appendFrame(std::uint64_t frame_sequence, std::string_view update_bytes);

  /// Writes `meta` (its journal_sequence is set to the last record
  /// appended, snapshot_unix_s to now) and `map_bytes` as the new snapshot,
  /// then starts an empty journal. The map must contain every appended
  /// record's effect. A failed snapshot leaves the previous snapshot and
  /// the journal as they were (nothing is lost) and makes the log failed.
  Status snapshot(SessionMetadata meta, std::string_view map_bytes);

  /// Journal bytes and records since the last snapshot.
  std::uint64_t journalBytes() const;
  std::uint64_t recordsSinceSnapshot() const;
  /// Last journal record sequence appended (or in the snapshot).
  std::uint64_t lastSequence() const;
  /// OK, or the disk error that stopped the log.
  Status failure() const;
  /// The writer's fencing generation (0 = a single server, never fenced).
  std::uint64_t generation() const { return generation_; }
  /// kUnavailable when the journal on disk carries a newer generation than
  /// this writer's (another replica took the session over); appendFrame()
  /// and snapshot() check it first. Reads the header from the disk.
  Status checkFence() const;

 private:
  friend class SessionStore;
  SessionLog(std::shared_ptr<FileSystem> fs, std::string id, std::string folder, FsyncPolicy policy,
             std::shared_ptr<JournalWriter> journal, std::uint64_t snapshot_sequence,
             class JournalSyncer* syncer, std::uint64_t generation);

  const std::shared_ptr<FileSystem> fs_;
  const std::string id_;
  const std::string folder_;
  const FsyncPolicy policy_;
  JournalSyncer* const syncer_;
  const std::uint64_t generation_;
  mutable std::mutex mutex_;
  std::shared_ptr<JournalWriter> journal_;
  std::uint64_t snapshot_sequence_;
  Status failure_;
};

/// The data folder. Thread safe.
class SessionStore {
 public:
  struct Options {
    std::string data_dir;
    FsyncPolicy fsync_policy = FsyncPolicy::kEverySecond;
    /// kEverySecond's period.
    std::chrono::milliseconds sync_period{1000};
    Status validate() const;
  };

  /// Creates `<data_dir>/sessions` when missing and checks it is writable;
  /// the error names the path and the reason.
  static Result<std::unique_ptr<SessionStore>> open(std::shared_ptr<FileSystem> fs,
                                                    const Options& options);
  ~SessionStore();

  const Options& options() const { return options_; }
  FileSystem& fileSystem() { return *fs_; }

  /// Ids of the sessions with a snapshot in the store, sorted.
  Result<std::vector<std::string>> list();
  /// True when the session has a snapshot (a folder without one is what a
  /// crash during create() leaves; create() reuses it).
  bool contains(const std::string& id);

  /// Persists a new session: its first snapshot and an empty journal of
  /// `generation` (the writer's fencing token; 0 = a single server).
  /// kAlreadyExists when the id has files.
  Result<std::shared_ptr<SessionLog>> create(const SessionMetadata& meta,
                                             std::string_view map_bytes,
                                             std::uint64_t generation = 0);

  struct Loaded {
    SessionMetadata meta;   ///< as of the snapshot
    std::string map_bytes;  ///< the snapshot's map
    /// Valid journal records after the snapshot, to replay in order.
    std::vector<JournalRecord> records;
    JournalTail tail;                 ///< what was dropped (already logged)
    std::shared_ptr<SessionLog> log;  ///< appends after `records`
  };
  /// Reads a session for restoring, for a writer of `generation` (0 = a
  /// single server). kNotFound without a snapshot; the snapshot's own
  /// errors (kDataLoss for corruption) otherwise; kUnavailable when the
  /// journal carries a newer generation. A journal of another generation
  /// is rewritten with this one's header (same records), which fences its
  /// previous writer.
  Result<Loaded> load(const std::string& id, std::uint64_t generation = 0);

  /// Deletes a session's files.
  Status remove(const std::string& id);

  /// When the session's snapshot was last written (unix seconds), for
  /// retention of sessions that are not loaded; kNotFound without one.
  Result<double> snapshotTimeUnixS(const std::string& id);

  /// Syncs every journal now (clean shutdown).
  void syncAll();

  std::string sessionFolder(const std::string& id) const;

 private:
  SessionStore(std::shared_ptr<FileSystem> fs, Options options);

  const std::shared_ptr<FileSystem> fs_;
  const Options options_;
  std::unique_ptr<JournalSyncer> syncer_;
};

inline constexpr const char* kSnapshotFileName = "snapshot.smsnap";
inline constexpr const char* kJournalFileName = "journal.smj";

}  // namespace semmap::persist
