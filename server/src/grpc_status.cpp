#include "semmap/server/grpc_status.h"

#include <spdlog/spdlog.h>

namespace semmap::server {

void logEscapedException(std::string_view rpc, std::string_view session_id, std::string_view what) {
  spdlog::error("[{}{}{}] exception escaped the handler: {}", rpc,
                session_id.empty() ? "" : " session=", session_id, what);
}

}  // namespace semmap::server
