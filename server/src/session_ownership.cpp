#include "semmap/server/session_ownership.h"

#include <spdlog/spdlog.h>

namespace semmap::server {

using Clock = std::chrono::steady_clock;

Status OwnershipOptions::validate() const {
  SEMMAP_RETURN_IF_ERROR(etcd.validate());
  if (advertise_address.empty() || advertise_address.find(':') == std::string::npos) {
    return invalidArgumentError("--advertise '" + advertise_address +
                                "' must be HOST:PORT (how peers reach this replica)");
  }
  if (lease_ttl_s < 2 || lease_ttl_s > 300) {
    return invalidArgumentError("--lease-ttl-s " + std::to_string(lease_ttl_s) +
                                " must be in 2..300");
  }
  for (const std::string* prefix : {&key_prefix, &handover_prefix}) {
    if (prefix->size() < 2 || prefix->front() != '/' || prefix->back() != '/')
      return invalidArgumentError("etcd key prefix '" + *prefix + "' must start and end with '/'");
  }
  if (key_prefix == handover_prefix)
    return invalidArgumentError("etcd key and hand-over prefixes must differ");
  return okStatus();
}

Result<std::unique_ptr<SessionOwnership>> SessionOwnership::start(const OwnershipOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<EtcdClient> etcd, EtcdClient::create(options.etcd));
  std::unique_ptr<SessionOwnership> out(new SessionOwnership(options, std::move(etcd)));
  {
    std::unique_lock<std::mutex> lock(out->mutex_);
    if (!out->ensureLeaseLocked(lock)) {
      spdlog::warn("etcd {} does not answer: this replica owns no session until it does",
                   options.etcd.endpoint);
    }
  }
  out->thread_ = std::thread([raw = out.get()] { raw->loop(); });
  return out;
}

SessionOwnership::SessionOwnership(OwnershipOptions options, std::unique_ptr<EtcdClient> etcd)
    : options_(std::move(options)), etcd_(std::move(etcd)) {}

SessionOwnership::~SessionOwnership() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

Clock::duration SessionOwnership::margin() const {
  // Local and etcd clocks run at the same rate but a keep-alive's answer
  // arrives after etcd renewed: a tenth of the TTL (at least 0.5 s) keeps
  // our view of the lease inside etcd's.
  const double s = std::max(0.5, 0.1 * static_cast<double>(options_.lease_ttl_s));
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

bool SessionOwnership::ensureLeaseLocked(std::unique_lock<std::mutex>& lock) {
  if (lease_ != 0) return true;
  if (released_) return false;
  const Clock::time_point sent = Clock::now();
  lock.unlock();
  Result<std::int64_t> granted = etcd_->grantLease(options_.lease_ttl_s);
  lock.lock();
  if (!granted.isOk()) return false;
  lease_ = *granted;
  valid_until_ = sent + std::chrono::seconds(options_.lease_ttl_s) - margin();
  spdlog::info("etcd lease {:x} granted ({} s) for {}", lease_, options_.lease_ttl_s,
               options_.advertise_address);
  return true;
}

void SessionOwnership::loseLeaseLocked(const char* why) {
  if (lease_ == 0) return;
  spdlog::error("etcd lease {:x} lost ({}): {} sessions become read-only here and are given up",
                lease_, why, owned_.size());
  lease_ = 0;
  owned_.clear();
}

void SessionOwnership::loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  const auto period = std::chrono::milliseconds(options_.lease_ttl_s * 1000 / 3);
  while (!stop_) {
    const bool had_lease = lease_ != 0;
    if (lease_ == 0) {
      (void)ensureLeaseLocked(lock);
    } else {
      const std::int64_t lease = lease_;
      const Clock::time_point sent = Clock::now();
      lock.unlock();
      Result<std::int64_t> ttl = etcd_->keepAlive(lease);
      lock.lock();
      if (lease_ == lease) {
        if (ttl.isOk() && *ttl > 0) {
          valid_until_ = sent + std::chrono::seconds(*ttl) - margin();
        } else if (ttl.isOk()) {
          loseLeaseLocked("etcd no longer knows it: expired while this replica stalled?");
        } else if (Clock::now() >= valid_until_) {
          loseLeaseLocked("etcd unreachable past the lease's expiry");
        } else {
          spdlog::warn("etcd keep-alive failed ({}); sessions stay writable for {:.1f} s",
                       ttl.status().message(),
                       std::chrono::duration<double>(valid_until_ - Clock::now()).count());
        }
      }
    }
    if (had_lease && lease_ == 0 && on_lost_) {
      const std::function<void()> callback = on_lost_;
      lock.unlock();
      callback();
      lock.lock();
    }
    // Retry sooner while etcd does not answer.
    cv_.wait_for(lock, lease_ == 0 ? std::chrono::milliseconds(500) : period,
                 [this] { return stop_; });
  }
}

