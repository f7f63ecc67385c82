// Model files: exact round trips and clean errors for every kind of damage.
// Meant to run under AddressSanitizer/UBSan as well (SEMMAP_SANITIZE=ON).
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>

#include <gtest/gtest.h>

#include "forest_test_util.h"
#include "semmap/core/check.h"
#include "semmap/forest/forest_io.h"
#include "semmap/forest/forest_labeller.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

using testing::smallTrainOptions;
using testing::toyClasses;
using testing::toyFrame;

constexpr std::size_t kHeaderBytes = 20;  // magic, version, payload size
// The labelling hash of tiny_v3.forest (FormatThreeFileWithGeometricKindsLoads).
constexpr std::uint64_t kTinyV3Hash = 0x641e72186183ff6cull;

// The small forest's training, run afresh each call (fixed data and seed).
Result<RandomForest> trainSmallForest() {
  TrainOptions o = smallTrainOptions();
  o.trees.max_depth = 4;
  o.trees.candidates_per_family = 12;
  o.trees.thresholds_per_feature = 4;
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < 4; ++i)
    frames.push_back(toyFrame(24, 18, 40 + static_cast<std::uint64_t>(i)));
  return trainForest(trainingDataFromFrames(frames, toyClasses(3)), o);
}

const RandomForest& smallForest() {
  static const RandomForest forest = trainSmallForest().value();
  return forest;
}

std::uint64_t fnv1a64(const std::uint8_t* p, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

/// Rewrites the checksum so damage inside the payload reaches the decoder.
void fixChecksum(std::vector<std::uint8_t>& bytes) {
  if (bytes.size() < kHeaderBytes + 8) return;
  const std::uint64_t h = fnv1a64(bytes.data() + kHeaderBytes, bytes.size() - kHeaderBytes - 8);
  std::memcpy(bytes.data() + bytes.size() - 8, &h, 8);
}

bool isCleanError(const Status& s) {
  return s.code() == StatusCode::kDataLoss || s.code() == StatusCode::kInvalidArgument;
}

TEST(ForestIoTest, RoundTripIsExactAndLabelsBitIdentically) {
  const RandomForest& forest = smallForest();
  const std::vector<std::uint8_t> bytes = serializeForest(forest);
  auto back = deserializeForest(bytes);
  ASSERT_OK(back.status());
  EXPECT_TRUE(*back == forest);
  testing::TempDir dir;
  ASSERT_OK(saveForest(forest, dir.file("m.forest")));
  auto loaded = loadForest(dir.file("m.forest"));
  ASSERT_OK(loaded.status());
  EXPECT_TRUE(**loaded == forest);
  const RgbdFrame frame = toyFrame(24, 18, 77);
  auto a = ForestLabeller(std::make_shared<const RandomForest>(forest)).label(frame);
  auto b = ForestLabeller(*loaded).label(frame);
  ASSERT_OK(a.status());
  ASSERT_OK(b.status());
  ASSERT_EQ(a->probabilities.size(), b->probabilities.size());
  EXPECT_EQ(std::memcmp(a->probabilities.data(), b->probabilities.data(),
                        a->probabilities.size() * sizeof(float)),
            0);
}

TEST(ForestIoTest, EveryTruncationIsACleanError) {
  const std::vector<std::uint8_t> bytes = serializeForest(smallForest());
  for (std::size_t len = 0; len < bytes.size(); ++len) {
    const std::vector<std::uint8_t> cut(bytes.begin(),
                                        bytes.begin() + static_cast<std::ptrdiff_t>(len));
    const Status s = deserializeForest(cut).status();
    ASSERT_TRUE(isCleanError(s)) << "length " << len << ": " << s;
  }
}

TEST(ForestIoTest, EveryHeaderByteFlippedIsACleanError) {
  const std::vector<std::uint8_t> bytes = serializeForest(smallForest());
  for (std::size_t i = 0; i < kHeaderBytes; ++i) {
    for (std::uint8_t mask : {std::uint8_t{0x01}, std::uint8_t{0x80}, std::uint8_t{0xFF}}) {
      std::vector<std::uint8_t> bad = bytes;
      bad[i] ^= mask;
      const Status s = deserializeForest(bad).status();
      ASSERT_TRUE(isCleanError(s)) << "byte " << i << " mask " << int{mask} << ": " << s;
    }
  }
}

// Issue 21: the same data, options and seed give byte-identical model files
// (format 1 stored the training time, so no two runs' files matched).
TEST(ForestIoTest, TheSameSeedWritesTheSameBytes) {
  auto again = trainSmallForest();
  ASSERT_OK(again.status());
  EXPECT_EQ(serializeForest(*again), serializeForest(smallForest()));
  EXPECT_GT(again->trainingStats().training_time_s, 0.0) << "the run still knows its time";
  auto loaded = deserializeForest(serializeForest(*again));
  ASSERT_OK(loaded.status());
  EXPECT_TRUE(std::isnan(loaded->trainingStats().training_time_s)) << "not in the file";
}

std::vector<std::uint8_t> readBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
}

