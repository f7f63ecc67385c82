#include "semmap/persist/session_store.h"

#include <sys/stat.h>

#include <chrono>
#include <cstring>
#include <filesystem>

#include <spdlog/spdlog.h>

namespace semmap::persist {
namespace {

double unixNowS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string join(const std::string& a, const std::string& b) {
  return (std::filesystem::path(a) / b).string();
}

}  // namespace

std::string encodeFrameRecord(std::uint64_t frame_sequence, std::string_view update_bytes) {
  std::string out;
  out.reserve(8 + update_bytes.size());
  out.append(reinterpret_cast<const char*>(&frame_sequence), sizeof(frame_sequence));
  out.append(update_bytes);
  return out;
}

Result<FrameRecord> decodeFrameRecord(std::string_view payload) {
  if (payload.size() < 8)
    return dataLossError("frame record of " + std::to_string(payload.size()) +
                         " bytes is too short");
  FrameRecord r;
  std::memcpy(&r.frame_sequence, payload.data(), 8);
  r.update_bytes = payload.substr(8);
  return r;
}

// ---------------------------------------------------------------- SessionLog

SessionLog::SessionLog(std::shared_ptr<FileSystem> fs, std::string id, std::string folder,
                       FsyncPolicy policy, std::shared_ptr<JournalWriter> journal,
                       std::uint64_t snapshot_sequence, JournalSyncer* syncer,
                       std::uint64_t generation)
    : fs_(std::move(fs)),
      id_(std::move(id)),
      folder_(std::move(folder)),
      policy_(policy),
      syncer_(syncer),
      generation_(generation),
      journal_(std::move(journal)),
      snapshot_sequence_(snapshot_sequence) {
  if (syncer_ != nullptr) syncer_->add(journal_);
}

Status SessionLog::checkFence() const {
  if (generation_ == 0) return okStatus();
  const std::string path = join(folder_, kJournalFileName);
  Result<std::uint64_t> on_disk = readJournalGeneration(path);
  // A missing or unreadable journal is the write's own problem to report.
  if (!on_disk.isOk() || *on_disk <= generation_) return okStatus();
  return unavailableError("session '" + id_ + "' was taken over: its journal has generation " +
                          std::to_string(*on_disk) + ", this writer " +
                          std::to_string(generation_) + " (stale writers are refused)");
}

Result<std::uint64_t> SessionLog::appendFrame(std::uint64_t frame_sequence,
                                              std::string_view update_bytes) {
  std::shared_ptr<JournalWriter> journal;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!failure_.isOk()) return failure_;
    journal = journal_;
  }
  // Not a failure of the log: the disk is fine, the session is someone
  // else's now.
  SEMMAP_RETURN_IF_ERROR(checkFence());
  Result<std::uint64_t> seq = journal->append(static_cast<std::uint32_t>(RecordType::kFrameUpdate),
                                              encodeFrameRecord(frame_sequence, update_bytes));
  if (!seq.isOk()) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (failure_.isOk()) failure_ = seq.status();
  }
  return seq;
}

Status SessionLog::snapshot(SessionMetadata meta, std::string_view map_bytes) {
  std::shared_ptr<JournalWriter> journal;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    journal = journal_;
  }
  SEMMAP_RETURN_IF_ERROR(checkFence());
  const std::uint64_t last = journal->nextSequence() - 1;
  meta.journal_sequence = last;
  meta.snapshot_unix_s = unixNowS();
  auto fail = [&](const Status& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    failure_ = s;
    return s;
  };
  if (Status s =
          writeFileAtomic(*fs_, join(folder_, kSnapshotFileName), encodeSnapshot(meta, map_bytes));
      !s.isOk())
    return fail(s);
  Result<std::unique_ptr<JournalWriter>> fresh =
      JournalWriter::create(*fs_, join(folder_, kJournalFileName), last + 1, policy_, generation_);
  if (!fresh.isOk()) return fail(fresh.status());
  std::shared_ptr<JournalWriter> next = std::move(fresh).value();
  if (syncer_ != nullptr) syncer_->add(next);
  std::lock_guard<std::mutex> lock(mutex_);
  journal_ = std::move(next);
  snapshot_sequence_ = last;
  // Everything acknowledged is in the new snapshot: a log that had failed
  // (say, a full disk since freed) is writable again.
  failure_ = okStatus();
  return okStatus();
}

std::uint64_t SessionLog::journalBytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::uint64_t bytes = journal_->bytes();
  return bytes > kJournalHeaderBytes ? bytes - kJournalHeaderBytes : 0;
}

