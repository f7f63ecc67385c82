#pragma once

// Every fuzz target defines LLVMFuzzerTestOneInput. Built with
// -DSEMMAP_FUZZ=ON (clang) they link libFuzzer; otherwise they link
// replay_main.cpp, which runs the given files and directories once, so the
// seed and regression corpora replay in every build's test suite.

#include <cstddef>
#include <cstdint>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace semmap::fuzz {

inline std::string_view asText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace semmap::fuzz
