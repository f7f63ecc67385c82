#pragma once

// Shared set-up of the service integration tests: a tiny forest trained at
// test time on synthetic 160x120 frames (cached in the build tree, so the
// one-process-per-test runs train it once), synthetic test frames with
// ground truth, and a real server on 127.0.0.1 port 0 reached through the
// client library.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "lib/mapping_client.h"
#include "semmap/forest/random_forest.h"
#include "semmap/server/server.h"
#include "semmap/server/server_options.h"
#include "semmap/synth/sequence.h"
#include "testing/test_util.h"

namespace semmap::testing {

inline constexpr int kTestWidth = 160;
inline constexpr int kTestHeight = 120;
/// The scene streamed by the full-stream test (the forest also saw it from
/// other viewpoints).
inline constexpr std::uint64_t kFullStreamSeed = 401;

/// Trains (or loads the cached) tiny forest: `num_trees` trees on frames of
/// three synthetic scenes. Deterministic.
Result<std::shared_ptr<const RandomForest>> tinyForest(int num_trees = 2);
/// Copies the cached tiny forest file to `path`.
Status writeTinyForest(const std::string& path, int num_trees = 2);

/// A synthetic orbit of `frames` frames of scene `seed` (not a training
/// scene), rendered, with its ground truth.
struct TestSequence {
  synth::SyntheticSequence sequence;
  std::vector<RgbdFrame> frames;
};
Result<TestSequence> testSequence(std::uint64_t seed, int frames);

/// A server with a model dir holding "tiny.forest", and a connected client.
class ServiceTest : public ::testing::Test {
 protected:
  /// Tests adjust options_ before calling startServer().
  void SetUp() override;
  void TearDown() override;
  void startServer();

  server::ServerOptions options_;
  std::unique_ptr<TempDir> dir_;
  std::string model_dir_;
  std::string map_dir_;
  std::unique_ptr<server::Server> server_;
  std::unique_ptr<client::MappingClient> client_;
  /// What startServer()'s client connects with (its address is the server's).
  client::ClientOptions client_options_;
};

}  // namespace semmap::testing
