#include "semmap/server/etcd_client.h"

#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

// Last: httplib pulls in <resolv.h>, whose `_res` macro breaks Eigen headers
// included after it.
#include <httplib.h>

namespace semmap::server {
namespace {

using nlohmann::json;

constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

// The gateway writes int64 fields as JSON strings ("revision": "5") and
// leaves out fields at their default (false, 0).
std::int64_t int64Field(const json& object, const char* name) {
  const auto it = object.find(name);
  if (it == object.end()) return 0;
  if (it->is_number_integer()) return it->get<std::int64_t>();
  if (it->is_string()) {
    try {
      return std::stoll(it->get<std::string>());
    } catch (const std::exception&) {
      return 0;
    }
  }
  return 0;
}

Result<EtcdKeyValue> keyValueOf(const json& kv) {
  EtcdKeyValue out;
  SEMMAP_ASSIGN_OR_RETURN(out.key, base64Decode(kv.value("key", std::string())));
  SEMMAP_ASSIGN_OR_RETURN(out.value, base64Decode(kv.value("value", std::string())));
  out.create_revision = int64Field(kv, "create_revision");
  out.mod_revision = int64Field(kv, "mod_revision");
  out.lease = int64Field(kv, "lease");
  return out;
}

}  // namespace

std::string base64Encode(const std::string& bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t v = (static_cast<unsigned char>(bytes[i]) << 16) |
                            (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                            static_cast<unsigned char>(bytes[i + 2]);
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(kAlphabet[(v >> 6) & 63]);
    out.push_back(kAlphabet[v & 63]);
  }
  if (i + 1 == bytes.size()) {
    const std::uint32_t v = static_cast<unsigned char>(bytes[i]) << 16;
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const std::uint32_t v = (static_cast<unsigned char>(bytes[i]) << 16) |
                            (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(kAlphabet[(v >> 6) & 63]);
    out.push_back('=');
  }
  return out;
}

Result<std::string> base64Decode(const std::string& text) {
  std::string out;
  std::uint32_t acc = 0;
  int bits = 0;
  for (const char c : text) {
    if (c == '=') break;
    const char* at = std::strchr(kAlphabet, c);
    if (c == '\0' || at == nullptr) return invalidArgumentError("not base64: '" + text + "'");
    acc = (acc << 6) | static_cast<std::uint32_t>(at - kAlphabet);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xff));
    }
  }
  return out;
}

Status EtcdOptions::validate() const {
  if (endpoint.rfind("http://", 0) != 0 || endpoint.size() <= 7) {
    return invalidArgumentError("--etcd '" + endpoint +
                                "' must be an etcd client URL http://HOST:PORT");
  }
  if (!std::isfinite(request_timeout_s) || request_timeout_s <= 0 || request_timeout_s > 60) {
    return invalidArgumentError("etcd request timeout " + std::to_string(request_timeout_s) +
                                " s must be in (0, 60]");
  }
  return okStatus();
}

Result<std::unique_ptr<EtcdClient>> EtcdClient::create(const EtcdOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  return std::unique_ptr<EtcdClient>(new EtcdClient(options));
}

Result<std::string> EtcdClient::post(const std::string& path, const std::string& body) {
  try {
    httplib::Client http(options_.endpoint);
    const auto timeout_us = static_cast<long long>(options_.request_timeout_s * 1e6);
    http.set_connection_timeout(0, static_cast<time_t>(timeout_us));
    http.set_read_timeout(0, static_cast<time_t>(timeout_us));
    http.set_write_timeout(0, static_cast<time_t>(timeout_us));
    auto res = http.Post(path, body, "application/json");
    if (!res) {
      return unavailableError("etcd " + options_.endpoint + path +
                              " unreachable: " + httplib::to_string(res.error()));
    }
    if (res->status != 200) {
      return unavailableError("etcd " + options_.endpoint + path + " answered HTTP " +
                              std::to_string(res->status) + ": " + res->body.substr(0, 200));
    }
    return res->body;
  } catch (const std::exception& e) {
    return unavailableError("etcd " + options_.endpoint + path + ": " + e.what());
  }
}

namespace {

Result<json> parse(const std::string& text, const std::string& what) {
  json parsed = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded() || !parsed.is_object())
    return unavailableError("etcd " + what + ": the answer is not JSON: " + text.substr(0, 200));
  if (parsed.contains("error")) {
    return unavailableError("etcd " + what + ": " + parsed["error"].dump().substr(0, 200));
  }
  return parsed;
}

}  // namespace

Result<std::int64_t> EtcdClient::grantLease(std::int64_t ttl_s) {
  const json request = {{"TTL", ttl_s}};
  SEMMAP_ASSIGN_OR_RETURN(const std::string text, post("/v3/lease/grant", request.dump()));
  SEMMAP_ASSIGN_OR_RETURN(const json answer, parse(text, "lease grant"));
  const std::int64_t id = int64Field(answer, "ID");
  if (id == 0) return unavailableError("etcd lease grant: no lease id in " + text.substr(0, 200));
  return id;
}

