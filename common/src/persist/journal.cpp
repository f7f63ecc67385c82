#include "semmap/persist/journal.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <spdlog/spdlog.h>

#include "semmap/core/internal/byte_io.h"
#include "semmap/persist/crc32c.h"

namespace semmap::persist {
namespace {

constexpr char kMagic[8] = {'S', 'E', 'M', 'M', 'A', 'P', 'J', 'L'};

using internal::appendRaw;
using internal::loadRaw;

std::uint32_t recordCrc(std::string_view header_after_crc, std::string_view length,
                        std::string_view payload) {
  std::uint32_t crc = crc32c(length);
  crc = crc32c(header_after_crc, crc);
  return crc32c(payload, crc);
}

// Counts the records in a dropped tail by following length fields.
std::uint64_t countRecords(std::string_view bytes, std::size_t at) {
  std::uint64_t n = 0;
  while (at < bytes.size()) {
    ++n;
    if (bytes.size() - at < kRecordHeaderBytes) break;
    const std::uint32_t length = loadRaw<std::uint32_t>(bytes, at);
    if (length > kMaxRecordBytes) break;
    at += kRecordHeaderBytes + length;
  }
  return n;
}

}  // namespace

std::string_view toString(FsyncPolicy policy) {
  switch (policy) {
    case FsyncPolicy::kAlways:
      return "always";
    case FsyncPolicy::kEverySecond:
      return "everysec";
    case FsyncPolicy::kNever:
      return "no";
  }
  return "?";
}

std::optional<FsyncPolicy> parseFsyncPolicy(std::string_view text) {
  if (text == "always") return FsyncPolicy::kAlways;
  if (text == "everysec") return FsyncPolicy::kEverySecond;
  if (text == "no") return FsyncPolicy::kNever;
  return std::nullopt;
}

std::string encodeJournalHeader(std::uint64_t generation) {
  std::string out(kMagic, sizeof(kMagic));
  appendRaw(out, kJournalFormatVersion);
  appendRaw(out, std::uint32_t{0});
  appendRaw(out, generation);
  return out;
}

Result<std::uint64_t> readJournalGeneration(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT) return notFoundError(path + ": no journal");
    return unavailableError(path + ": " + std::strerror(errno));
  }
  char header[kJournalHeaderBytes];
  const ssize_t n = ::pread(fd, header, sizeof(header), 0);
  ::close(fd);
  const std::string_view bytes(header, n > 0 ? static_cast<std::size_t>(n) : 0);
  if (bytes.size() < kJournalHeaderBytesV1 || std::memcmp(header, kMagic, sizeof(kMagic)) != 0)
    return dataLossError(path + ": no journal header");
  const std::uint32_t version = loadRaw<std::uint32_t>(bytes, 8);
  if (version == 1) return std::uint64_t{0};
  if (bytes.size() < kJournalHeaderBytes) return dataLossError(path + ": torn journal header");
  return loadRaw<std::uint64_t>(bytes, 16);
}

std::string encodeJournalRecord(std::uint64_t sequence, std::uint32_t type,
                                std::string_view payload) {
  std::string out;
  out.reserve(kRecordHeaderBytes + payload.size());
  appendRaw(out, static_cast<std::uint32_t>(payload.size()));
  appendRaw(out, std::uint32_t{0});  // CRC, filled below
  appendRaw(out, sequence);
  appendRaw(out, type);
  out.append(payload);
  const std::uint32_t crc =
      recordCrc(std::string_view(out).substr(8, 12), std::string_view(out).substr(0, 4), payload);
  std::memcpy(out.data() + 4, &crc, sizeof(crc));
  return out;
}

