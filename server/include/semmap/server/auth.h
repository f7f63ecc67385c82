#pragma once

/// @file
/// Who is calling: bearer tokens (`--auth-tokens FILE`), the caller
/// identity the services get (tenant + role), and the token file.
/// No gRPC here: the gRPC layer (mapping_service.cpp) reads the
/// `authorization` metadata, asks Authenticator, and passes the
/// CallerIdentity to the services (docs/security.md).
///
/// Token file: one `token tenant [role]` per line, role `client` (default)
/// or `admin`; `#` starts a comment. Tokens are 16..256 printable ASCII
/// characters without spaces; tenants 1..64 characters of [A-Za-z0-9_-].
/// Only SHA-256 digests of the tokens are kept in memory, compared in
/// constant time; no message or log line ever carries a token.
///
/// Thread safe: Authenticator swaps the whole table under a mutex
/// (reload() on SIGHUP), authenticate() reads a shared_ptr to it.

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/result.h"

namespace semmap::server {

enum class Role { kClient, kAdmin };

/// The identity a call runs as. Without --auth-tokens every caller is
/// local(): no tenant, admin (the server's behaviour before tokens).
struct CallerIdentity {
  /// The tenant that owns what this caller creates; empty = no tenant
  /// (tokens are off).
  std::string tenant;
  Role role = Role::kAdmin;

  bool isAdmin() const { return role == Role::kAdmin; }
  /// The caller of a server without tokens (and of in-process callers such
  /// as SIGHUP's model reload).
  static CallerIdentity local() { return CallerIdentity{}; }
  /// For tests and the token table.
  static CallerIdentity client(std::string tenant) {
    return CallerIdentity{std::move(tenant), Role::kClient};
  }
  static CallerIdentity admin(std::string tenant) {
    return CallerIdentity{std::move(tenant), Role::kAdmin};
  }
};

/// kInvalidArgument unless `tenant` is 1..64 characters of [A-Za-z0-9_-].
Status validateTenant(std::string_view tenant);

/// The parsed token file.
class TokenTable {
 public:
  /// Parses the file's text; kInvalidArgument naming `source`:line (never
  /// the token) for a malformed line or a token listed twice.
  static Result<TokenTable> parse(std::string_view text, std::string_view source);
  /// Reads and parses `path`; kNotFound when unreadable.
  static Result<TokenTable> load(const std::string& path);

  /// The identity `token` stands for, or kUnauthenticated. Every entry is
  /// compared (digest against digest, constant time), so the time taken
  /// says nothing about which entry or how many bytes matched.
  Result<CallerIdentity> lookup(std::string_view token) const;
  std::size_t size() const { return entries_.size(); }

 private:
  struct Entry {
    std::array<std::uint8_t, 32> digest;
    CallerIdentity identity;
  };
  std::vector<Entry> entries_;
};

class Authenticator {
 public:
  /// Disabled (every call is CallerIdentity::local()) when `path` is empty;
  /// else loads the file (its error when it does not parse).
  static Result<std::unique_ptr<Authenticator>> create(const std::string& path);

  bool enabled() const { return !path_.empty(); }
  /// Re-reads the file; on error the previous table stays and the error is
  /// returned (SIGHUP logs it).
  Status reload();
  /// The caller behind an `authorization` header value ("Bearer <token>");
  /// `header` is null when the call carried none. kUnauthenticated (a
  /// message without the token) when tokens are on and it is missing or
  /// unknown; local() when tokens are off.
  Result<CallerIdentity> authenticate(const std::string_view* header) const;
  std::size_t tokens() const;

 private:
  explicit Authenticator(std::string path) : path_(std::move(path)) {}
  const std::string path_;
  mutable std::mutex mutex_;
  std::shared_ptr<const TokenTable> table_;
};

}  // namespace semmap::server
