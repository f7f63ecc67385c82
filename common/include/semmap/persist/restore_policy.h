#pragma once

/// @file
/// Which persisted sessions a starting server brings back. One decision
/// point, so that a cluster can restore only the sessions it holds a lease
/// on (the scale-out issue) without touching the restore code.

#include <memory>
#include <string>
#include <string_view>

namespace semmap::persist {

/// Asked once per session found in the data folder, before its files are
/// read. Implementations must be thread safe (restore may run in parallel).
class RestorePolicy {
 public:
  virtual ~RestorePolicy() = default;
  /// True to load the session now; false leaves its files alone (another
  /// server may own them).
  virtual bool shouldRestore(const std::string& session_id) = 0;
  virtual std::string_view name() const = 0;
};

/// A single server owns its data folder: every session comes back.
class RestoreAll final : public RestorePolicy {
 public:
  bool shouldRestore(const std::string&) override { return true; }
  std::string_view name() const override { return "all"; }
};

inline std::shared_ptr<RestorePolicy> restoreAllPolicy() {
  return std::make_shared<RestoreAll>();
}

}  // namespace semmap::persist
