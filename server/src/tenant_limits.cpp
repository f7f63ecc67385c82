#include "semmap/server/tenant_limits.h"

#include <algorithm>

namespace semmap::server {

TenantLimits::StreamSlot::~StreamSlot() {
  limits_.closeStream(tenant_);
}

Status TenantLimits::admitRequest(const std::string& tenant) {
  if (tenant.empty() || options_.requests_per_s <= 0) return okStatus();
  const Clock::time_point now = Clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  Tenant& t = tenants_[tenant];
  const double burst = static_cast<double>(std::max(1, options_.burst));
  if (!t.started) {
    t.started = true;
    t.tokens = burst;
  } else {
    const double elapsed_s = std::chrono::duration<double>(now - t.refilled).count();
    t.tokens = std::min(burst, t.tokens + elapsed_s * options_.requests_per_s);
  }
  t.refilled = now;
  if (t.tokens < 1.0) {
    return resourceExhaustedError("tenant rate limit: more than " +
                                  std::to_string(options_.requests_per_s) +
                                  " calls per second (tenant-requests-per-s, burst " +
                                  std::to_string(options_.burst) + "); slow down and retry");
  }
  t.tokens -= 1.0;
  return okStatus();
}

Result<std::unique_ptr<TenantLimits::StreamSlot>> TenantLimits::openStream(
    const std::string& tenant) {
  if (tenant.empty()) return std::unique_ptr<StreamSlot>();
  std::lock_guard<std::mutex> lock(mutex_);
  Tenant& t = tenants_[tenant];
  if (options_.max_streams > 0 && t.streams >= options_.max_streams) {
    return resourceExhaustedError("tenant stream limit: " + std::to_string(t.streams) +
                                  " streaming calls open (max-streams-per-tenant " +
                                  std::to_string(options_.max_streams) + ")");
  }
  ++t.streams;
  return std::unique_ptr<StreamSlot>(new StreamSlot(*this, tenant));
}

void TenantLimits::closeStream(const std::string& tenant) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = tenants_.find(tenant);
  if (it != tenants_.end() && it->second.streams > 0) --it->second.streams;
}

int TenantLimits::openStreams(const std::string& tenant) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = tenants_.find(tenant);
  return it == tenants_.end() ? 0 : it->second.streams;
}

}  // namespace semmap::server
