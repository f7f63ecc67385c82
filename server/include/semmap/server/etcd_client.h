#pragma once

/// @file
/// The few etcd v3 calls session ownership needs, through etcd's HTTP/JSON
/// gateway (Debian has no C++ etcd client; the gateway maps each gRPC call
/// to a POST of its JSON form, keys and values base64): lease grant,
/// keep-alive and revoke, a create-if-absent transaction, a read and a
/// guarded delete. No gRPC, no protobuf.
///
/// Every call is one HTTP request with `request_timeout_s`; an unreachable
/// etcd or a garbled answer is kUnavailable naming the endpoint, so the
/// caller can tell "etcd said no" (an OK result) from "no answer".
/// Thread safe: each call uses its own connection.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semmap/core/result.h"

namespace semmap::server {

struct EtcdOptions {
  static constexpr double kDefaultRequestTimeoutS = 2.0;

  /// An etcd member's client URL, "http://HOST:PORT" (https is not
  /// supported: run etcd on the replicas' private network or loopback).
  std::string endpoint;
  double request_timeout_s = kDefaultRequestTimeoutS;
  Status validate() const;
};

struct EtcdKeyValue {
  std::string key;
  std::string value;
  std::int64_t create_revision = 0;
  std::int64_t mod_revision = 0;
  std::int64_t lease = 0;  ///< 0 = none
};

struct EtcdCreateResult {
  /// True when this call created the key (it did not exist).
  bool created = false;
  /// created: the key's create revision (the store's revision after the
  /// put); else the existing key's value.
  std::int64_t revision = 0;
  std::optional<EtcdKeyValue> existing;
};

class EtcdClient {
 public:
  static Result<std::unique_ptr<EtcdClient>> create(const EtcdOptions& options);

  /// A new lease of `ttl_s` seconds; returns its id.
  Result<std::int64_t> grantLease(std::int64_t ttl_s);
  /// One keep-alive; returns the lease's new TTL in seconds, 0 when etcd
  /// no longer knows the lease (it expired or was revoked).
  Result<std::int64_t> keepAlive(std::int64_t lease);
  /// Revokes the lease; its keys disappear with it.
  Status revokeLease(std::int64_t lease);
  /// Puts key = value attached to `lease` if the key does not exist.
  Result<EtcdCreateResult> createIfAbsent(const std::string& key, const std::string& value,
                                          std::int64_t lease);
  /// The key, or nullopt when it does not exist.
  Result<std::optional<EtcdKeyValue>> get(const std::string& key);
  /// Every key starting with `prefix`, in key order.
  Result<std::vector<EtcdKeyValue>> rangePrefix(const std::string& prefix);
  /// Puts key = value, attached to `lease` (0 = none).
  Status put(const std::string& key, const std::string& value, std::int64_t lease);
  /// Deletes the key (absent: OK).
  Status deleteKey(const std::string& key);
  /// Deletes the key if its create revision is still `create_revision`
  /// (so a key another owner created since is left alone); true if deleted.
  Result<bool> deleteIfCreatedAt(const std::string& key, std::int64_t create_revision);

  const EtcdOptions& options() const { return options_; }

 private:
  explicit EtcdClient(EtcdOptions options) : options_(std::move(options)) {}
  /// POSTs `body` (JSON) to `path`; the parsed answer as JSON text.
  Result<std::string> post(const std::string& path, const std::string& body);

  const EtcdOptions options_;
};

/// Base64 (RFC 4648, with padding) as the gateway wants keys and values.
std::string base64Encode(const std::string& bytes);
/// kInvalidArgument for characters outside the alphabet.
Result<std::string> base64Decode(const std::string& text);

}  // namespace semmap::server
