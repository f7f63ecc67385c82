#pragma once

/// @file
/// The append-only journal of one session: what was fused since its last
/// snapshot, one checksummed record per acknowledged frame.
///
/// File layout (little-endian), version 2:
///   header  "SEMMAPJL" | u32 format version | u32 reserved (0) |
///           u64 generation
///   record  u32 payload bytes | u32 CRC-32C | u64 sequence | u32 type |
///           payload
/// Version 1 (still read; tests/common/persist/testdata/journal_v1.smj) has
/// the 16-byte header without the generation, which reads as 0.
///
/// The generation is the fencing token of the writer that started the file
/// (a cluster replica's ownership of the session, docs/operations.md; 0 for
/// a single server): a writer whose generation is lower than the one on
/// disk has lost the session and is refused (see SessionLog).
/// The CRC covers the length, sequence, type and payload, so a record with
/// a torn or flipped length is caught too. Sequences are session-wide: they
/// keep increasing across snapshots (a snapshot stores the last sequence it
/// contains, and replay skips records at or below it), and within one file
/// every record's sequence is its predecessor's plus one.
///
/// A crash while appending leaves a torn last record; a bad sector leaves a
/// corrupt one. Reading stops at the first record that is short, fails its
/// CRC, is longer than kMaxRecordBytes or breaks the sequence chain: that
/// record and everything after it are dropped (reported in JournalTail),
/// never replayed.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "semmap/core/file_system.h"
#include "semmap/core/result.h"

namespace semmap::persist {

/// When a journal record reaches the disk, i.e. what an acknowledgement
/// promises. As Redis's appendfsync. In every policy the record is written
/// to the file (the kernel's page cache) before append() returns, so a
/// crash of the server process (kill -9, OOM kill, a bug) loses nothing
/// that was acknowledged. They differ on a crash of the machine (power
/// loss, kernel panic):
enum class FsyncPolicy {
  /// fdatasync before append() returns: an acknowledged frame survives a
  /// power loss (given a disk that honours flushes). Costs one disk flush
  /// per frame.
  kAlways,
  /// A background thread syncs every journal that changed once a second:
  /// a power loss loses at most the frames acknowledged in the last ~1-2 s
  /// (one period, plus the time a sync takes). The default.
  kEverySecond,
  /// Never synced by the server: the kernel writes the pages back when it
  /// chooses (Linux: within ~30 s by default); a power loss may lose that
  /// much. Snapshots are still written atomically and synced.
  kNever,
};
std::string_view toString(FsyncPolicy policy);  ///< "always" / "everysec" / "no"
std::optional<FsyncPolicy> parseFsyncPolicy(std::string_view text);

inline constexpr std::uint32_t kJournalFormatVersion = 2;
/// The header of the current version; version 1's has 16 bytes.
inline constexpr std::size_t kJournalHeaderBytes = 24;
inline constexpr std::size_t kJournalHeaderBytesV1 = 16;
inline constexpr std::size_t kRecordHeaderBytes = 20;
/// Longer records are taken as corruption (a frame update is a few MB at
/// most).
inline constexpr std::uint32_t kMaxRecordBytes = 256u << 20;

struct JournalRecord {
  std::uint64_t sequence = 0;
  std::uint32_t type = 0;
  std::string payload;
};

std::string encodeJournalHeader(std::uint64_t generation = 0);
std::string encodeJournalRecord(std::uint64_t sequence, std::uint32_t type,
                                std::string_view payload);

/// What was dropped from a journal's end.
struct JournalTail {
  std::uint64_t dropped_bytes = 0;
  /// Records in the dropped bytes, counted by following their length
  /// fields (an estimate when the lengths themselves are damaged); 0 when
  /// nothing was dropped.
  std::uint64_t dropped_records = 0;
  /// Why the first dropped record was refused ("torn: 12 of 4096 bytes",
  /// "CRC mismatch", ...); empty when nothing was dropped.
  std::string reason;
  bool clean() const { return dropped_bytes == 0; }
};

struct JournalContents {
  std::uint32_t version = kJournalFormatVersion;
  std::uint64_t generation = 0;        ///< 0 in version 1 files
  std::vector<JournalRecord> records;  ///< the valid prefix, in order
  std::uint64_t valid_bytes = 0;       ///< header plus the valid records
  JournalTail tail;
};

/// Parses a journal file's bytes. kInvalidArgument for a foreign file or an
/// unsupported version; a torn or corrupt header of a file shorter than a
/// header reads as empty with the bytes dropped (a crash while the journal
/// was created). `source` names the file in messages.
Result<JournalContents> parseJournal(std::string_view bytes, std::string_view source);

/// The generation in the header of the journal at `path`, read directly
/// from the disk (the fencing check of a cluster writer, before it appends
/// or snapshots): 0 for a version 1 file, kNotFound without the file,
/// kDataLoss for a foreign or torn header.
Result<std::uint64_t> readJournalGeneration(const std::string& path);

/// Appends records to one journal file under a fsync policy. Thread safe:
/// append() from one writer at a time (a session's lane) and syncIfDirty()
/// from the syncer thread may overlap; the fdatasync runs outside the lock
/// so appends do not wait for it.
///
/// The first failed write or sync makes the writer failed for good: every
/// later append() returns the same error (the journal's tail may be torn,
/// and appending after it would put good records behind garbage). The
/// owner then stops accepting writes for the session (read-only) until a
/// new journal is started.
class JournalWriter {
 public:
  /// Opens an existing journal whose first `valid_bytes` bytes were checked
  /// by parseJournal (a longer file is truncated to them first, dropping a
  /// torn tail) and whose next record gets `next_sequence`.
  static Result<std::unique_ptr<JournalWriter>> openExisting(
      FileSystem& fs, const std::string& path, std::uint64_t valid_bytes,
      std::uint64_t next_sequence, FsyncPolicy policy, std::uint64_t generation = 0);
  /// Replaces `path` atomically with an empty journal (header only, with
  /// `generation`) and opens it.
  static Result<std::unique_ptr<JournalWriter>> create(FileSystem& fs, const std::string& path,
                                                       std::uint64_t next_sequence,
                                                       FsyncPolicy policy,
                                                       std::uint64_t generation = 0);