/// The format version in a model file's header; 0 when `bytes` is shorter
/// than the header.
std::uint32_t headerVersion(const std::vector<std::uint8_t>& bytes) {
  std::uint32_t version = 0;
  if (bytes.size() >= kHeaderBytes) std::memcpy(&version, bytes.data() + 8, 4);
  return version;
}

/// A checked-in model file, tests/common/forest/testdata/NAME: its bytes and
/// what loadForest() makes of it.
struct TestModel {
  std::string path;
  std::vector<std::uint8_t> bytes;
  Result<std::shared_ptr<const RandomForest>> forest;
};
TestModel readTestModel(const std::string& name) {
  const std::string path = SEMMAP_SOURCE_DIR "/tests/common/forest/testdata/" + name;
  return TestModel{path, readBytes(path), loadForest(path)};
}

// A model file of format 1 (tests/common/forest/testdata/tiny_v1.forest,
// written by `semmap train --data <synth 4 frames 160x120 seed 3> --trees 2
// --pixels 200 --max-depth 4 --candidates 10 --min-support 5 --seed 5`
// before format 2) still loads, with its recorded training time.
TEST(ForestIoTest, FormatOneFilesStillLoad) {
  const TestModel v1 = readTestModel("tiny_v1.forest");
  ASSERT_GT(v1.bytes.size(), kHeaderBytes);
  ASSERT_EQ(headerVersion(v1.bytes), 1u);
  ASSERT_OK(v1.forest.status());
  const RandomForest& forest = **v1.forest;
  EXPECT_EQ(forest.numTrees(), 2);
  EXPECT_EQ(forest.numClasses(), 5);
  EXPECT_EQ(forest.trainingStats().num_samples, 800u);
  EXPECT_GT(forest.trainingStats().training_time_s, 0.0);
  // Written again it is the current format and loads as the same forest.
  const std::vector<std::uint8_t> v3 = serializeForest(forest);
  EXPECT_EQ(headerVersion(v3), kForestFormatVersion);
  // Format 2 is format 1 without the 8-byte time; format 3 adds 12 bytes
  // of normal options.
  EXPECT_EQ(v3.size(), v1.bytes.size() - 8 + 12);
  auto back = deserializeForest(v3);
  ASSERT_OK(back.status());
  EXPECT_TRUE(*back == forest);
}

std::uint64_t labellingHash(const std::shared_ptr<const RandomForest>& forest,
                            const RgbdFrame& frame) {
  auto labelled = ForestLabeller(forest).label(frame);
  SEMMAP_CHECK(labelled.isOk()) << labelled.status().toString();
  return fnv1a64(reinterpret_cast<const std::uint8_t*>(labelled->probabilities.data()),
                 labelled->probabilities.size() * sizeof(float));
}

// Issue 23 bumped the format to 3. The checked-in files of formats 1 and 2
// (tiny_v2.forest: the tiny_v1 command above, run at commit 39e512e) label
// a fixed frame exactly as the build before the bump did: the FNV-1a hash
// of the probabilities was printed by that build.
TEST(ForestIoTest, OlderFormatsLabelExactlyAsBefore) {
  constexpr std::uint64_t kHashBeforeFormat3 = 0xe8a2d2069e6cf29dull;
  const RgbdFrame frame = toyFrame(160, 120, 77);
  for (std::uint32_t v : {1u, 2u}) {
    const TestModel model = readTestModel("tiny_v" + std::to_string(v) + ".forest");
    ASSERT_GT(model.bytes.size(), kHeaderBytes) << model.path;
    ASSERT_EQ(headerVersion(model.bytes), v);
    ASSERT_OK(model.forest.status());
    EXPECT_EQ((*model.forest)->geometryPlanes(), 0u);
    EXPECT_EQ((*model.forest)->featureParams().normals, NormalOptions{});
    EXPECT_EQ(labellingHash(*model.forest, frame), kHashBeforeFormat3) << model.path;
  }
}

