#pragma once

#include <string_view>

namespace semmap {

/// The project version (CMake project() version) and the git revision the
/// build came from ("unknown" outside a checkout).
std::string_view versionString();

}  // namespace semmap
