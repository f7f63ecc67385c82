#pragma once

/// @file
/// A FileSystem over another one (normally the real one, in a test's temp
/// folder) that fails on request and can emulate a power loss. Used by the
/// persistence and server tests; it is in the library, not the tests, so
/// every test binary that starts a server can inject faults into it.

#include <cerrno>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "semmap/core/file_system.h"

namespace semmap::persist {

/// What to break. Faults apply to paths containing `path_contains` (empty =
/// every path) until cleared.
struct FaultPlan {
  /// Disk full after this many more appended bytes (over all files): the
  /// append that crosses the budget writes what fits, then fails with
  /// `write_errno`, as write(2) does on a full disk.
  std::optional<std::uint64_t> write_budget_bytes;
  int write_errno = ENOSPC;
  /// Every sync() of a file fails with `sync_errno` (EIO: the page cache
  /// could not be written back).
  bool fail_sync = false;
  int sync_errno = EIO;
  /// Opening a file for writing fails with `open_errno`.
  bool fail_open = false;
  int open_errno = EIO;
  /// rename() fails with `rename_errno`.
  bool fail_rename = false;
  int rename_errno = EIO;
  std::string path_contains;
};

/// Thread safe. The power-loss model, kept beside the real files:
///  - a file's content survives a power loss as of its last successful
///    sync() (or truncate(), which syncs), never later bytes;
///  - a file name created, renamed or removed survives only after a
///    successful syncDirectory() of its folder; until then the folder
///    keeps its previous entry (the old file, or nothing);
///  - folders themselves are taken as durable once created (the server
///    creates its folders at start-up and syncs them into their parents).
/// Files that existed before this object first saw them count as durable.
class FaultInjectingFileSystem final : public FileSystem {
 public:
  explicit FaultInjectingFileSystem(std::shared_ptr<FileSystem> base = posixFileSystem());

  void setFaults(const FaultPlan& plan);
  void clearFaults();

  /// Rewrites the real files to what would be on the disk after a power
  /// loss now (see the class comment), and forgets everything unsynced.
  /// Files must not be open for writing while it runs (close the writers
  /// first, as a dead process would).
  Status simulatePowerLoss();

  /// Counters, for tests.
  std::uint64_t syncCalls() const;
  std::uint64_t appendedBytes() const;

  Result<std::string> readFile(const std::string& path) override;
  Result<std::unique_ptr<AppendFile>> openAppend(const std::string& path,
                                                 bool truncate = false) override;
  Status truncate(const std::string& path, std::uint64_t size) override;
  Status rename(const std::string& from, const std::string& to) override;
  Status removeFile(const std::string& path) override;
  Status syncDirectory(const std::string& path) override;
  Status createDirectories(const std::string& path) override;
  Status removeAll(const std::string& path) override;
  Result<std::vector<std::string>> listDirectory(const std::string& path) override;
  bool exists(const std::string& path) override;

 private:
  class File;
  friend class File;
  struct Inode {
    std::string synced;  ///< content as of the last sync
  };

  bool applies(const std::string& path) const;
  /// The inode behind a live name, registering an untracked existing file
  /// as durable.
  int inodeOfLocked(const std::string& path);
  Status onAppend(const std::string& path, std::uint64_t bytes, std::uint64_t* allowed);
  Status onSync(const std::string& path, int inode);

  std::shared_ptr<FileSystem> base_;
  mutable std::mutex mutex_;
  FaultPlan plan_;
  bool has_plan_ = false;
  std::map<int, Inode> inodes_;
  std::map<std::string, int> live_;     ///< name -> inode now
  std::map<std::string, int> durable_;  ///< name -> inode after a power loss
  int next_inode_ = 1;
  std::uint64_t sync_calls_ = 0;
  std::uint64_t appended_bytes_ = 0;
};

}  // namespace semmap::persist