// A checked-in format-3 model with the geometric families
// (tests/common/forest/testdata/tiny_v3.forest, written by `semmap train
// --data <synth 4 frames 160x120 seed 3> --trees 2 --pixels 200 --max-depth
// 4 --candidates 10 --min-support 5 --seed 5 --families
// both,normal,world-normal,height,curvature --normal-block 9`) loads and
// labels as it did when it was written.
TEST(ForestIoTest, FormatThreeFileWithGeometricKindsLoads) {
  const TestModel v3 = readTestModel("tiny_v3.forest");
  ASSERT_GT(v3.bytes.size(), kHeaderBytes);
  ASSERT_EQ(headerVersion(v3.bytes), 3u);
  ASSERT_OK(v3.forest.status());
  const std::shared_ptr<const RandomForest>& forest = *v3.forest;
  EXPECT_EQ(forest->featureParams().normals.block_px, 9);
  EXPECT_EQ(toString(forest->featureParams().families),
            "color,depth,normal,world-normal,height,curvature");
  EXPECT_NE(forest->geometryPlanes(), 0u);
  EXPECT_EQ(serializeForest(*forest), v3.bytes) << "rewritten byte for byte";
  RgbdFrame frame = toyFrame(160, 120, 77);
  Eigen::Isometry3d T_W_C = Eigen::Isometry3d::Identity();
  T_W_C.translation() = Eigen::Vector3d(0.1, 0.2, 1.0);
  frame.T_W_C = T_W_C;
  LabellerOptions o;
  o.floor.up_W = Eigen::Vector3d(0.0, -1.0, 0.0);
  o.floor.floor_height_m = -1.5;
  auto labelled = ForestLabeller(forest, o).label(frame);
  ASSERT_OK(labelled.status());
  const std::uint64_t hash =
      fnv1a64(reinterpret_cast<const std::uint8_t*>(labelled->probabilities.data()),
              labelled->probabilities.size() * sizeof(float));
  EXPECT_EQ(hash, kTinyV3Hash) << std::hex << hash;
}

// A forest with every geometric kind round-trips exactly; format 2 readers'
// limits still hold for format 2 files (no geometric kind in them).
TEST(ForestIoTest, GeometricForestRoundTripsAndOldFormatsRejectNewKinds) {
  TrainOptions o = smallTrainOptions();
  o.trees.max_depth = 5;
  o.features.families = parseFeatureFamilies("both,normal,curvature").value();
  o.features.normals.block_px = 7;
  o.features.normals.step_px = 1;
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < 4; ++i)
    frames.push_back(toyFrame(48, 36, 60 + static_cast<std::uint64_t>(i)));
  auto trained = trainForest(trainingDataFromFrames(frames, toyClasses(3)), o);
  ASSERT_OK(trained.status());
  bool geometric = false;
  for (const DecisionTree& tree : trained->trees())
    for (const ForestNode& n : tree.nodes)
      geometric |= !n.isLeaf() && isGeometricKind(n.feature.kind);
  ASSERT_TRUE(geometric) << "the test needs a forest with the new kinds";
  std::vector<std::uint8_t> bytes = serializeForest(*trained);
  auto back = deserializeForest(bytes);
  ASSERT_OK(back.status());
  EXPECT_TRUE(*back == *trained);
  EXPECT_EQ(back->featureParams().normals.step_px, 1);
  const RgbdFrame frame = toyFrame(48, 36, 99);
  auto shared = std::make_shared<const RandomForest>(*trained);
  auto loaded = std::make_shared<const RandomForest>(std::move(back).value());
  EXPECT_EQ(labellingHash(shared, frame), labellingHash(loaded, frame));
  // The same bytes claiming format 2 cannot carry the new families.
  std::uint32_t two = 2;
  std::memcpy(bytes.data() + 8, &two, 4);
  const Status s = deserializeForest(bytes).status();
  EXPECT_TRUE(isCleanError(s)) << s;
}

