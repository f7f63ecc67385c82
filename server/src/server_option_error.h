#pragma once

// What the server's option reading (server_args.cpp) and checking
// (server_options.cpp) say about a bad value, in one wording.

#include <string>

#include "semmap/core/status.h"

namespace semmap::server::internal {

/// kInvalidArgument "server option FIELD = 'VALUE': WHY".
inline Status badOption(const std::string& field, const std::string& value,
                        const std::string& why) {
  return invalidArgumentError("server option " + field + " = '" + value + "': " + why);
}

}  // namespace semmap::server::internal
