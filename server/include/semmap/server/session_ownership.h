#pragma once

/// @file
/// Which replica of a cluster owns which session (docs/operations.md,
/// "Replicas behind a proxy"). Replicas share one data folder; etcd decides
/// who may write a session's files:
///
///   lease       each replica holds one etcd lease of `lease_ttl_s`, kept
///               alive every third of it; a replica that dies or stalls
///               stops renewing and etcd drops the lease with its keys
///   ownership   key `<key_prefix><session key>` = the owner's advertised
///               address, attached to the owner's lease, created only if
///               absent (a transaction), so one replica at a time holds it
///   generation  the key's create revision: it increases with every new
///               owner, goes into the session's journal and snapshot, and a
///               writer holding an older one is refused (fencing)
///   hand-over   a replica asked for a session a live peer owns (the proxy's
///               hash moved the key back to it: a replica that returned)
///               leaves `<handover_prefix><session key>` = its address on
///               its lease; the owner gives the session up once it is idle
///               (no stream, nothing queued): snapshot, unload, release
///
/// While etcd is unreachable: no session can be taken (new sessions and
/// first calls are UNAVAILABLE); a replica keeps writing the sessions it
/// owns until its lease would have expired counted from the last keep-alive
/// etcd answered (minus a margin), then refuses their frames (read-only)
/// and forgets its ownerships; once etcd answers again it takes a new lease
/// and sessions are taken again on their next call.
///
/// No gRPC, no protobuf. Thread safe.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/server/etcd_client.h"

namespace semmap::server {

struct OwnershipOptions {
  static constexpr std::int64_t kDefaultLeaseTtlS = 10;
  static constexpr const char* kDefaultKeyPrefix = "/semmap/sessions/";
  static constexpr const char* kDefaultHandoverPrefix = "/semmap/handover/";

  EtcdOptions etcd;
  /// This replica's gRPC address as others reach it (the value of its keys).
  std::string advertise_address;
  std::int64_t lease_ttl_s = kDefaultLeaseTtlS;
  std::string key_prefix = kDefaultKeyPrefix;
  std::string handover_prefix = kDefaultHandoverPrefix;
  Status validate() const;
};

/// What a failed acquire() knows about the owner (empty when etcd did not
/// answer).
struct SessionOwnerInfo {
  std::string owner_address;
  std::int64_t generation = 0;
};

class SessionOwnership {
 public:
  /// Starts the keep-alive thread. A first lease is asked for at once; when
  /// etcd is unreachable the replica starts anyway (owning nothing) and the
  /// thread keeps trying.
  static Result<std::unique_ptr<SessionOwnership>> start(const OwnershipOptions& options);
  /// Stops the thread; the lease is left to expire (releaseAll() revokes).
  ~SessionOwnership();
  SessionOwnership(const SessionOwnership&) = delete;
  SessionOwnership& operator=(const SessionOwnership&) = delete;

  /// Takes `session_key` for this replica, or confirms it holds it: its
  /// generation. kUnavailable when a peer holds it (`owner` filled, the
  /// message names the address), when etcd is unreachable, or while this
  /// replica has no valid lease.
  Result<std::int64_t> acquire(const std::string& session_key, SessionOwnerInfo* owner = nullptr);
  /// OK while this replica holds `session_key` at `generation` and its lease
  /// is still valid by the local clock; kUnavailable otherwise (a stalled
  /// replica that wakes after its lease expired lands here).
  Status checkOwned(const std::string& session_key, std::int64_t generation) const;
  /// Gives a session up (closed, unloaded): its key is deleted if it is
  /// still ours. Errors are logged.
  void release(const std::string& session_key);
  /// Drain: revokes the lease, so every key goes at once; nothing is owned
  /// afterwards and acquire() refuses.
  void releaseAll();
  /// Sessions this replica owns that a peer asked for (hand-over); empty
  /// when etcd does not answer.
  std::vector<std::string> handoverRequested();
  /// Called (from the keep-alive thread) when the lease was lost: the
  /// owner must forget every session it holds in memory.
  void onLeaseLost(std::function<void()> callback);

  std::size_t ownedCount() const;
  const OwnershipOptions& options() const { return options_; }

 private:
  explicit SessionOwnership(OwnershipOptions options, std::unique_ptr<EtcdClient> etcd);
  void loop();
  /// Grants a lease when there is none; false when etcd did not answer.
  bool ensureLeaseLocked(std::unique_lock<std::mutex>& lock);
  void loseLeaseLocked(const char* why);
  std::chrono::steady_clock::duration margin() const;

  const OwnershipOptions options_;
  const std::unique_ptr<EtcdClient> etcd_;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool released_ = false;
  std::int64_t lease_ = 0;  ///< 0 = none
  /// The lease is valid by the local clock before this (send time of the
  /// last answered grant/keep-alive + its TTL - margin).
  std::chrono::steady_clock::time_point valid_until_{};
  std::map<std::string, std::int64_t> owned_;  ///< session key -> generation
  std::function<void()> on_lost_;
  std::thread thread_;
};

}  // namespace semmap::server