Result<std::int64_t> EtcdClient::keepAlive(std::int64_t lease) {
  const json request = {{"ID", std::to_string(lease)}};
  SEMMAP_ASSIGN_OR_RETURN(const std::string text, post("/v3/lease/keepalive", request.dump()));
  // A streaming call on the gateway: one JSON object per line, the first
  // answers our single request.
  const std::string first = text.substr(0, text.find('\n'));
  SEMMAP_ASSIGN_OR_RETURN(const json answer, parse(first, "lease keepalive"));
  const auto result = answer.find("result");
  if (result == answer.end() || !result->is_object())
    return unavailableError("etcd lease keepalive: no result in " + first.substr(0, 200));
  return int64Field(*result, "TTL");
}

Status EtcdClient::revokeLease(std::int64_t lease) {
  const json request = {{"ID", std::to_string(lease)}};
  SEMMAP_ASSIGN_OR_RETURN(const std::string text, post("/v3/lease/revoke", request.dump()));
  return parse(text, "lease revoke").status();
}

Result<EtcdCreateResult> EtcdClient::createIfAbsent(const std::string& key,
                                                    const std::string& value, std::int64_t lease) {
  const std::string k = base64Encode(key);
  const json request = {
      {"compare", json::array({{{"target", "CREATE"}, {"key", k}, {"create_revision", "0"}}})},
      {"success",
       json::array(
           {{{"request_put",
              {{"key", k}, {"value", base64Encode(value)}, {"lease", std::to_string(lease)}}}}})},
      {"failure", json::array({{{"request_range", {{"key", k}}}}})}};
  SEMMAP_ASSIGN_OR_RETURN(const std::string text, post("/v3/kv/txn", request.dump()));
  SEMMAP_ASSIGN_OR_RETURN(const json answer, parse(text, "txn"));
  EtcdCreateResult out;
  out.created = answer.value("succeeded", false);
  if (out.created) {
    out.revision = int64Field(answer.value("header", json::object()), "revision");
    return out;
  }
  for (const json& r : answer.value("responses", json::array())) {
    const json range = r.value("response_range", json::object());
    for (const json& kv : range.value("kvs", json::array())) {
      SEMMAP_ASSIGN_OR_RETURN(EtcdKeyValue found, keyValueOf(kv));
      out.revision = found.create_revision;
      out.existing = std::move(found);
    }
  }
  return out;
}

Result<std::optional<EtcdKeyValue>> EtcdClient::get(const std::string& key) {
  const json request = {{"key", base64Encode(key)}};
  SEMMAP_ASSIGN_OR_RETURN(const std::string text, post("/v3/kv/range", request.dump()));
  SEMMAP_ASSIGN_OR_RETURN(const json answer, parse(text, "range"));
  for (const json& kv : answer.value("kvs", json::array())) {
    SEMMAP_ASSIGN_OR_RETURN(EtcdKeyValue found, keyValueOf(kv));
    return std::optional<EtcdKeyValue>(std::move(found));
  }
  return std::optional<EtcdKeyValue>();
}

Result<std::vector<EtcdKeyValue>> EtcdClient::rangePrefix(const std::string& prefix) {
  // range_end = the prefix with its last byte incremented: every key that
  // starts with the prefix (prefixes here end in '/', never in 0xff).
  std::string end = prefix;
  end.back() = static_cast<char>(end.back() + 1);
  const json request = {{"key", base64Encode(prefix)}, {"range_end", base64Encode(end)}};
  SEMMAP_ASSIGN_OR_RETURN(const std::string text, post("/v3/kv/range", request.dump()));
  SEMMAP_ASSIGN_OR_RETURN(const json answer, parse(text, "range"));
  std::vector<EtcdKeyValue> out;
  for (const json& kv : answer.value("kvs", json::array())) {
    SEMMAP_ASSIGN_OR_RETURN(EtcdKeyValue found, keyValueOf(kv));
    out.push_back(std::move(found));
  }
  return out;
}

Status EtcdClient::put(const std::string& key, const std::string& value, std::int64_t lease) {
  json request = {{"key", base64Encode(key)}, {"value", base64Encode(value)}};
  if (lease != 0) request["lease"] = std::to_string(lease);
  SEMMAP_ASSIGN_OR_RETURN(const std::string text, post("/v3/kv/put", request.dump()));
  return parse(text, "put").status();
}

Status EtcdClient::deleteKey(const std::string& key) {
  const json request = {{"key", base64Encode(key)}};
  SEMMAP_ASSIGN_OR_RETURN(const std::string text, post("/v3/kv/deleterange", request.dump()));
  return parse(text, "deleterange").status();
}

Result<bool> EtcdClient::deleteIfCreatedAt(const std::string& key, std::int64_t create_revision) {
  const std::string k = base64Encode(key);
  const json request = {
      {"compare", json::array({{{"target", "CREATE"},
                                {"key", k},
                                {"create_revision", std::to_string(create_revision)}}})},
      {"success", json::array({{{"request_delete_range", {{"key", k}}}}})}};
  SEMMAP_ASSIGN_OR_RETURN(const std::string text, post("/v3/kv/txn", request.dump()));
  SEMMAP_ASSIGN_OR_RETURN(const json answer, parse(text, "txn"));
  return answer.value("succeeded", false);
}

}  // namespace semmap::server