TEST(ForestIoTest, WrongVersionSaysSo) {
  std::vector<std::uint8_t> bytes = serializeForest(smallForest());
  bytes[8] = 99;
  const Status s = deserializeForest(bytes, "m.forest").status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("version 99"), std::string::npos) << s;
}

TEST(ForestIoTest, CorruptedPayloadFailsTheChecksum) {
  std::vector<std::uint8_t> bytes = serializeForest(smallForest());
  bytes[bytes.size() / 2] ^= 0x10;
  const Status s = deserializeForest(bytes).status();
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_NE(s.message().find("checksum"), std::string::npos) << s;
}

// 10 000 seeded mutations (byte changes, insertions, deletions), half of
// them with a recomputed checksum so the payload decoder sees them. Every
// result is a clean error or a forest that passes validation and labels an
// image without crashing.
TEST(ForestIoTest, RandomMutationsNeverCrash) {
  const std::vector<std::uint8_t> bytes = serializeForest(smallForest());
  const RgbdFrame frame = toyFrame(24, 18, 5);
  auto image = FeatureImage::create(frame);
  ASSERT_OK(image.status());
  std::mt19937_64 rng(20261213);
  int accepted = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    std::vector<std::uint8_t> m = bytes;
    const int edits = 1 + static_cast<int>(rng() % 6);
    for (int e = 0; e < edits && !m.empty(); ++e) {
      const std::size_t pos = rng() % m.size();
      switch (rng() % 4) {
        case 0:
          m[pos] = static_cast<std::uint8_t>(rng());
          break;
        case 1:
          m[pos] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
          break;
        case 2:
          m.insert(m.begin() + static_cast<std::ptrdiff_t>(pos), static_cast<std::uint8_t>(rng()));
          break;
        default:
          m.erase(m.begin() + static_cast<std::ptrdiff_t>(pos));
          break;
      }
    }
    if (trial % 2 == 0) {
      // Keep the header's payload size consistent too, so decoding starts.
      if (m.size() >= kHeaderBytes + 8) {
        const std::uint64_t payload = m.size() - kHeaderBytes - 8;
        std::memcpy(m.data() + 12, &payload, 8);
        std::memcpy(m.data(), "SMFOREST", 8);
        const std::uint32_t v = kForestFormatVersion;
        std::memcpy(m.data() + 8, &v, 4);
      }
      fixChecksum(m);
    }
    auto r = deserializeForest(m);
    if (r.isOk()) {
      ++accepted;
      auto forest = std::make_shared<const RandomForest>(std::move(r).value());
      LabellerOptions one;
      one.threads = 1;
      const ClassProbabilityImage out = ForestLabeller(forest, one).label(*image);
      EXPECT_EQ(out.width, 24);
    } else {
      ASSERT_TRUE(isCleanError(r.status())) << "trial " << trial << ": " << r.status();
    }
  }
  // Mutations of thresholds or offsets can yield another valid forest; most
  // must still be rejected.
  EXPECT_LT(accepted, 5000);
}

TEST(ForestIoTest, HostileCountsAreRejectedWithoutAllocating) {
  std::vector<std::uint8_t> bytes = serializeForest(smallForest());
  // The first tree's node count sits right after the tree count; find the
  // tree count (u32 2) after the fixed-size parameter block by re-encoding
  // a forest with a huge claim is not possible, so patch every u32 that
  // equals the first tree's node count.
  const std::uint32_t nodes = static_cast<std::uint32_t>(smallForest().tree(0).numNodes());
  int patched = 0;
  for (std::size_t i = kHeaderBytes; i + 8 <= bytes.size() - 8; ++i) {
    std::uint32_t a, b;
    std::memcpy(&a, bytes.data() + i, 4);
    std::memcpy(&b, bytes.data() + i + 4, 4);
    if (a == nodes && b == static_cast<std::uint32_t>(smallForest().tree(0).numLeaves(3))) {
      std::vector<std::uint8_t> bad = bytes;
      const std::uint32_t huge = 0xFFFFFFF0u;
      std::memcpy(bad.data() + i, &huge, 4);
      fixChecksum(bad);
      const Status s = deserializeForest(bad).status();
      EXPECT_TRUE(isCleanError(s)) << s;
      ++patched;
    }
  }
  EXPECT_GE(patched, 1);
}

TEST(ForestIoTest, MissingFileIsNotFound) {
  EXPECT_STATUS_CODE(loadForest("/nonexistent/dir/model.forest").status(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace semmap