Result<JournalContents> parseJournal(std::string_view bytes, std::string_view source_view) {
  const std::string source(source_view);
  JournalContents out;
  const bool v1 = bytes.size() >= 12 && std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) == 0 &&
                  loadRaw<std::uint32_t>(bytes, 8) == 1;
  const std::size_t header_bytes = v1 ? kJournalHeaderBytesV1 : kJournalHeaderBytes;
  if (bytes.size() < header_bytes) {
    // Only a crash while the header was written leaves this; the header is
    // written atomically, so say what it is but do not refuse the session.
    if (bytes.size() > 0 &&
        std::memcmp(bytes.data(), kMagic, std::min(bytes.size(), sizeof(kMagic))) != 0) {
      return invalidArgumentError(source + ": not a semmap journal (no SEMMAPJL magic)");
    }
    out.tail.dropped_bytes = bytes.size();
    out.tail.reason = "the file is shorter than a journal header";
    return out;
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    return invalidArgumentError(source + ": not a semmap journal (no SEMMAPJL magic)");
  const std::uint32_t version = loadRaw<std::uint32_t>(bytes, 8);
  if (version < 1 || version > kJournalFormatVersion) {
    return invalidArgumentError(source + ": journal format version " + std::to_string(version) +
                                " is not supported (this build reads 1 to " +
                                std::to_string(kJournalFormatVersion) + ")");
  }
  if (loadRaw<std::uint32_t>(bytes, 12) != 0)
    return invalidArgumentError(source + ": journal header's reserved field is not 0");
  out.version = version;
  out.generation = version >= 2 ? loadRaw<std::uint64_t>(bytes, 16) : 0;
  std::size_t at = header_bytes;
  std::string reason;
  while (at < bytes.size()) {
    const std::size_t left = bytes.size() - at;
    if (left < kRecordHeaderBytes) {
      reason = "torn record header (" + std::to_string(left) + " of " +
               std::to_string(kRecordHeaderBytes) + " bytes)";
      break;
    }
    const std::uint32_t length = loadRaw<std::uint32_t>(bytes, at);
    const std::uint32_t stored_crc = loadRaw<std::uint32_t>(bytes, at + 4);
    const std::uint64_t sequence = loadRaw<std::uint64_t>(bytes, at + 8);
    const std::uint32_t type = loadRaw<std::uint32_t>(bytes, at + 16);
    if (length > kMaxRecordBytes) {
      reason = "record length " + std::to_string(length) + " exceeds the limit";
      break;
    }
    if (left - kRecordHeaderBytes < length) {
      reason = "torn record (" + std::to_string(left - kRecordHeaderBytes) + " of " +
               std::to_string(length) + " payload bytes)";
      break;
    }
    const std::string_view payload = bytes.substr(at + kRecordHeaderBytes, length);
    if (recordCrc(bytes.substr(at + 8, 12), bytes.substr(at, 4), payload) != stored_crc) {
      reason = "CRC mismatch in record " + std::to_string(sequence);
      break;
    }
    if (!out.records.empty() && sequence != out.records.back().sequence + 1) {
      reason = "sequence " + std::to_string(sequence) + " follows " +
               std::to_string(out.records.back().sequence);
      break;
    }
    out.records.push_back({sequence, type, std::string(payload)});
    at += kRecordHeaderBytes + length;
  }
  out.valid_bytes = at;
  if (at < bytes.size()) {
    out.tail.dropped_bytes = bytes.size() - at;
    out.tail.dropped_records = countRecords(bytes, at);
    out.tail.reason = std::move(reason);
  }
  return out;
}

JournalWriter::JournalWriter(std::unique_ptr<AppendFile> file, std::string path,
                             std::uint64_t next_sequence, FsyncPolicy policy)
    : path_(std::move(path)),
      policy_(policy),
      file_(std::move(file)),
      next_sequence_(next_sequence),
      bytes_(file_->size()) {}

