#pragma once

/// @file
/// Names of map files that clients choose (SaveMap): what may be created in
/// a directory shared by several clients.

#include <cstddef>
#include <string_view>

#include "semmap/core/status.h"

namespace semmap {

/// The extension of map files written for clients (SaveMap, the CLI).
inline constexpr std::string_view kMapFileExtension = ".smap";
/// Longest map file name accepted, extension included.
inline constexpr std::size_t kMaxMapFileNameLength = 128;

/// kInvalidArgument unless `name` is a plain file name that is safe to
/// create in a shared directory from a client's request: 1 to
/// kMaxMapFileNameLength characters of [A-Za-z0-9._-], starting with a
/// letter or digit, without "..", ending in kMapFileExtension with a
/// non-empty stem. Directories, hidden files, spaces, control characters
/// and other extensions are refused.
Status validateMapFileName(std::string_view name);

}  // namespace semmap