Result<std::int64_t> SessionOwnership::acquire(const std::string& session_key,
                                               SessionOwnerInfo* owner) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (released_) return unavailableError("this replica is draining; retry through the proxy");
  if (lease_ != 0 && Clock::now() >= valid_until_) loseLeaseLocked("not renewed in time");
  if (lease_ == 0 && !ensureLeaseLocked(lock)) {
    return unavailableError("etcd " + options_.etcd.endpoint +
                            " does not answer: sessions cannot be taken over or created now");
  }
  if (const auto it = owned_.find(session_key); it != owned_.end()) return it->second;
  const std::int64_t lease = lease_;
  lock.unlock();
  const std::string key = options_.key_prefix + session_key;
  Result<EtcdCreateResult> created = etcd_->createIfAbsent(key, options_.advertise_address, lease);
  lock.lock();
  if (!created.isOk()) {
    return unavailableError("session '" + session_key +
                            "' cannot be taken: " + created.status().message());
  }
  if (created->created) {
    if (lease_ != lease) {
      // The lease was lost while we asked; the key went (or goes) with it.
      return unavailableError("session '" + session_key + "': this replica's lease was lost");
    }
    owned_[session_key] = created->revision;
    const std::int64_t generation = created->revision;
    lock.unlock();
    // A request of ours from before is answered.
    (void)etcd_->deleteKey(options_.handover_prefix + session_key);
    return generation;
  }
  const EtcdKeyValue& held = *created->existing;
  if (held.lease == lease && held.value == options_.advertise_address) {
    // Ours from before (a forgotten map entry after an unload race).
    owned_[session_key] = held.create_revision;
    return held.create_revision;
  }
  if (owner != nullptr) *owner = {held.value, held.create_revision};
  // Ask the owner to let go once the session is idle: the proxy now sends
  // the session's calls here. On our lease, so the request dies with us.
  lock.unlock();
  if (const Status asked =
          etcd_->put(options_.handover_prefix + session_key, options_.advertise_address, lease);
      !asked.isOk()) {
    spdlog::debug("[session {}] hand-over request not written: {}", session_key, asked.message());
  }
  return unavailableError("session '" + session_key + "' is owned by the replica at " + held.value +
                          " (generation " + std::to_string(held.create_revision) +
                          "); retry there, or through the proxy, which moves it once that "
                          "replica is gone and its lease expires");
}

Status SessionOwnership::checkOwned(const std::string& session_key, std::int64_t generation) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (lease_ == 0 || Clock::now() >= valid_until_) {
    return unavailableError("session '" + session_key +
                            "': this replica's etcd lease expired (stalled, or etcd "
                            "unreachable); it no longer writes the session");
  }
  const auto it = owned_.find(session_key);
  if (it == owned_.end() || it->second != generation) {
    return unavailableError("session '" + session_key + "': generation " +
                            std::to_string(generation) +
                            " is no longer this replica's (fenced); retry");
  }
  return okStatus();
}

void SessionOwnership::release(const std::string& session_key) {
  std::int64_t generation = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = owned_.find(session_key);
    if (it == owned_.end()) return;
    generation = it->second;
    owned_.erase(it);
  }
  Result<bool> deleted = etcd_->deleteIfCreatedAt(options_.key_prefix + session_key, generation);
  if (!deleted.isOk()) {
    spdlog::warn("[session {}] releasing its etcd key failed (it goes with the lease): {}",
                 session_key, deleted.status().message());
  }
}

void SessionOwnership::releaseAll() {
  std::int64_t lease = 0;
  std::size_t owned = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    released_ = true;
    lease = lease_;
    owned = owned_.size();
    lease_ = 0;
    owned_.clear();
  }
  if (lease == 0) return;
  const Status revoked = etcd_->revokeLease(lease);
  if (revoked.isOk()) {
    spdlog::info("etcd lease {:x} revoked: {} sessions released", lease, owned);
  } else {
    spdlog::warn("etcd lease {:x} not revoked (it expires by itself): {}", lease,
                 revoked.message());
  }
}

std::vector<std::string> SessionOwnership::handoverRequested() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (owned_.empty()) return {};
  }
  Result<std::vector<EtcdKeyValue>> requests = etcd_->rangePrefix(options_.handover_prefix);
  if (!requests.isOk()) return {};
  std::vector<std::string> out;
  std::lock_guard<std::mutex> lock(mutex_);
  for (const EtcdKeyValue& kv : *requests) {
    const std::string session_key = kv.key.substr(options_.handover_prefix.size());
    if (owned_.count(session_key) != 0 && kv.value != options_.advertise_address)
      out.push_back(session_key);
  }
  return out;
}

void SessionOwnership::onLeaseLost(std::function<void()> callback) {
  std::lock_guard<std::mutex> lock(mutex_);
  on_lost_ = std::move(callback);
}

std::size_t SessionOwnership::ownedCount() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return owned_.size();
}

}  // namespace semmap::server
