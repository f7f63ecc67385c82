#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "common/map/map_test_scene.h"
#include "common/map/map_test_util.h"
#include "semmap/map/semantic_map.h"
#include "semmap/persist/journal.h"
#include "semmap/persist/session_store.h"
#include "semmap/persist/update_codec.h"
#include "testing/test_util.h"

namespace semmap::persist {
namespace {

using testing::mapTestClasses;

bool sameUpdate(const MapFrameUpdate& a, const MapFrameUpdate& b) {
  return a.num_classes == b.num_classes && a.log_offset == b.log_offset &&
         a.log_voxel_prior == b.log_voxel_prior && a.evidence_log_floor == b.evidence_log_floor &&
         a.voxel_morton == b.voxel_morton && a.voxel_pixels == b.voxel_pixels &&
         a.voxel_evidence == b.voxel_evidence && a.voxel_mean == b.voxel_mean &&
         a.free_space == b.free_space && a.free_level == b.free_level &&
         a.free_cells == b.free_cells && a.has_view == b.has_view &&
         a.sensor_origin_W[0] == b.sensor_origin_W[0] &&
         a.sensor_origin_W[1] == b.sensor_origin_W[1] &&
         a.sensor_origin_W[2] == b.sensor_origin_W[2] && a.timestamp_s == b.timestamp_s;
}

/// A live map fused from a small synthetic orbit (free space on), the
/// update of every frame, and a copy of the map after every frame.
struct Recorded {
  std::vector<MapFrameUpdate> updates;
  std::vector<SemanticMap> after;  ///< after[i]: the map after frame i
  MapOptions options;
};

Recorded record(ObservationMode model, int frames = 6,
                FreeSpaceMode mode = FreeSpaceMode::kClearSeenSurface) {
  testing::MapScene scene;
  scene.boxes.push_back({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.2, 0.2, 0.2), 2});
  scene.boxes.push_back({Eigen::Vector3d(0.3, 0, 0), Eigen::Vector3d(0.4, 0.1, 0.3), 1});
  const PinholeCamera camera = testing::smallCamera();
  Recorded r;
  r.options.free_space = true;
  r.options.free_space_mode = mode;
  r.options.observation_mode = model;
  auto live = SemanticMap::create(r.options, mapTestClasses(3));
  EXPECT_TRUE(live.isOk());
  for (const auto& T_W_C : testing::orbitPoses({0.1, 0.1, 0.1}, 0.9, 0.6, frames)) {
    const auto view = testing::renderScene(scene, camera, T_W_C);
    const auto probs = testing::softFromLabels(view.frame.labels, 3, 0.6f);
    auto update = live->prepareUpdate(view.frame, probs);
    EXPECT_TRUE(update.isOk()) << update.status();
    EXPECT_OK(live->applyUpdate(*update));
    r.updates.push_back(*std::move(update));
    r.after.push_back(live->clone());
  }
  return r;
}

TEST(UpdateCodec, RoundTripsRealUpdatesAndReplaysToTheSameMap) {
  for (const ObservationMode model :
       {ObservationMode::kPerFrameAverage, ObservationMode::kIndependent}) {
    Recorded r = record(model);
    auto replayed = SemanticMap::create(r.options, mapTestClasses(3));
    ASSERT_TRUE(replayed.isOk());
    bool had_free_cells = false;
    for (const MapFrameUpdate& u : r.updates) {
      for (const int level : {0, 1, 3}) {
        Result<MapFrameUpdate> back = decodeUpdate(encodeUpdate(u, {level}));
        ASSERT_TRUE(back.isOk()) << back.status();
        EXPECT_TRUE(sameUpdate(*back, u)) << "zstd level " << level;
      }
      had_free_cells |= !u.free_cells.empty();
      ASSERT_OK(replayed->applyUpdate(*decodeUpdate(encodeUpdate(u))));
    }
    EXPECT_TRUE(had_free_cells);
    EXPECT_TRUE(replayed->sameTree(r.after.back()));
  }
}

TEST(UpdateCodec, FullRayCastUpdatesReplayToTheSameMap) {
  // Full mode creates free voxels in unknown space; the journal must carry
  // that mode so a replay creates them too.
  Recorded r = record(ObservationMode::kPerFrameAverage, 4, FreeSpaceMode::kFullRayCast);
  auto replayed = SemanticMap::create(r.options, mapTestClasses(3));
  ASSERT_TRUE(replayed.isOk());
  for (const MapFrameUpdate& u : r.updates) {
    ASSERT_EQ(u.free_space, MapFrameUpdate::FreeSpace::kFullRayCast);
    ASSERT_FALSE(u.free_cells.empty());
    Result<MapFrameUpdate> back = decodeUpdate(encodeUpdate(u));
    ASSERT_TRUE(back.isOk()) << back.status();
    EXPECT_TRUE(sameUpdate(*back, u));
    ASSERT_OK(replayed->applyUpdate(*back));
  }
  EXPECT_TRUE(replayed->sameTree(r.after.back()));
}

TEST(UpdateCodec, EmptyUpdateRoundTrips) {
  MapFrameUpdate u;
  u.num_classes = 2;
  u.log_offset = {0.1f, 0.2f};
  u.log_voxel_prior = {-0.7f, -0.7f};
  u.evidence_log_floor = -9.2f;
  Result<MapFrameUpdate> back = decodeUpdate(encodeUpdate(u));
  ASSERT_TRUE(back.isOk()) << back.status();
  EXPECT_TRUE(sameUpdate(*back, u));
}

TEST(UpdateCodec, DamagedEncodingsAreErrorsNeverCrashes) {
  const Recorded r = record(ObservationMode::kPerFrameAverage, 2);
  for (const int level : {0, 1}) {
    const std::string bytes = encodeUpdate(r.updates.back(), {level});
    for (std::size_t cut = 0; cut < bytes.size(); ++cut)
      EXPECT_FALSE(decodeUpdate(std::string_view(bytes).substr(0, cut)).isOk()) << cut;
    std::mt19937 rng(7);
    for (int i = 0; i < 300; ++i) {
      std::string bad = bytes;
      bad[rng() % bad.size()] ^= static_cast<char>(1 + rng() % 255);
      (void)decodeUpdate(bad);  // an error or some update; must not crash or over-allocate
    }
  }
  std::string future = encodeUpdate(r.updates.back());
  future[0] = 3;
  EXPECT_EQ(decodeUpdate(future).status().code(), StatusCode::kInvalidArgument);
}

// A journal of real frame records cut at sampled byte offsets (every
// record boundary and its neighbours, plus random cuts) restores exactly
// the frames wholly before the cut.
TEST(UpdateCodec, JournalOfRealRecordsTruncatedAtSampledOffsetsReplaysTheWholeRecords) {
  const Recorded r = record(ObservationMode::kPerFrameAverage, 5);
  std::string journal = encodeJournalHeader();
  std::vector<std::size_t> ends;
  for (std::size_t i = 0; i < r.updates.size(); ++i) {
    journal += encodeJournalRecord(i + 1, static_cast<std::uint32_t>(RecordType::kFrameUpdate),
                                   encodeFrameRecord(i + 1, encodeUpdate(r.updates[i])));
    ends.push_back(journal.size());
  }
  std::vector<std::size_t> cuts = {0, kJournalHeaderBytes};
  for (const std::size_t e : ends) cuts.insert(cuts.end(), {e - 1, e, e + 1});
  std::mt19937 rng(11);
  for (int i = 0; i < 40; ++i) cuts.push_back(rng() % journal.size());
  for (const std::size_t cut : cuts) {
    if (cut > journal.size()) continue;
    Result<JournalContents> c = parseJournal(std::string_view(journal).substr(0, cut), "j");
    ASSERT_TRUE(c.isOk());
    std::size_t whole = 0;
    while (whole < ends.size() && ends[whole] <= cut) ++whole;
    ASSERT_EQ(c->records.size(), whole) << "cut " << cut;
    auto map = SemanticMap::create(r.options, mapTestClasses(3));
    ASSERT_TRUE(map.isOk());
    for (const JournalRecord& rec : c->records) {
      Result<FrameRecord> f = decodeFrameRecord(rec.payload);
      ASSERT_TRUE(f.isOk());
      EXPECT_EQ(f->frame_sequence, rec.sequence);
      ASSERT_OK(map->applyUpdate(*decodeUpdate(f->update_bytes)));
    }
    if (whole > 0) {
      EXPECT_TRUE(map->sameTree(r.after[whole - 1])) << "cut " << cut;
    } else {
      EXPECT_EQ(map->counts().leaf_voxels, 0u);
    }
  }
}

}  // namespace
}  // namespace semmap::persist

