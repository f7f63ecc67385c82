#include <gtest/gtest.h>

#include "semmap/persist/snapshot.h"
#include "testing/test_util.h"

namespace semmap::persist {
namespace {

SessionMetadata sampleMeta() {
  // Designated initialisers: GCC 12 reports a false -Wrestrict for some
  // assignments of literals to std::string members.
  return SessionMetadata{.session_id = "kitchen-1",
                         .owner = "robot-7",
                         .model = "kitchen",
                         .label_stride = 2,
                         .up_W = std::nullopt,
                         .floor_height_m = std::nullopt,
                         .imported = true,
                         .created_unix_s = 1765900000.125,
                         .frames_fused = 1234,
                         .frames_rejected = 5,
                         .last_frame_sequence = 99999,
                         .journal_sequence = 77,
                         .saved_name = "mine.smap",
                         .snapshot_unix_s = 1765900100.5,
                         .extra = {}};
}

TEST(Snapshot, RoundTripKeepsEveryFieldAndUnknownKeys) {
  SessionMetadata m = sampleMeta();
  m.extra.emplace("lease_epoch", "3");  // a key of a newer build
  // append, not operator+ of two temporaries: gcc 12 at -O1 warns about
  // the inlined memcpy of the latter (a false -Warray-bounds).
  const std::string map_bytes = std::string("SEMMAPMP").append(1000, '\x07');
  Result<Snapshot> s = decodeSnapshot(encodeSnapshot(m, map_bytes), "snap");
  ASSERT_TRUE(s.isOk()) << s.status();
  EXPECT_EQ(s->meta, m);
  EXPECT_EQ(s->map_bytes, map_bytes);
  EXPECT_FALSE(s->meta.up_W.has_value());
  EXPECT_FALSE(s->meta.floor_height_m.has_value());
}

// Issue 23: the session's floor travels as two more keys, exactly (the
// shortest round-trip text of each double).
TEST(Snapshot, TheFloorRoundTripsAndBadFloorTextIsDataLoss) {
  SessionMetadata m = sampleMeta();
  m.up_W = Eigen::Vector3d(0.1, -0.98, 1.0 / 3.0);
  m.floor_height_m = -1.25e-3;
  Result<Snapshot> s = decodeSnapshot(encodeSnapshot(m, "map"), "snap");
  ASSERT_TRUE(s.isOk()) << s.status();
  EXPECT_EQ(s->meta, m);
  ASSERT_TRUE(s->meta.up_W.has_value());
  EXPECT_EQ(s->meta.up_W->z(), 1.0 / 3.0);
  for (const char* bad_up : {"1,2", "1,2,3,4", "1,,3", "x,0,1", "nan,0,1"}) {
    SessionMetadata b = sampleMeta();
    b.extra.emplace("up_w", bad_up);
    EXPECT_EQ(decodeSnapshot(encodeSnapshot(b, "map"), "snap").status().code(),
              StatusCode::kDataLoss)
        << bad_up;
  }
  SessionMetadata b = sampleMeta();
  b.extra.emplace("floor_height_m", "inf");
  EXPECT_EQ(decodeSnapshot(encodeSnapshot(b, "map"), "snap").status().code(),
            StatusCode::kDataLoss);
}

TEST(Snapshot, EveryTruncationAndFlippedByteIsRefused) {
  const std::string bytes = encodeSnapshot(sampleMeta(), "map");
  for (std::size_t cut = 0; cut < bytes.size(); ++cut) {
    const Status s = decodeSnapshot(std::string_view(bytes).substr(0, cut), "snap").status();
    EXPECT_FALSE(s.isOk()) << "cut " << cut;
  }
  for (std::size_t at = 0; at < bytes.size(); ++at) {
    std::string bad = bytes;
    bad[at] ^= 0x10;
    const Status s = decodeSnapshot(bad, "snap").status();
    EXPECT_FALSE(s.isOk()) << "byte " << at;
    if (at >= 24) {
      EXPECT_EQ(s.code(), StatusCode::kDataLoss) << "byte " << at << ": " << s;
    }
  }
}

TEST(Snapshot, ForeignAndNewerFilesAreInvalidArgument) {
  EXPECT_EQ(decodeSnapshot("SEMMAPMP and more", "x").status().code(), StatusCode::kInvalidArgument);
  std::string newer = encodeSnapshot(sampleMeta(), "map");
  newer[8] = 2;
  const Status s = decodeSnapshot(newer, "x").status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("version 2"), std::string::npos) << s;
}

}  // namespace
}  // namespace semmap::persist
