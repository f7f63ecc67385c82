#include "semmap/server/auth.h"

#include <openssl/crypto.h>
#include <openssl/sha.h>

#include <fstream>
#include <sstream>

#include "semmap/core/strings.h"

namespace semmap::server {
namespace {

constexpr std::size_t kMinTokenChars = 16;
constexpr std::size_t kMaxTokenChars = 256;

std::array<std::uint8_t, 32> digestOf(std::string_view token) {
  std::array<std::uint8_t, 32> d{};
  SHA256(reinterpret_cast<const unsigned char*>(token.data()), token.size(), d.data());
  return d;
}

bool tokenCharsOk(std::string_view token) {
  if (token.size() < kMinTokenChars || token.size() > kMaxTokenChars) return false;
  for (const unsigned char c : token) {
    if (c <= 0x20 || c >= 0x7f) return false;
  }
  return true;
}

Status unauthenticated(std::string message) {
  return Status(StatusCode::kUnauthenticated, std::move(message));
}

}  // namespace

Status validateTenant(std::string_view tenant) {
  if (tenant.empty() || tenant.size() > 64)
    return invalidArgumentError("tenant '" + std::string(tenant) + "' must have 1..64 characters");
  for (const char c : tenant) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    if (!ok)
      return invalidArgumentError("tenant '" + std::string(tenant) +
                                  "' may only contain A-Z a-z 0-9 _ -");
  }
  return okStatus();
}

Result<TokenTable> TokenTable::parse(std::string_view text, std::string_view source) {
  TokenTable table;
  for (const ContentLine& line : contentLines(text)) {
    std::istringstream words{std::string(line.text)};
    std::string token, tenant, role, extra;
    if (!(words >> token)) continue;
    const std::string where = std::string(source) + ":" + std::to_string(line.number);
    if (!(words >> tenant)) return invalidArgumentError(where + ": expected 'token tenant [role]'");
    words >> role;
    if (words >> extra) return invalidArgumentError(where + ": expected 'token tenant [role]'");
    if (!tokenCharsOk(token)) {
      return invalidArgumentError(where + ": the token must be " + std::to_string(kMinTokenChars) +
                                  ".." + std::to_string(kMaxTokenChars) +
                                  " printable characters without spaces");
    }
    if (const Status s = validateTenant(tenant); !s.isOk()) return s.withContext(where);
    Entry entry{digestOf(token), CallerIdentity::client(tenant)};
    if (role == "admin") {
      entry.identity.role = Role::kAdmin;
    } else if (!role.empty() && role != "client") {
      return invalidArgumentError(where + ": role '" + role + "' must be admin or client");
    }
    for (const Entry& e : table.entries_) {
      if (e.digest == entry.digest)
        return invalidArgumentError(where + ": this token is already listed on an earlier line");
    }
    table.entries_.push_back(std::move(entry));
  }
  if (table.entries_.empty()) return invalidArgumentError(std::string(source) + " lists no token");
  return table;
}

Result<TokenTable> TokenTable::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return notFoundError("--auth-tokens " + path + " cannot be read");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse(buffer.str(), path);
}

Result<CallerIdentity> TokenTable::lookup(std::string_view token) const {
  // Digests have one length whatever the token's, so the comparison time
  // depends on neither the token nor how much of it matched; every entry
  // is compared.
  const std::array<std::uint8_t, 32> d = digestOf(token);
  const Entry* match = nullptr;
  for (const Entry& e : entries_) {
    const bool equal = CRYPTO_memcmp(e.digest.data(), d.data(), d.size()) == 0;
    if (equal) match = &e;
  }
  if (match == nullptr) return unauthenticated("the bearer token is not valid");
  return match->identity;
}

Result<std::unique_ptr<Authenticator>> Authenticator::create(const std::string& path) {
  std::unique_ptr<Authenticator> auth(new Authenticator(path));
  if (!path.empty()) {
    SEMMAP_ASSIGN_OR_RETURN(TokenTable table, TokenTable::load(path));
    auth->table_ = std::make_shared<const TokenTable>(std::move(table));
  }
  return auth;
}

Status Authenticator::reload() {
  if (!enabled()) return okStatus();
  SEMMAP_ASSIGN_OR_RETURN(TokenTable table, TokenTable::load(path_));
  auto fresh = std::make_shared<const TokenTable>(std::move(table));
  std::lock_guard<std::mutex> lock(mutex_);
  table_ = std::move(fresh);
  return okStatus();
}

std::size_t Authenticator::tokens() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return table_ ? table_->size() : 0;
}

Result<CallerIdentity> Authenticator::authenticate(const std::string_view* header) const {
  if (!enabled()) return CallerIdentity::local();
  if (header == nullptr) {
    return unauthenticated(
        "this server needs a token: send 'authorization: Bearer <token>' "
        "(semmap --token-file FILE or SEMMAP_TOKEN)");
  }
  std::string_view value = *header;
  constexpr std::string_view kBearer = "Bearer ";
  if (value.size() < kBearer.size() || value.substr(0, kBearer.size()) != kBearer)
    return unauthenticated("the authorization metadata must be 'Bearer <token>'");
  value.remove_prefix(kBearer.size());
  std::shared_ptr<const TokenTable> table;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    table = table_;
  }
  return table->lookup(value);
}

}  // namespace semmap::server