namespace semmap::persist {
namespace {

// testdata/update_v1.bin is the first update of record(kPerFrameAverage, 2)
// encoded by the version-1 codec (zstd level 1), before the view. It
// decodes to the same update without a view, and replays to the same tree.
TEST(UpdateCodec, VersionOneStillDecodes) {
  // append, not operator+: GCC 12's false -Warray-bounds under PCH.
  std::string path = SEMMAP_SOURCE_DIR;
  path.append("/tests/common/persist/testdata/update_v1.bin");
  std::ifstream f(path, std::ios::binary);
  ASSERT_TRUE(f.good());
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ASSERT_EQ(static_cast<int>(bytes[0]), 1);
  Result<MapFrameUpdate> old = decodeUpdate(bytes);
  ASSERT_TRUE(old.isOk()) << old.status();
  EXPECT_FALSE(old->has_view);
  Recorded r = record(ObservationMode::kPerFrameAverage, 2);
  MapFrameUpdate now = r.updates.front();
  EXPECT_TRUE(now.has_view);
  now.has_view = false;
  now.sensor_origin_W[0] = now.sensor_origin_W[1] = now.sensor_origin_W[2] = 0.0f;
  now.timestamp_s = 0.0;
  EXPECT_TRUE(sameUpdate(*old, now));
  auto replayed = SemanticMap::create(r.options, mapTestClasses(3));
  ASSERT_TRUE(replayed.isOk());
  ASSERT_OK(replayed->applyUpdate(*old));
  EXPECT_TRUE(replayed->sameTree(r.after.front()));
  EXPECT_TRUE(replayed->blockViews().empty()) << "a version-1 update carries no view";
  EXPECT_FALSE(r.after.front().blockViews().empty());
}

// The view survives encoding, and a replay records the same block views.
TEST(UpdateCodec, ViewsReplayToTheSameBlockViews) {
  Recorded r = record(ObservationMode::kPerFrameAverage, 3);
  auto replayed = SemanticMap::create(r.options, mapTestClasses(3));
  ASSERT_TRUE(replayed.isOk());
  for (const MapFrameUpdate& u : r.updates) {
    Result<MapFrameUpdate> back = decodeUpdate(encodeUpdate(u));
    ASSERT_TRUE(back.isOk()) << back.status();
    EXPECT_TRUE(back->has_view);
    ASSERT_OK(replayed->applyUpdate(*back));
  }
  EXPECT_EQ(replayed->serialize(), r.after.back().serialize());
}

}  // namespace
}  // namespace semmap::persist
