#pragma once

// String helpers of the engine's text formats (dataset lists, camera files,
// class tables, config files): strict number parsing, splitting, trimming.

#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/result.h"

namespace semmap {

/// Parses an integer/double strictly (whole string, no trailing junk).
Result<long long> parseInt(std::string_view text, std::string_view what);
Result<double> parseDouble(std::string_view text, std::string_view what);

/// Splits on a delimiter, keeping empty fields.
std::vector<std::string> split(std::string_view text, char delimiter);
/// Strips leading and trailing white space.
std::string_view trim(std::string_view text);
/// ASCII case-insensitive equality (class names, option values).
bool equalsIgnoreCase(std::string_view a, std::string_view b);

/// One line of a line-based text file (class tables, token files, config
/// files): its 1-based number, and its text without the `#` comment and
/// trimmed. `text` views the string the line was taken from.
struct ContentLine {
  int number = 0;
  std::string_view text;
};
/// The lines of `text` (split at '\n') that hold more than a comment and
/// white space. The views point into `text`, which must outlive them.
std::vector<ContentLine> contentLines(std::string_view text);

}  // namespace semmap
