#include "semmap/core/version.h"

#ifndef SEMMAP_VERSION
#define SEMMAP_VERSION "0.0.0"
#endif
#ifndef SEMMAP_GIT_REVISION
#define SEMMAP_GIT_REVISION "unknown"
#endif

namespace semmap {
std::string_view versionString() {
  return SEMMAP_VERSION " (" SEMMAP_GIT_REVISION ")";
}
}  // namespace semmap