Result<std::unique_ptr<JournalWriter>> JournalWriter::openExisting(
    FileSystem& fs, const std::string& path, std::uint64_t valid_bytes, std::uint64_t next_sequence,
    FsyncPolicy policy, std::uint64_t generation) {
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<AppendFile> file, fs.openAppend(path));
  if (file->size() != valid_bytes) {
    file.reset();
    SEMMAP_RETURN_IF_ERROR(fs.truncate(path, valid_bytes));
    SEMMAP_ASSIGN_OR_RETURN(file, fs.openAppend(path));
  }
  if (file->size() < kJournalHeaderBytesV1) {
    // Nothing valid at all: start the file over with a header.
    file.reset();
    SEMMAP_RETURN_IF_ERROR(writeFileAtomic(fs, path, encodeJournalHeader(generation)));
    SEMMAP_ASSIGN_OR_RETURN(file, fs.openAppend(path));
  }
  return std::unique_ptr<JournalWriter>(
      new JournalWriter(std::move(file), path, next_sequence, policy));
}

Result<std::unique_ptr<JournalWriter>> JournalWriter::create(FileSystem& fs,
                                                             const std::string& path,
                                                             std::uint64_t next_sequence,
                                                             FsyncPolicy policy,
                                                             std::uint64_t generation) {
  SEMMAP_RETURN_IF_ERROR(writeFileAtomic(fs, path, encodeJournalHeader(generation)));
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<AppendFile> file, fs.openAppend(path));
  return std::unique_ptr<JournalWriter>(
      new JournalWriter(std::move(file), path, next_sequence, policy));
}

Result<std::uint64_t> JournalWriter::append(std::uint32_t type, std::string_view payload) {
  if (payload.size() > kMaxRecordBytes) {
    return invalidArgumentError("journal record of " + std::to_string(payload.size()) +
                                " bytes exceeds the limit of " + std::to_string(kMaxRecordBytes));
  }
  std::uint64_t sequence = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!failure_.isOk()) return failure_;
    sequence = next_sequence_;
    const std::string record = encodeJournalRecord(sequence, type, payload);
    if (Status s = file_->append(record); !s.isOk()) {
      failure_ = s;
      return s;
    }
    bytes_ += record.size();
    ++next_sequence_;
    dirty_ = true;
    if (policy_ != FsyncPolicy::kAlways) return sequence;
    dirty_ = false;
  }
  // kAlways: outside the lock, like the syncer's, so a concurrent
  // syncIfDirty never waits behind this one while holding it.
  if (Status s = file_->sync(); !s.isOk()) {
    std::lock_guard<std::mutex> lock(mutex_);
    failure_ = s;
    return s;
  }
  return sequence;
}

Status JournalWriter::syncIfDirty() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!failure_.isOk()) return failure_;
    if (!dirty_) return okStatus();
    dirty_ = false;
  }
  if (Status s = file_->sync(); !s.isOk()) {
    std::lock_guard<std::mutex> lock(mutex_);
    failure_ = s;
    return s;
  }
  return okStatus();
}

std::uint64_t JournalWriter::nextSequence() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return next_sequence_;
}

std::uint64_t JournalWriter::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_;
}

Status JournalWriter::failure() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return failure_;
}

JournalSyncer::JournalSyncer(std::chrono::milliseconds period)
    : period_(period), thread_([this] { loop(); }) {}

JournalSyncer::~JournalSyncer() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
  syncAll();
}

void JournalSyncer::add(const std::shared_ptr<JournalWriter>& writer) {
  std::lock_guard<std::mutex> lock(mutex_);
  writers_.push_back(writer);
}

void JournalSyncer::syncAll() {
  std::vector<std::shared_ptr<JournalWriter>> live;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::erase_if(writers_, [](const std::weak_ptr<JournalWriter>& w) { return w.expired(); });
    for (const auto& w : writers_) {
      if (auto p = w.lock()) live.push_back(std::move(p));
    }
  }
  for (const auto& writer : live) {
    const bool was_ok = writer->failure().isOk();
    const Status s = writer->syncIfDirty();
    if (!s.isOk() && was_ok) spdlog::error("journal sync failed: {}", s.toString());
  }
}

void JournalSyncer::loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    cv_.wait_for(lock, period_, [this] { return stop_; });
    if (stop_) break;
    lock.unlock();
    syncAll();
    lock.lock();
  }
}

}  // namespace semmap::persist
