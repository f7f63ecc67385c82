#pragma once

/// @file
/// The file layer every persistent write goes through (session journals and
/// snapshots, saved maps), so tests can make it fail exactly where a real
/// disk would (semmap/persist/fault_file_system.h: disk full, I/O errors,
/// power loss). writeFileAtomic() is the one way to replace a file safely.
///
/// Errors are Status values naming the operation, the path and the errno
/// text: kResourceExhausted for a full disk or quota (ENOSPC, EDQUOT),
/// kNotFound for a missing file where the call says so, kUnavailable for
/// every other I/O failure. Nothing here throws.
///
/// Durability vocabulary (POSIX): bytes written reach the kernel's page
/// cache and survive a crash of this process; AppendFile::sync()
/// (fdatasync) makes a file's bytes survive a power loss; a new or renamed
/// name survives a power loss only after syncDirectory() of its folder.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/result.h"

namespace semmap {

/// The Status for a failed system call: "<what> <path>: <strerror(err)>".
Status ioError(std::string_view what, const std::string& path, int err);

/// A file open for writing at its end. Not thread safe except that sync()
/// may run concurrently with append() (fdatasync and write on one
/// descriptor are independent), which the everysec journal policy uses.
class AppendFile {
 public:
  virtual ~AppendFile() = default;
  /// Writes all of `bytes` at the end (short writes are retried). On an
  /// error a prefix of `bytes` may have reached the file.
  virtual Status append(std::string_view bytes) = 0;
  /// fdatasync: the bytes appended so far survive a power loss.
  virtual Status sync() = 0;
  /// Bytes in the file (the size at open plus what was appended).
  virtual std::uint64_t size() const = 0;
  virtual const std::string& path() const = 0;
};

/// The operations persistence needs. Implementations are thread safe.
class FileSystem {
 public:
  virtual ~FileSystem() = default;

  /// The whole file; kNotFound when it does not exist.
  virtual Result<std::string> readFile(const std::string& path) = 0;
  /// Opens `path` for appending, creating it (empty) when missing; with
  /// `truncate` an existing file is emptied first.
  virtual Result<std::unique_ptr<AppendFile>> openAppend(const std::string& path,
                                                         bool truncate = false) = 0;
  /// Shortens the file to `size` bytes and syncs it.
  virtual Status truncate(const std::string& path, std::uint64_t size) = 0;
  /// rename(2): atomically replaces `to`. Durable after syncDirectory().
  virtual Status rename(const std::string& from, const std::string& to) = 0;
  /// Removes a file; a missing file is not an error.
  virtual Status removeFile(const std::string& path) = 0;
  /// fsync of a directory: names created, renamed or removed in it survive
  /// a power loss.
  virtual Status syncDirectory(const std::string& path) = 0;
  /// mkdir -p. New folders are synced into their parents.
  virtual Status createDirectories(const std::string& path) = 0;
  /// Removes a folder and everything in it; missing is not an error.
  virtual Status removeAll(const std::string& path) = 0;
  /// Names (not paths) of the entries of a folder, sorted; kNotFound when
  /// it does not exist.
  virtual Result<std::vector<std::string>> listDirectory(const std::string& path) = 0;
  virtual bool exists(const std::string& path) = 0;
};

/// The real file system (POSIX calls). One shared instance.
std::shared_ptr<FileSystem> posixFileSystem();

/// Replaces `path` with `bytes` so that after a crash or power loss at any
/// moment the path holds either its old content or all of the new one:
/// writes `<path>.tmp`, syncs it, renames it over `path` and syncs the
/// folder. On failure the temporary file is removed (best effort) and the
/// old content is untouched.
Status writeFileAtomic(FileSystem& fs, const std::string& path, std::string_view bytes);

/// The folder part of a path ("." for a bare name).
std::string parentDirectory(const std::string& path);

/// OK when `dir` exists (or, with `create`, could be created), is a folder
/// and a file can be created, synced and removed in it; otherwise an error
/// naming the path and the reason (for start-up checks of --data-dir and
/// --map-dir).
Status checkWritableDirectory(FileSystem& fs, const std::string& dir, bool create);

}  // namespace semmap
