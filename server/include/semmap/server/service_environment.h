#pragma once

/// @file
/// What the service writes files through and which persisted sessions it
/// restores: the real disk and "all" in production; tests inject a
/// FaultInjectingFileSystem (disk full, I/O errors, power loss) or another
/// restore policy here.

#include <memory>

#include "semmap/core/file_system.h"
#include "semmap/persist/restore_policy.h"

namespace semmap::server {

struct ServiceEnvironment {
  std::shared_ptr<FileSystem> file_system = posixFileSystem();
  std::shared_ptr<persist::RestorePolicy> restore_policy = persist::restoreAllPolicy();
};

}  // namespace semmap::server
