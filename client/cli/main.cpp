// `semmap`: the command-line tool. Each subcommand lives in its own
// cmd_*.cpp and registers itself; this file only dispatches.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "cli/command.h"
#include "semmap/core/version.h"

namespace semmap::cli {
namespace {
std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}

void printUsage(std::FILE* out) {
  std::fprintf(out,
               "usage: semmap <command> [options]\n\nsemmap %s — semantic 3D mapping from RGB-D "
               "frames\n\ncommands:\n",
               std::string(versionString()).c_str());
  auto commands = registeredCommands();
  std::sort(commands.begin(), commands.end(),
            [](const Command& a, const Command& b) { return a.name < b.name; });
  for (const auto& c : commands)
    std::fprintf(out, "  %-12s %s\n", c.name.c_str(), c.summary.c_str());
  std::fprintf(out, "\n`semmap <command> --help` describes a command's options.\n");
}
}  // namespace

CommandRegistration::CommandRegistration(Command command) {
  registry().push_back(std::move(command));
}
const std::vector<Command>& registeredCommands() {
  return registry();
}

}  // namespace semmap::cli

int main(int argc, char** argv) {
  using namespace semmap::cli;
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  if (argc < 2) {
    printUsage(stderr);
    return kExitUsage;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    printUsage(stdout);
    return kExitOk;
  }
  if (name == "--version" || name == "version") {
    std::printf("semmap %s\n", std::string(semmap::versionString()).c_str());
    return kExitOk;
  }
  for (const auto& command : registeredCommands()) {
    if (command.name != name) continue;
    try {
      return command.run(std::vector<std::string>(argv + 2, argv + argc));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "semmap %s: unexpected error: %s\n", name.c_str(), e.what());
      return kExitFailure;
    }
  }
  std::fprintf(stderr, "semmap: unknown command '%s'\n\n", name.c_str());
  printUsage(stderr);
  return kExitUsage;
}
