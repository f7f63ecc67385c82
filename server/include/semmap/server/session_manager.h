#pragma once

/// @file
/// The table of open sessions (see session.h for one session): ids,
/// limits, close and idle expiry.
///
/// Thread safe (one mutex held briefly); a Session stays alive while anyone
/// holds its shared_ptr, even after close (a closed session rejects new
/// work).

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/map/semantic_map.h"
#include "semmap/server/model_registry.h"
#include "semmap/server/session.h"
#include "semmap/server/worker_pool.h"

namespace semmap::server {

/// Whether finding a session counts as using it (idle timeout).
enum class SessionAccess { kUse, kPeek };

class SessionManager {
 public:
  struct Options {
    static constexpr int kDefaultMaxSessions = 16;
    int max_sessions = kDefaultMaxSessions;
    /// Sessions one tenant may hold open (owner non-empty); 0 = only
    /// max_sessions applies.
    int max_sessions_per_tenant = 0;
    double idle_timeout_s = 600.0;  ///< 0 = never expire
    Status validate() const;
  };

  SessionManager(Options options, WorkerPool& pool) : options_(options), pool_(pool) {}

  /// Ids are 1..64 characters of [A-Za-z0-9._-], scoped per `owner` (the
  /// table's key is Session::keyOf(owner, id)); empty `requested_id` gets
  /// a server-assigned one with 128 random bits from getrandom. kAlreadyExists
  /// for an id the owner already uses, kResourceExhausted at max_sessions or
  /// max_sessions_per_tenant (naming the limit), kInvalidArgument for a
  /// malformed id.
  Result<std::shared_ptr<Session>> create(const std::string& owner, const std::string& requested_id,
                                          std::shared_ptr<const Model> model, SemanticMap map,
                                          bool imported, int label_stride = 1,
                                          FloorOptions floor = {});
  /// By key (Session::key()); kNotFound naming the id part. kUse touches
  /// the session (restarts its idle timer); kPeek, for reads that are not
  /// use (GetSession, ListSessions, internal checks), does not.
  Result<std::shared_ptr<Session>> get(const std::string& key,
                                       SessionAccess access = SessionAccess::kUse);
  std::vector<std::shared_ptr<Session>> list() const;
  /// Removes and marks closed; kNotFound when unknown.
  Result<std::shared_ptr<Session>> close(const std::string& key);
  /// Closes sessions idle longer than the timeout that have no open stream
  /// and no queued frame. Returns their ids.
  std::vector<std::string> expireIdle();
  /// Idle sessions (as expireIdle judges them) without removing them.
  std::vector<std::shared_ptr<Session>> idleSessions() const;
  /// Removes `session` if it is still the one under its id and still idle
  /// (no stream, nothing queued); for unloading after its snapshot.
  bool removeIfIdle(const std::shared_ptr<Session>& session);
  /// Closes everything (shutdown).
  void closeAll();
  int size() const;

  /// kInvalidArgument unless `id` is a well-formed session id.
  static Status validateId(const std::string& id);

 private:
  std::string newIdLocked(const std::string& owner);

  Options options_;
  WorkerPool& pool_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
};

}  // namespace semmap::server
