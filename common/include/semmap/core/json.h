#pragma once

#include <string>
#include <string_view>

namespace semmap {

/// `text` escaped for the inside of a JSON string (RFC 8259): `"` and `\`
/// are escaped, \n, \t and \r take their short forms, every other control
/// character below 0x20 becomes \u00XX. Bytes from 0x80 pass unchanged (the
/// caller's text is UTF-8). The one escaper of the engine and the CLI.
std::string jsonEscape(std::string_view text);

/// `text` as a JSON string: jsonEscape(text) in double quotes.
std::string jsonString(std::string_view text);

}  // namespace semmap
