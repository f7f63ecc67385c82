#pragma once

// The service tests' data: a tiny forest trained at test time on synthetic
// 160x120 frames (cached in the build tree, so the one-process-per-test runs
// train it once) and synthetic test frames with ground truth. No server, no
// gRPC: service_core_test (also built under ThreadSanitizer) uses only this.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "semmap/forest/random_forest.h"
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
/// Trains a tiny forest of depth and height-above-floor features (issue
/// 23) on synthetic frames with their floor given (world z up, floor at
/// z = 0) and writes it to `path`; a few seconds.
Status writeHeightForest(const std::string& path);

/// A synthetic orbit of `frames` frames of scene `seed` (not a training
/// scene), rendered, with its ground truth.
struct TestSequence {
  synth::SyntheticSequence sequence;
  std::vector<RgbdFrame> frames;
};
Result<TestSequence> testSequence(std::uint64_t seed, int frames);

}  // namespace semmap::testing