std::uint64_t SessionLog::recordsSinceSnapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return journal_->nextSequence() - 1 - snapshot_sequence_;
}

std::uint64_t SessionLog::lastSequence() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return journal_->nextSequence() - 1;
}

Status SessionLog::failure() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return failure_;
}

// -------------------------------------------------------------- SessionStore

Status SessionStore::Options::validate() const {
  if (data_dir.empty()) return invalidArgumentError("data_dir: missing");
  if (sync_period.count() <= 0)
    return invalidArgumentError("sync_period " + std::to_string(sync_period.count()) +
                                " ms must be > 0");
  return okStatus();
}

SessionStore::SessionStore(std::shared_ptr<FileSystem> fs, Options options)
    : fs_(std::move(fs)), options_(std::move(options)) {
  if (options_.fsync_policy == FsyncPolicy::kEverySecond)
    syncer_ = std::make_unique<JournalSyncer>(options_.sync_period);
}

SessionStore::~SessionStore() = default;

Result<std::unique_ptr<SessionStore>> SessionStore::open(std::shared_ptr<FileSystem> fs,
                                                         const Options& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_RETURN_IF_ERROR(checkWritableDirectory(*fs, options.data_dir, /*create=*/true)
                             .withContext("--data-dir " + options.data_dir));
  const std::string sessions = join(options.data_dir, "sessions");
  SEMMAP_RETURN_IF_ERROR(fs->createDirectories(sessions).withContext("--data-dir"));
  return std::unique_ptr<SessionStore>(new SessionStore(std::move(fs), options));
}

std::string SessionStore::sessionFolder(const std::string& id) const {
  return join(join(options_.data_dir, "sessions"), id);
}

Result<std::vector<std::string>> SessionStore::list() {
  SEMMAP_ASSIGN_OR_RETURN(std::vector<std::string> names,
                          fs_->listDirectory(join(options_.data_dir, "sessions")));
  std::vector<std::string> ids;
  for (std::string& name : names) {
    if (fs_->exists(join(sessionFolder(name), kSnapshotFileName))) ids.push_back(std::move(name));
  }
  return ids;
}

bool SessionStore::contains(const std::string& id) {
  return fs_->exists(join(sessionFolder(id), kSnapshotFileName));
}

Result<std::shared_ptr<SessionLog>> SessionStore::create(const SessionMetadata& meta_in,
                                                         std::string_view map_bytes,
                                                         std::uint64_t generation) {
  const std::string folder = sessionFolder(meta_in.session_id);
  if (fs_->exists(join(folder, kSnapshotFileName)))
    return alreadyExistsError("session '" + meta_in.session_id + "' already has files in " +
                              folder);
  SEMMAP_RETURN_IF_ERROR(fs_->createDirectories(folder));
  SessionMetadata meta = meta_in;
  meta.journal_sequence = 0;
  meta.snapshot_unix_s = unixNowS();
  SEMMAP_RETURN_IF_ERROR(
      writeFileAtomic(*fs_, join(folder, kSnapshotFileName), encodeSnapshot(meta, map_bytes)));
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<JournalWriter> journal,
                          JournalWriter::create(*fs_, join(folder, kJournalFileName), 1,
                                                options_.fsync_policy, generation));
  return std::shared_ptr<SessionLog>(new SessionLog(fs_, meta.session_id, folder,
                                                    options_.fsync_policy, std::move(journal), 0,
                                                    syncer_.get(), generation));
}