  /// Appends one record with the next sequence (returned); under kAlways
  /// also syncs. On error nothing is promised about the record.
  Result<std::uint64_t> append(std::uint32_t type, std::string_view payload);
  /// Syncs when records were appended since the last sync (kEverySecond's
  /// background thread; harmless under the other policies).
  Status syncIfDirty();

  std::uint64_t nextSequence() const;
  std::uint64_t bytes() const;
  /// OK, or the error that made the writer fail.
  Status failure() const;
  FsyncPolicy policy() const { return policy_; }
  const std::string& path() const { return path_; }

 private:
  JournalWriter(std::unique_ptr<AppendFile> file, std::string path, std::uint64_t next_sequence,
                FsyncPolicy policy);

  const std::string path_;
  const FsyncPolicy policy_;
  mutable std::mutex mutex_;
  std::unique_ptr<AppendFile> file_;
  std::uint64_t next_sequence_;
  std::uint64_t bytes_;
  bool dirty_ = false;
  Status failure_;
};

/// kEverySecond's background thread: every `period` it syncs the journals
/// registered with it that changed. Holds them weakly (a closed session's
/// writer simply disappears). A sync failure is recorded in the writer
/// (it turns failed) and logged once.
class JournalSyncer {
 public:
  explicit JournalSyncer(std::chrono::milliseconds period = std::chrono::milliseconds(1000));
  ~JournalSyncer();  ///< syncs everything once more, then stops
  JournalSyncer(const JournalSyncer&) = delete;
  JournalSyncer& operator=(const JournalSyncer&) = delete;

  void add(const std::shared_ptr<JournalWriter>& writer);
  /// Syncs every registered journal now (also what the thread does).
  void syncAll();

 private:
  void loop();

  const std::chrono::milliseconds period_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::vector<std::weak_ptr<JournalWriter>> writers_;
  std::thread thread_;
};

}  // namespace semmap::persist
