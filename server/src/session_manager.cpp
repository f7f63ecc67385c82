#include "semmap/server/session_manager.h"

#include <sys/random.h>
#include <cmath>
#include <cstdio>

#include <cerrno>

#include <spdlog/spdlog.h>

#include "semmap/core/check.h"

namespace semmap::server {
namespace {

// The id a key's owner knows (a message must not name the owner).
std::string idPart(const std::string& key) {
  const auto tilde = key.find('~');
  return tilde == std::string::npos ? key : key.substr(tilde + 1);
}

}  // namespace

Status SessionManager::Options::validate() const {
  if (max_sessions < 1)
    return invalidArgumentError("max_sessions " + std::to_string(max_sessions) + " must be >= 1");
  if (!std::isfinite(idle_timeout_s) || idle_timeout_s < 0) {
    return invalidArgumentError("idle_timeout_s " + std::to_string(idle_timeout_s) +
                                " must be >= 0");
  }
  return okStatus();
}

Status SessionManager::validateId(const std::string& id) {
  if (id.empty() || id.size() > 64) {
    return invalidArgumentError("session_id '" + id + "' must have 1..64 characters");
  }
  for (char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok)
      return invalidArgumentError("session_id '" + id + "' may only contain A-Z a-z 0-9 . _ -");
  }
  return okStatus();
}

std::string SessionManager::newIdLocked(const std::string& owner) {
  // 128 bits from the kernel's CSPRNG: an id cannot be guessed, so knowing
  // one's own ids says nothing about anybody else's.
  for (;;) {
    unsigned char bytes[16];
    std::size_t got = 0;
    while (got < sizeof(bytes)) {
      const ssize_t n = getrandom(bytes + got, sizeof(bytes) - got, 0);
      if (n > 0) {
        got += static_cast<std::size_t>(n);
      } else {
        // getrandom only fails on a kernel without it (before 3.17).
        SEMMAP_CHECK(errno == EINTR);
      }
    }
    std::string id = "s";
    static constexpr char kHex[] = "0123456789abcdef";
    for (const unsigned char b : bytes) {
      id.push_back(kHex[b >> 4]);
      id.push_back(kHex[b & 15]);
    }
    if (sessions_.count(Session::keyOf(owner, id)) == 0) return id;
  }
}

Result<std::shared_ptr<Session>> SessionManager::create(const std::string& owner,
                                                        const std::string& requested_id,
                                                        std::shared_ptr<const Model> model,
                                                        SemanticMap map, bool imported,
                                                        int label_stride, FloorOptions floor) {
  if (!requested_id.empty()) SEMMAP_RETURN_IF_ERROR(validateId(requested_id));
  std::lock_guard<std::mutex> lock(mutex_);
  if (!requested_id.empty() && sessions_.count(Session::keyOf(owner, requested_id)) != 0) {
    return alreadyExistsError("session '" + requested_id + "' already exists");
  }
  if (!owner.empty() && options_.max_sessions_per_tenant > 0) {
    int owned = 0;
    for (const auto& [key, s] : sessions_) owned += s->owner() == owner ? 1 : 0;
    if (owned >= options_.max_sessions_per_tenant) {
      return resourceExhaustedError("tenant session limit reached: " + std::to_string(owned) +
                                    " sessions open (max-sessions-per-tenant " +
                                    std::to_string(options_.max_sessions_per_tenant) +
                                    "); close one first");
    }
  }
  if (static_cast<int>(sessions_.size()) >= options_.max_sessions) {
    return resourceExhaustedError("session limit reached: " + std::to_string(sessions_.size()) +
                                  " sessions open (max-sessions " +
                                  std::to_string(options_.max_sessions) + "); close one first");
  }
  const std::string id = requested_id.empty() ? newIdLocked(owner) : requested_id;
  auto session = std::make_shared<Session>(
      id, owner, std::move(model), std::move(map), pool_.createLane("session " + id, 1),
      pool_.createLane("session " + id + " label", 1), imported, label_stride, std::move(floor));
  sessions_[session->key()] = session;
  return session;
}

Result<std::shared_ptr<Session>> SessionManager::get(const std::string& key, SessionAccess access) {
  if (key.empty()) return invalidArgumentError("session_id: missing");
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sessions_.find(key);
  if (it == sessions_.end()) return notFoundError("session '" + idPart(key) + "' does not exist");
  if (access == SessionAccess::kUse) it->second->touch();
  return it->second;
}

std::vector<std::shared_ptr<Session>> SessionManager::list() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<Session>> out;
  out.reserve(sessions_.size());
  for (const auto& [id, s] : sessions_) out.push_back(s);
  return out;
}

Result<std::shared_ptr<Session>> SessionManager::close(const std::string& key) {
  if (key.empty()) return invalidArgumentError("session_id: missing");
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sessions_.find(key);
  if (it == sessions_.end()) return notFoundError("session '" + idPart(key) + "' does not exist");
  std::shared_ptr<Session> s = std::move(it->second);
  sessions_.erase(it);
  s->markClosed();
  return s;
}

namespace {

bool isIdle(const Session& s, double timeout_s) {
  const Session::Counters c = s.counters();
  return c.active_streams == 0 && c.queue_depth == 0 && s.idleSeconds() > timeout_s;
}

}  // namespace

std::vector<std::string> SessionManager::expireIdle() {
  std::vector<std::string> expired;
  if (options_.idle_timeout_s <= 0) return expired;
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    Session& s = *it->second;
    if (isIdle(s, options_.idle_timeout_s)) {
      s.markClosed();
      expired.push_back(it->first);
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  }
  return expired;
}

std::vector<std::shared_ptr<Session>> SessionManager::idleSessions() const {
  std::vector<std::shared_ptr<Session>> idle;
  if (options_.idle_timeout_s <= 0) return idle;
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [id, s] : sessions_) {
    if (isIdle(*s, options_.idle_timeout_s)) idle.push_back(s);
  }
  return idle;
}

bool SessionManager::removeIfIdle(const std::shared_ptr<Session>& session) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sessions_.find(session->key());
  if (it == sessions_.end() || it->second != session) return false;
  const Session::Counters c = session->counters();
  if (c.active_streams != 0 || c.queue_depth != 0) return false;
  session->markClosed();
  sessions_.erase(it);
  return true;
}

void SessionManager::closeAll() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& [id, s] : sessions_) s->markClosed();
  sessions_.clear();
}

int SessionManager::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(sessions_.size());
}

}  // namespace semmap::server
