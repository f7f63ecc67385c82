#pragma once

#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "cli/command.h"
#include "semmap/args/arg_parser.h"
#include "semmap/core/progress.h"
#include "semmap/core/status.h"

namespace semmap::cli {

/// Parses args; prints help (returns kExitOk) or the error (returns
/// kExitUsage) when the command should stop. Returns -1 to continue.
inline int parseOrExit(ArgParser& parser, const std::vector<std::string>& args) {
  const Status status = parser.parse(args);
  if (!status.isOk()) {
    std::fprintf(stderr, "%s\n", status.message().c_str());
    return kExitUsage;
  }
  if (parser.helpRequested()) {
    std::fputs(parser.helpText().c_str(), stdout);
    return kExitOk;
  }
  return -1;
}

/// Prints "semmap <cmd>: <status>" to stderr and returns kExitFailure, or
/// kExitUsage for kInvalidArgument raised by option values.
/// --quiet for a command with a ProgressReporter.
inline void addProgressOptions(ArgParser& p) {
  p.flag("quiet",
         "no progress (on a terminal one line redrawn in place, otherwise a line with rate and "
         "ETA every 10 s or 10 %)");
}
inline ProgressOptions progressOptions(const ArgParser& p) {
  ProgressOptions o;
  if (p.flagSet("quiet")) o.mode = ProgressOptions::Mode::kOff;
  return o;
}

inline int reportError(const std::string& command, const Status& status) {
  std::fprintf(stderr, "semmap %s: %s\n", command.c_str(), status.toString().c_str());
  return kExitFailure;
}

/// Creates `dir` and its parents when missing (an output folder named on the
/// command line); an error names the folder and the reason.
inline Status ensureDirectory(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return internalError("cannot create " + dir + ": " + ec.message());
  return okStatus();
}

}  // namespace semmap::cli
