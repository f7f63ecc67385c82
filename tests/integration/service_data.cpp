#include "service_data.h"

#include <fstream>
#include <random>

#include "common/forest/forest_test_util.h"
#include "semmap/forest/forest_io.h"
#include "semmap/forest/forest_trainer.h"
#include "semmap/synth/scene.h"

namespace semmap::testing {
namespace fs = std::filesystem;

namespace {

std::vector<RgbdFrame> framesOf(std::uint64_t seed, int count, double start_angle_deg = 0.0) {
  synth::SequenceOptions o;
  o.width_px = kTestWidth;
  o.height_px = kTestHeight;
  o.trajectory.num_frames = count;
  o.trajectory.start_angle_deg = start_angle_deg;
  auto seq = synth::makeSequence(o, seed);
  if (!seq.isOk()) return {};
  auto frames = synth::renderAll(*seq);
  return frames.isOk() ? *frames : std::vector<RgbdFrame>{};
}

fs::path cachePath(int num_trees) {
  return fs::path(SEMMAP_BINARY_DIR) / "test-models" /
         ("service-tiny-v4-" + std::to_string(num_trees) + ".forest");
}

Status ensureCached(int num_trees) {
  const fs::path path = cachePath(num_trees);
  if (fs::exists(path)) return okStatus();
  std::vector<RgbdFrame> train;
  for (std::uint64_t seed : {301u, 302u, 303u, 304u}) {
    auto f = framesOf(seed, 8);
    if (f.empty()) return internalError("rendering training frames failed");
    train.insert(train.end(), f.begin(), f.end());
  }
  // The scene of the full-stream test, from other viewpoints: a forest this
  // small cannot tell a can from a mug in an unseen scene at 160x120, and
  // the test is about fusion and queries, not about generalisation.
  {
    auto f = framesOf(kFullStreamSeed, 12, 15.0);
    if (f.empty()) return internalError("rendering training frames failed");
    train.insert(train.end(), f.begin(), f.end());
  }
  // 2 trees by default: the reload test uses 1.
  TrainOptions o = testing::quickTrainOptions(num_trees, 1000, 200, 14);
  o.features.max_offset = 40;  // px*m at 160x120
  o.features.max_region = 8;
  o.trees.prior = PriorMode::kUniform;
  o.trees.seed = 7;
  SEMMAP_ASSIGN_OR_RETURN(RandomForest forest,
                          trainForest(trainingDataFromFrames(train, synth::classTable()), o));
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  // Parallel test processes may race here: write privately, then rename.
  const fs::path tmp = path.string() + ".tmp" + std::to_string(std::random_device{}());
  SEMMAP_RETURN_IF_ERROR(saveForest(forest, tmp.string()));
  fs::rename(tmp, path, ec);
  if (ec) return internalError("caching the test forest failed: " + ec.message());
  return okStatus();
}

}  // namespace

Result<std::shared_ptr<const RandomForest>> tinyForest(int num_trees) {
  SEMMAP_RETURN_IF_ERROR(ensureCached(num_trees));
  return loadForest(cachePath(num_trees).string());
}

Status writeTinyForest(const std::string& path, int num_trees) {
  SEMMAP_RETURN_IF_ERROR(ensureCached(num_trees));
  std::error_code ec;
  fs::copy_file(cachePath(num_trees), path, fs::copy_options::overwrite_existing, ec);
  if (ec) return internalError("copying the test forest failed: " + ec.message());
  return okStatus();
}

Status writeHeightForest(const std::string& path) {
  std::vector<RgbdFrame> train;
  for (std::uint64_t seed : {301u, 302u}) {
    auto f = framesOf(seed, 6);
    if (f.empty()) return internalError("rendering training frames failed");
    train.insert(train.end(), f.begin(), f.end());
  }
  TrainOptions o = testing::quickTrainOptions(1, 500, 100, 10);
  o.features.families = FeatureFamilies::kDepth | FeatureFamilies::kHeight;
  o.features.max_offset = 40;
  o.features.max_region = 8;
  o.trees.prior = PriorMode::kUniform;
  o.trees.seed = 11;
  o.floor.up_W = Eigen::Vector3d::UnitZ();
  o.floor.floor_height_m = 0.0;
  SEMMAP_ASSIGN_OR_RETURN(RandomForest forest,
                          trainForest(trainingDataFromFrames(train, synth::classTable()), o));
  return saveForest(forest, path);
}

Result<TestSequence> testSequence(std::uint64_t seed, int frames) {
  synth::SequenceOptions o;
  o.width_px = kTestWidth;
  o.height_px = kTestHeight;
  o.trajectory.num_frames = frames;
  TestSequence out;
  SEMMAP_ASSIGN_OR_RETURN(out.sequence, synth::makeSequence(o, seed));
  SEMMAP_ASSIGN_OR_RETURN(out.frames, synth::renderAll(out.sequence));
  return out;
}

}  // namespace semmap::testing
