// semmap-server: the long-running mapping service.
#include <csignal>
#include <cstdio>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "semmap/core/arg_parser.h"
#include "semmap/core/version.h"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  semmap::ArgParser parser("semmap-server", "The semmap mapping service.");
  parser.flag("version", "print the version and exit");
  const semmap::Status status = parser.parse(std::vector<std::string>(argv + 1, argv + argc));
  if (!status.isOk()) {
    std::fprintf(stderr, "semmap-server: %s\n", status.message().c_str());
    return 2;
  }
  if (parser.helpRequested()) {
    std::fputs(parser.helpText().c_str(), stdout);
    return 0;
  }
  if (parser.flagSet("version")) {
    std::printf("semmap-server %s\n", std::string(semmap::versionString()).c_str());
    return 0;
  }
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  spdlog::info("semmap-server {} started", semmap::versionString());
  while (!g_stop) {
    struct timespec ts{0, 50'000'000};
    nanosleep(&ts, nullptr);
  }
  spdlog::info("semmap-server stopping");
  return 0;
}
