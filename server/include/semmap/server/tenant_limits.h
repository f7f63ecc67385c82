#pragma once

/// @file
/// Per-tenant admission (with --auth-tokens): a token bucket of calls per
/// second and a count of open streaming calls. Callers without a tenant
/// (a server without tokens) are not limited here; the per-session and
/// server-wide limits still apply to them. Every refusal is
/// kResourceExhausted naming the limit's flag.
///
/// Thread safe: one mutex, held for a map lookup and a few arithmetic
/// operations.

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "semmap/core/result.h"

namespace semmap::server {

class TenantLimits {
 public:
  struct Options {
    /// Bucket refill rate; 0 = no rate limit.
    double requests_per_s = 0.0;
    /// Bucket size: calls a tenant may make at once.
    int burst = 1;
    /// Open streaming calls per tenant; 0 = unlimited.
    int max_streams = 0;
  };

  /// Holds one of a tenant's stream places until destroyed.
  class StreamSlot {
   public:
    ~StreamSlot();
    StreamSlot(const StreamSlot&) = delete;
    StreamSlot& operator=(const StreamSlot&) = delete;

   private:
    friend class TenantLimits;
    StreamSlot(TenantLimits& limits, std::string tenant)
        : limits_(limits), tenant_(std::move(tenant)) {}
    TenantLimits& limits_;
    const std::string tenant_;
  };

  explicit TenantLimits(Options options) : options_(options) {}

  /// Takes one call from the tenant's bucket; kResourceExhausted
  /// "tenant-requests-per-s" when it is empty.
  Status admitRequest(const std::string& tenant);
  /// A stream place (null for a caller without tenant); kResourceExhausted
  /// "max-streams-per-tenant" when all are taken. The slot must not outlive
  /// this object.
  Result<std::unique_ptr<StreamSlot>> openStream(const std::string& tenant);
  /// Open streams of `tenant` (tests, metrics).
  int openStreams(const std::string& tenant) const;

 private:
  using Clock = std::chrono::steady_clock;
  struct Tenant {
    double tokens = 0.0;
    Clock::time_point refilled{};
    bool started = false;
    int streams = 0;
  };
  void closeStream(const std::string& tenant);

  const Options options_;
  mutable std::mutex mutex_;
  std::map<std::string, Tenant> tenants_;
};

}  // namespace semmap::server
