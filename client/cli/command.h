#pragma once

#include <functional>
#include <string>
#include <vector>

namespace semmap::cli {

/// A `semmap` subcommand. run() gets the arguments after the subcommand
/// name and returns the process exit code (0 ok, 1 failure, 2 bad usage).
struct Command {
  std::string name;
  std::string summary;
  std::function<int(const std::vector<std::string>& args)> run;
};

/// Registers a command at static-initialisation time. Command files are
/// compiled straight into the `semmap` executable (not a static library),
/// so the registrations are never dropped by the linker.
struct CommandRegistration {
  explicit CommandRegistration(Command command);
};

const std::vector<Command>& registeredCommands();

/// Exit codes shared by every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

}  // namespace semmap::cli