Result<SessionStore::Loaded> SessionStore::load(const std::string& id, std::uint64_t generation) {
  const std::string folder = sessionFolder(id);
  const std::string snapshot_path = join(folder, kSnapshotFileName);
  const std::string journal_path = join(folder, kJournalFileName);
  SEMMAP_ASSIGN_OR_RETURN(const std::string snapshot_bytes, fs_->readFile(snapshot_path));
  SEMMAP_ASSIGN_OR_RETURN(Snapshot snapshot, decodeSnapshot(snapshot_bytes, snapshot_path));
  if (snapshot.meta.session_id != id) {
    return dataLossError(snapshot_path + ": holds session '" + snapshot.meta.session_id +
                         "', not '" + id + "'");
  }
  Loaded out;
  out.meta = std::move(snapshot.meta);
  out.map_bytes = std::move(snapshot.map_bytes);
  const std::uint64_t base = out.meta.journal_sequence;

  JournalContents journal;
  bool reusable = false;  // the file's valid prefix can be appended to
  Result<std::string> journal_bytes = fs_->readFile(journal_path);
  if (journal_bytes.isOk()) {
    Result<JournalContents> parsed = parseJournal(*journal_bytes, journal_path);
    if (parsed.isOk()) {
      journal = std::move(parsed).value();
      reusable = journal.valid_bytes >= kJournalHeaderBytesV1;
      if (generation != 0 && journal.generation > generation) {
        return unavailableError(
            "session '" + id + "' is held by a newer owner (journal generation " +
            std::to_string(journal.generation) + " > " + std::to_string(generation) + ")");
      }
      // A new owner starts a journal of its own generation, which fences
      // the previous one (its appends go to the replaced file and its
      // checks see the newer generation).
      if (journal.generation != generation) reusable = false;
    } else {
      journal.tail.dropped_bytes = journal_bytes->size();
      journal.tail.dropped_records = 0;
      journal.tail.reason = parsed.status().message();
    }
  } else if (journal_bytes.status().code() != StatusCode::kNotFound) {
    return journal_bytes.status();
  }
  // Records up to the snapshot's are already in its map (the crash came
  // between writing the snapshot and starting the new journal).
  std::size_t first = 0;
  while (first < journal.records.size() && journal.records[first].sequence <= base) ++first;
  if (first > 0) reusable = false;  // a stale journal: start a fresh one
  if (first < journal.records.size() && journal.records[first].sequence != base + 1) {
    // A gap: records between the snapshot and these are missing, so none
    // of them can be applied.
    journal.tail.reason = "record " + std::to_string(journal.records[first].sequence) +
                          " follows the snapshot's " + std::to_string(base) +
                          (journal.tail.reason.empty() ? "" : "; then " + journal.tail.reason);
    journal.tail.dropped_records += journal.records.size() - first;
    journal.records.resize(first);
    reusable = false;
  }
  for (std::size_t i = first; i < journal.records.size(); ++i)
    out.records.push_back(std::move(journal.records[i]));
  out.tail = journal.tail;
  const std::uint64_t last = out.records.empty() ? base : out.records.back().sequence;
  if (!out.tail.clean()) {
    spdlog::warn(
        "[session {}] journal {}: dropped {} record(s), {} bytes, at its end ({}); restored "
        "through record {}",
        id, journal_path, out.tail.dropped_records, out.tail.dropped_bytes, out.tail.reason, last);
  }

  std::unique_ptr<JournalWriter> writer;
  if (reusable) {
    SEMMAP_ASSIGN_OR_RETURN(
        writer, JournalWriter::openExisting(*fs_, journal_path, journal.valid_bytes, last + 1,
                                            options_.fsync_policy, generation));
    out.log = std::shared_ptr<SessionLog>(new SessionLog(fs_, id, folder, options_.fsync_policy,
                                                         std::move(writer), base, syncer_.get(),
                                                         generation));
  } else {
    out.log.reset();
  }
  if (!out.log) {
    // One atomic replacement: the header of this writer's generation and
    // the records still to be folded into a snapshot.
    std::string bytes = encodeJournalHeader(generation);
    for (const JournalRecord& r : out.records)
      bytes += encodeJournalRecord(r.sequence, r.type, r.payload);
    SEMMAP_RETURN_IF_ERROR(writeFileAtomic(*fs_, journal_path, bytes));
    SEMMAP_ASSIGN_OR_RETURN(writer,
                            JournalWriter::openExisting(*fs_, journal_path, bytes.size(), last + 1,
                                                        options_.fsync_policy, generation));
    out.log = std::shared_ptr<SessionLog>(new SessionLog(fs_, id, folder, options_.fsync_policy,
                                                         std::move(writer), base, syncer_.get(),
                                                         generation));
  }
  return out;
}

Status SessionStore::remove(const std::string& id) {
  SEMMAP_RETURN_IF_ERROR(fs_->removeAll(sessionFolder(id)));
  return fs_->syncDirectory(join(options_.data_dir, "sessions"));
}

Result<double> SessionStore::snapshotTimeUnixS(const std::string& id) {
  const std::string path = join(sessionFolder(id), kSnapshotFileName);
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    return notFoundError("session '" + id + "' has no snapshot " + path);
  return static_cast<double>(st.st_mtim.tv_sec) + 1e-9 * static_cast<double>(st.st_mtim.tv_nsec);
}

void SessionStore::syncAll() {
  if (syncer_) syncer_->syncAll();
}

}  // namespace semmap::persist
