#include <fstream>

#include <gtest/gtest.h>

#include "semmap/persist/fault_file_system.h"
#include "semmap/persist/restore_policy.h"
#include "semmap/persist/session_store.h"
#include "testing/test_util.h"

namespace semmap::persist {
namespace {

using semmap::testing::TempDir;

SessionMetadata meta(const std::string& id) {
  SessionMetadata m;
  m.session_id = id;
  m.model = "kitchen";
  return m;
}

std::unique_ptr<SessionStore> openStore(
    std::shared_ptr<FileSystem> fs, const std::string& dir,
    FsyncPolicy policy = FsyncPolicy::kAlways,
    std::chrono::milliseconds period = std::chrono::milliseconds(20)) {
  SessionStore::Options o;
  o.data_dir = dir;
  o.fsync_policy = policy;
  o.sync_period = period;
  Result<std::unique_ptr<SessionStore>> s = SessionStore::open(std::move(fs), o);
  EXPECT_TRUE(s.isOk()) << s.status();
  return s.isOk() ? std::move(s).value() : nullptr;
}

/// Session s1 created with map "MAP0" and frames 1 and 2 ("u1", "u2")
/// journaled; the log stays open.
Result<std::shared_ptr<SessionLog>> s1WithTwoFrames(SessionStore& store) {
  SEMMAP_ASSIGN_OR_RETURN(std::shared_ptr<SessionLog> log, store.create(meta("s1"), "MAP0"));
  SEMMAP_RETURN_IF_ERROR(log->appendFrame(1, "u1").status());
  SEMMAP_RETURN_IF_ERROR(log->appendFrame(2, "u2").status());
  return log;
}

std::vector<std::string> updates(const SessionStore::Loaded& l) {
  std::vector<std::string> out;
  for (const JournalRecord& r : l.records) {
    Result<FrameRecord> f = decodeFrameRecord(r.payload);
    out.push_back(f.isOk() ? std::string(f->update_bytes) : "<bad>");
  }
  return out;
}

TEST(SessionStore, OpenCreatesTheFolderAndRefusesAFile) {
  TempDir dir;
  auto store = openStore(posixFileSystem(), dir.file("data/nested"));
  ASSERT_NE(store, nullptr);
  EXPECT_TRUE(std::filesystem::is_directory(dir.file("data/nested/sessions")));
  std::ofstream(dir.file("file")) << "x";
  SessionStore::Options o;
  o.data_dir = dir.file("file");
  const Status s = SessionStore::open(posixFileSystem(), o).status();
  EXPECT_FALSE(s.isOk());
  EXPECT_NE(s.message().find(dir.file("file")), std::string::npos) << s;
}

TEST(SessionStore, CreateAppendLoad) {
  TempDir dir;
  auto store = openStore(posixFileSystem(), dir.path().string());
  {
    auto log = store->create(meta("s1"), "MAP0");
    ASSERT_TRUE(log.isOk()) << log.status();
    EXPECT_EQ(*(*log)->appendFrame(10, "u1"), 1u);
    EXPECT_EQ(*(*log)->appendFrame(11, "u2"), 2u);
    EXPECT_EQ((*log)->recordsSinceSnapshot(), 2u);
  }
  EXPECT_EQ(store->create(meta("s1"), "MAP0").status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(*store->list(), std::vector<std::string>{"s1"});
  Result<SessionStore::Loaded> l = store->load("s1");
  ASSERT_TRUE(l.isOk()) << l.status();
  EXPECT_EQ(l->map_bytes, "MAP0");
  EXPECT_EQ(l->meta.model, "kitchen");
  EXPECT_EQ(updates(*l), (std::vector<std::string>{"u1", "u2"}));
  EXPECT_EQ(decodeFrameRecord(l->records[1].payload)->frame_sequence, 11u);
  EXPECT_TRUE(l->tail.clean());
  // The reopened log continues the sequence.
  EXPECT_EQ(*l->log->appendFrame(12, "u3"), 3u);
  EXPECT_EQ(updates(*store->load("s1")), (std::vector<std::string>{"u1", "u2", "u3"}));
}

TEST(SessionStore, SnapshotTruncatesTheJournalAndKeepsTheSequence) {
  TempDir dir;
  auto store = openStore(posixFileSystem(), dir.path().string());
  auto opened = s1WithTwoFrames(*store);
  ASSERT_OK(opened.status());
  auto log = std::move(opened).value();
  SessionMetadata m = meta("s1");
  m.frames_fused = 2;
  ASSERT_OK(log->snapshot(m, "MAP2"));
  EXPECT_EQ(log->journalBytes(), 0u);
  EXPECT_EQ(log->recordsSinceSnapshot(), 0u);
  EXPECT_EQ(*log->appendFrame(3, "u3"), 3u);
  Result<SessionStore::Loaded> l = store->load("s1");
  ASSERT_TRUE(l.isOk());
  EXPECT_EQ(l->map_bytes, "MAP2");
  EXPECT_EQ(l->meta.frames_fused, 2u);
  EXPECT_EQ(l->meta.journal_sequence, 2u);
  EXPECT_EQ(updates(*l), std::vector<std::string>{"u3"});
  EXPECT_EQ(l->records[0].sequence, 3u);
}

// A crash after the new snapshot's rename but before the new journal:
// the old journal's records are already in the snapshot and are skipped.
TEST(SessionStore, StaleJournalBesideANewerSnapshotIsSkipped) {
  TempDir dir;
  auto fs = posixFileSystem();
  auto store = openStore(fs, dir.path().string());
  auto opened = s1WithTwoFrames(*store);
  ASSERT_OK(opened.status());
  auto log = std::move(opened).value();
  const std::string folder = store->sessionFolder("s1");
  const std::string old_journal = *fs->readFile(folder + "/journal.smj");
  ASSERT_OK(log->snapshot(meta("s1"), "MAP2"));
  log.reset();
  ASSERT_OK(writeFileAtomic(*fs, folder + "/journal.smj", old_journal));
  Result<SessionStore::Loaded> l = store->load("s1");
  ASSERT_TRUE(l.isOk());
  EXPECT_EQ(l->map_bytes, "MAP2");
  EXPECT_TRUE(l->records.empty());
  EXPECT_TRUE(l->tail.clean());
  EXPECT_EQ(*l->log->appendFrame(3, "u3"), 3u);
  Result<SessionStore::Loaded> again = store->load("s1");
  EXPECT_EQ(updates(*again), std::vector<std::string>{"u3"});
}

TEST(SessionStore, TornTailIsDroppedAndAppendsContinueAfterTheValidPrefix) {
  TempDir dir;
  auto fs = posixFileSystem();
  auto store = openStore(fs, dir.path().string());
  ASSERT_OK(s1WithTwoFrames(*store).status());
  const std::string journal = store->sessionFolder("s1") + "/journal.smj";
  const std::uint64_t size = fs->readFile(journal)->size();
  ASSERT_OK(fs->truncate(journal, size - 3));
  Result<SessionStore::Loaded> l = store->load("s1");
  ASSERT_TRUE(l.isOk());
  EXPECT_EQ(updates(*l), std::vector<std::string>{"u1"});
  EXPECT_EQ(l->tail.dropped_records, 1u);
  EXPECT_GT(l->tail.dropped_bytes, 0u);
  EXPECT_EQ(*l->log->appendFrame(2, "u2-again"), 2u);
  Result<SessionStore::Loaded> again = store->load("s1");
  EXPECT_EQ(updates(*again), (std::vector<std::string>{"u1", "u2-again"}));
  EXPECT_TRUE(again->tail.clean());
}

TEST(SessionStore, CorruptSnapshotIsDataLossAndLeavesTheFiles) {
  TempDir dir;
  auto fs = posixFileSystem();
  auto store = openStore(fs, dir.path().string());
  ASSERT_TRUE(store->create(meta("s1"), "MAP0").isOk());
  const std::string snap = store->sessionFolder("s1") + "/snapshot.smsnap";
  std::string bytes = *fs->readFile(snap);
  bytes[bytes.size() / 2] ^= 1;
  ASSERT_OK(writeFileAtomic(*fs, snap, bytes));
  EXPECT_EQ(store->load("s1").status().code(), StatusCode::kDataLoss);
  EXPECT_TRUE(fs->exists(snap));
}

TEST(SessionStore, RemoveDeletesTheFiles) {
  TempDir dir;
  auto store = openStore(posixFileSystem(), dir.path().string());
  ASSERT_TRUE(store->create(meta("a"), "M").isOk());
  ASSERT_TRUE(store->create(meta("b"), "M").isOk());
  ASSERT_OK(store->remove("a"));
  EXPECT_EQ(*store->list(), std::vector<std::string>{"b"});
  EXPECT_EQ(store->load("a").status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(store->snapshotTimeUnixS("b").isOk());
}

TEST(SessionStore, DiskFullMakesTheLogFailedUntilASnapshotSucceeds) {
  TempDir dir;
  auto fs = std::make_shared<FaultInjectingFileSystem>();
  auto store = openStore(fs, dir.path().string());
  auto log = std::move(store->create(meta("s1"), "MAP0")).value();
  auto other = std::move(store->create(meta("s2"), "MAP0")).value();
  ASSERT_TRUE(log->appendFrame(1, "u1").isOk());
  FaultPlan plan;
  plan.write_budget_bytes = 0;
  plan.path_contains = "/s1/";
  fs->setFaults(plan);
  const Status full = log->appendFrame(2, "u2").status();
  EXPECT_EQ(full.code(), StatusCode::kResourceExhausted) << full;
  EXPECT_EQ(log->failure(), full);
  EXPECT_EQ(log->appendFrame(3, "u3").status(), full);
  EXPECT_TRUE(other->appendFrame(1, "other").isOk());  // other sessions carry on
  // A snapshot while the disk is still full fails and loses nothing.
  EXPECT_FALSE(log->snapshot(meta("s1"), "MAP1").isOk());
  EXPECT_EQ(updates(*store->load("s1")), std::vector<std::string>{"u1"});
  fs->clearFaults();
  ASSERT_OK(log->snapshot(meta("s1"), "MAP1"));
  EXPECT_OK(log->failure());
  EXPECT_TRUE(log->appendFrame(2, "u2").isOk());
}

// The power-loss promise per policy at the store level: kAlways keeps every
// appended record; kEverySecond keeps what the syncer reached; both always
// keep a consistent prefix and the snapshots.
TEST(SessionStore, PowerLoss) {
  for (FsyncPolicy policy :
       {FsyncPolicy::kAlways, FsyncPolicy::kEverySecond, FsyncPolicy::kNever}) {
    TempDir dir;
    auto fs = std::make_shared<FaultInjectingFileSystem>();
    {
      // A syncer period far beyond the test, so only syncAll() below syncs.
      auto store = openStore(fs, dir.path().string(), policy, std::chrono::hours(1));
      auto log = std::move(store->create(meta("s1"), "MAP0")).value();
      for (int i = 1; i <= 5; ++i) {
        std::string update = "u";
        update += std::to_string(i);
        ASSERT_TRUE(log->appendFrame(static_cast<std::uint64_t>(i), update).isOk());
      }
      if (policy == FsyncPolicy::kEverySecond) {
        store->syncAll();  // the syncer's tick
        ASSERT_TRUE(log->appendFrame(6, "u6").isOk());
      }
      log.reset();
      // The power goes before anything else is synced (the store's last
      // sync finds no live journal).
      ASSERT_OK(fs->simulatePowerLoss());
    }
    auto store = openStore(fs, dir.path().string(), policy);
    Result<SessionStore::Loaded> l = store->load("s1");
    ASSERT_TRUE(l.isOk()) << toString(policy) << ": " << l.status();
    EXPECT_TRUE(l->tail.clean()) << toString(policy);
    const std::size_t expected = policy == FsyncPolicy::kNever ? 0u : 5u;
    EXPECT_EQ(l->records.size(), expected) << toString(policy);
    EXPECT_EQ(l->map_bytes, "MAP0");
  }
}

TEST(RestorePolicy, RestoreAllRestoresEverything) {
  auto policy = restoreAllPolicy();
  EXPECT_TRUE(policy->shouldRestore("anything"));
  EXPECT_EQ(policy->name(), "all");
}

}  // namespace
}  // namespace semmap::persist

namespace semmap::persist {
namespace {

// Two replicas share the folder: the one that takes the session over with
// a newer generation fences the previous writer, whose appends and
// snapshots are refused from then on (and which cannot load the session
// back with its old generation).
TEST(SessionStore, ANewerGenerationFencesTheOldWriter) {
  TempDir dir;
  auto first = openStore(posixFileSystem(), dir.path().string());
  auto second = openStore(posixFileSystem(), dir.path().string());
  ASSERT_NE(first, nullptr);
  ASSERT_NE(second, nullptr);
  auto old_log = first->create(meta("s1"), "MAP0", 5);
  ASSERT_TRUE(old_log.isOk()) << old_log.status();
  EXPECT_EQ((*old_log)->generation(), 5u);
  ASSERT_TRUE((*old_log)->appendFrame(1, "u1").isOk());

  auto taken = second->load("s1", 9);
  ASSERT_TRUE(taken.isOk()) << taken.status();
  EXPECT_EQ(updates(*taken), std::vector<std::string>{"u1"})
      << "the takeover replays what was there";
  EXPECT_EQ(taken->log->generation(), 9u);
  Result<std::uint64_t> on_disk = readJournalGeneration(taken->log->folder() + "/journal.smj");
  ASSERT_TRUE(on_disk.isOk());
  EXPECT_EQ(*on_disk, 9u);

  const Result<std::uint64_t> stale = (*old_log)->appendFrame(2, "stale");
  EXPECT_EQ(stale.status().code(), StatusCode::kUnavailable) << stale.status();
  EXPECT_NE(stale.status().message().find("generation 9"), std::string::npos);
  EXPECT_EQ((*old_log)->snapshot(meta("s1"), "STALE").code(), StatusCode::kUnavailable);
  EXPECT_TRUE((*old_log)->failure().isOk()) << "fencing is not a disk failure";
  EXPECT_EQ(first->load("s1", 5).status().code(), StatusCode::kUnavailable);

  // The new owner goes on; a restart of it (same generation) sees all of it.
  ASSERT_TRUE(taken->log->appendFrame(2, "u2").isOk());
  taken->log.reset();
  auto again = second->load("s1", 9);
  ASSERT_TRUE(again.isOk()) << again.status();
  EXPECT_EQ(updates(*again), (std::vector<std::string>{"u1", "u2"}));
}

}  // namespace
}  // namespace semmap::persist
