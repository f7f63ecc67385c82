#include "semmap/core/check.h"

#include <cstdio>
#include <cstdlib>

namespace semmap::internal {
namespace {
// stderr directly: the default spdlog logger writes to stdout, and a dying
// process must leave its reason where operators and death tests look.
void defaultHandler(const std::string& message) {
  std::fflush(nullptr);
  std::fprintf(stderr, "FATAL %s\n", message.c_str());
  std::fflush(stderr);
}
CheckHandler g_handler = &defaultHandler;
}  // namespace

void setCheckHandler(CheckHandler handler) {
  g_handler = handler ? handler : &defaultHandler;
}

CheckFailure::CheckFailure(const char* file, int line, const char* condition) {
  stream_ << file << ":" << line << ": check failed: " << condition << " ";
}

CheckFailure::~CheckFailure() {
  g_handler(stream_.str());
  std::abort();
}

}  // namespace semmap::internal
