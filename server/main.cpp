// semmap-server: the long-running mapping service.
//
// Signals are handled synchronously: they are blocked in every thread and
// the main thread waits for them with sigwait, so SIGHUP (rescan models) and
// SIGINT/SIGTERM (clean shutdown, exit 0) run ordinary code, not handlers.
#include <pthread.h>

#include <csignal>
#include <cstdio>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "semmap/core/version.h"
#include "semmap/server/server.h"
#include "semmap/server/server_options.h"

int main(int argc, char** argv) {
  const auto parsed =
      semmap::server::parseServerArgs(std::vector<std::string>(argv + 1, argv + argc));
  if (!parsed.isOk()) {
    std::fprintf(stderr, "semmap-server: %s\n", parsed.status().message().c_str());
    return 2;
  }
  if (parsed->help) {
    std::fputs(parsed->help_text.c_str(), stdout);
    return 0;
  }
  if (parsed->version) {
    std::printf("semmap-server %s\n", std::string(semmap::versionString()).c_str());
    return 0;
  }
  spdlog::set_level(spdlog::level::from_str(parsed->options.log_level));

  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  // Before any thread starts, so every thread inherits the mask.
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  auto server = semmap::server::Server::start(parsed->options);
  if (!server.isOk()) {
    std::fprintf(stderr, "semmap-server: %s\n", server.status().toString().c_str());
    return 1;
  }
  spdlog::info("semmap-server {} serving on {}", semmap::versionString(), (*server)->address());
  for (;;) {
    int sig = 0;
    if (sigwait(&signals, &sig) != 0) continue;
    if (sig == SIGHUP) {
      spdlog::info("SIGHUP: rescanning models and re-reading tokens");
      (*server)->reloadModels();
      (void)(*server)->reloadTokens();
      continue;
    }
    spdlog::info("signal {}: shutting down", sig);
    break;
  }
  (*server)->shutdown();
  return 0;
}
