#pragma once

#include <string>

namespace semmap::cli {

/// Prints a model file's classes, prior, trees (nodes, leaves, depth),
/// feature-kind usage and training parameters, as text or JSON. Returns
/// the exit code (kExitFailure with the loader's message for a bad file).
int inspectModelFile(const std::string& path, bool json);

}  // namespace semmap::cli
