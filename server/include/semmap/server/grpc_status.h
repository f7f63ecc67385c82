#pragma once

/// @file
/// The exception firewall every handler and reactor callback runs behind
/// (STYLE.md §4.5). Status conversion itself is convert/status.h.

#include <exception>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include <grpcpp/support/status.h>

#include "convert/status.h"
#include "semmap/core/status.h"

namespace semmap::server {

/// Logs an escaped exception once, at error level, with the RPC name and
/// session id (never sent to the client).
void logEscapedException(std::string_view rpc, std::string_view session_id, std::string_view what);

/// The generic message clients get when a handler threw.
inline constexpr std::string_view kInternalErrorMessage =
    "internal error while handling the call (logged on the server)";

/// Runs `body` and converts anything it throws into INTERNAL. gRPC itself
/// turns exceptions into UNKNOWN (sync), UNIMPLEMENTED (callback reactor
/// factories) or swallows them (reactor callbacks, leaving the call hanging),
/// so every entry point from gRPC into our code goes through this.
/// `body` returns grpc::Status or semmap::Status.
template <typename F>
grpc::Status runGuarded(std::string_view rpc, std::string_view session_id, F&& body) noexcept {
  try {
    if constexpr (std::is_same_v<std::invoke_result_t<F>, Status>) {
      return convert::toGrpcStatus(std::forward<F>(body)());
    } else {
      return std::forward<F>(body)();
    }
  } catch (const std::exception& e) {
    logEscapedException(rpc, session_id, e.what());
  } catch (...) {
    logEscapedException(rpc, session_id, "non-standard exception");
  }
  return grpc::Status(grpc::StatusCode::INTERNAL, std::string(kInternalErrorMessage));
}

/// As runGuarded, for callbacks that return nothing (OnReadDone, ...):
/// returns false when `body` threw, so the caller can Finish the call.
template <typename F>
bool runGuardedVoid(std::string_view rpc, std::string_view session_id, F&& body) noexcept {
  try {
    std::forward<F>(body)();
    return true;
  } catch (const std::exception& e) {
    logEscapedException(rpc, session_id, e.what());
  } catch (...) {
    logEscapedException(rpc, session_id, "non-standard exception");
  }
  return false;
}

}  // namespace semmap::server
