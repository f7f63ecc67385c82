#pragma once

#include <ostream>
#include <string>
#include <string_view>
#include <utility>

namespace semmap {

/// Canonical error codes. The numbering mirrors google.rpc.Code / gRPC so the
/// one translation in the service layer is a plain table, but the engine never
/// includes gRPC: conversions live in proto/ and server/.
enum class StatusCode : int {
  kOk = 0,
  kCancelled = 1,
  kUnknown = 2,
  kInvalidArgument = 3,
  kDeadlineExceeded = 4,
  kNotFound = 5,
  kAlreadyExists = 6,
  kPermissionDenied = 7,
  kResourceExhausted = 8,
  kFailedPrecondition = 9,
  kAborted = 10,
  kOutOfRange = 11,
  kUnimplemented = 12,
  kInternal = 13,
  kUnavailable = 14,
  kDataLoss = 15,
  kUnauthenticated = 16,
};

std::string_view toString(StatusCode code);

/// Success, or a code with a message that names the offending field/file and
/// value. Returned for every recoverable failure (bad input, missing files);
/// programmer errors use SEMMAP_CHECK instead. Cheap to move; value type.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status ok() { return {}; }

  bool isOk() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

  /// Returns a copy whose message is "context: message" (no-op when ok).
  Status withContext(std::string_view context) const;

  /// "INVALID_ARGUMENT: message", or "OK".
  std::string toString() const;

  friend bool operator==(const Status& a, const Status& b) {
    return a.code_ == b.code_ && a.message_ == b.message_;
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

std::ostream& operator<<(std::ostream& os, const Status& status);

inline Status okStatus() {
  return {};
}
inline Status invalidArgumentError(std::string m) {
  return {StatusCode::kInvalidArgument, std::move(m)};
}
inline Status notFoundError(std::string m) {
  return {StatusCode::kNotFound, std::move(m)};
}
inline Status alreadyExistsError(std::string m) {
  return {StatusCode::kAlreadyExists, std::move(m)};
}
inline Status failedPreconditionError(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status outOfRangeError(std::string m) {
  return {StatusCode::kOutOfRange, std::move(m)};
}
inline Status resourceExhaustedError(std::string m) {
  return {StatusCode::kResourceExhausted, std::move(m)};
}
inline Status dataLossError(std::string m) {
  return {StatusCode::kDataLoss, std::move(m)};
}
inline Status internalError(std::string m) {
  return {StatusCode::kInternal, std::move(m)};
}
inline Status unavailableError(std::string m) {
  return {StatusCode::kUnavailable, std::move(m)};
}
inline Status unimplementedError(std::string m) {
  return {StatusCode::kUnimplemented, std::move(m)};
}
inline Status abortedError(std::string m) {
  return {StatusCode::kAborted, std::move(m)};
}
inline Status cancelledError(std::string m) {
  return {StatusCode::kCancelled, std::move(m)};
}

}  // namespace semmap

/// Returns early from the enclosing function (which returns Status or
/// Result<T>) when `expr` is not ok.
#define SEMMAP_RETURN_IF_ERROR(expr)                   \
  do {                                                 \
    ::semmap::Status semmap_status_ = (expr);          \
    if (!semmap_status_.isOk()) return semmap_status_; \
  } while (false)
