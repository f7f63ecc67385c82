#include <cstring>
#include <fstream>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "semmap/persist/fault_file_system.h"
#include "semmap/persist/journal.h"
#include "testing/test_util.h"

namespace semmap::persist {
namespace {

using semmap::testing::TempDir;

// A journal of `n` records with payloads of varied length (0, 1, 2, ...
// bytes up to 37), sequences from `first`.
std::string syntheticJournal(int n, std::uint64_t first = 1) {
  std::string j = encodeJournalHeader();
  for (int i = 0; i < n; ++i) {
    std::string payload(static_cast<std::size_t>((i * 13) % 38), '\0');
    for (std::size_t k = 0; k < payload.size(); ++k)
      payload[k] = static_cast<char>('a' + (i + static_cast<int>(k)) % 26);
    j += encodeJournalRecord(first + static_cast<std::uint64_t>(i), 1, payload);
  }
  return j;
}

std::vector<std::size_t> recordEnds(const std::string& journal) {
  Result<JournalContents> c = parseJournal(journal, "j");
  std::vector<std::size_t> ends;
  std::size_t at = kJournalHeaderBytes;
  for (const JournalRecord& r : c->records) {
    at += kRecordHeaderBytes + r.payload.size();
    ends.push_back(at);
  }
  return ends;
}

TEST(FsyncPolicy, ParsesAndPrints) {
  for (FsyncPolicy p : {FsyncPolicy::kAlways, FsyncPolicy::kEverySecond, FsyncPolicy::kNever})
    EXPECT_EQ(parseFsyncPolicy(toString(p)), p);
  EXPECT_FALSE(parseFsyncPolicy("sometimes").has_value());
}

TEST(Journal, RoundTrip) {
  const std::string j = syntheticJournal(5, 41);
  Result<JournalContents> c = parseJournal(j, "j");
  ASSERT_TRUE(c.isOk()) << c.status();
  ASSERT_EQ(c->records.size(), 5u);
  EXPECT_EQ(c->records[0].sequence, 41u);
  EXPECT_EQ(c->records[4].sequence, 45u);
  EXPECT_EQ(c->records[1].payload.size(), 13u);
  EXPECT_EQ(c->valid_bytes, j.size());
  EXPECT_TRUE(c->tail.clean());
}

TEST(Journal, ForeignOrNewerFilesAreRefused) {
  EXPECT_EQ(parseJournal("SEMMAPMP........", "j").status().code(), StatusCode::kInvalidArgument);
  std::string newer = encodeJournalHeader();
  newer[8] = 9;
  const Status s = parseJournal(newer, "j").status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("version 9"), std::string::npos) << s;
}

// Cut at every byte offset: exactly the records wholly before the cut come
// back, the rest is reported dropped, never garbage.
TEST(Journal, TruncationAtEveryByteOffsetKeepsTheWholeRecordsBeforeIt) {
  const std::string j = syntheticJournal(4);
  const std::vector<std::size_t> ends = recordEnds(j);
  ASSERT_EQ(ends.size(), 4u);
  for (std::size_t cut = 0; cut <= j.size(); ++cut) {
    Result<JournalContents> c = parseJournal(std::string_view(j).substr(0, cut), "j");
    ASSERT_TRUE(c.isOk()) << "cut " << cut << ": " << c.status();
    std::size_t whole = 0;
    while (whole < ends.size() && ends[whole] <= cut) ++whole;
    ASSERT_EQ(c->records.size(), whole) << "cut " << cut;
    for (std::size_t i = 0; i < whole; ++i) EXPECT_EQ(c->records[i].sequence, i + 1);
    const std::size_t valid = whole == 0 ? std::min(cut, kJournalHeaderBytes) : ends[whole - 1];
    if (cut >= kJournalHeaderBytes) {
      EXPECT_EQ(c->valid_bytes, valid) << "cut " << cut;
      EXPECT_EQ(c->tail.dropped_bytes, cut - valid) << "cut " << cut;
      EXPECT_EQ(c->tail.clean(), cut == valid) << "cut " << cut;
      if (!c->tail.clean()) {
        EXPECT_EQ(c->tail.dropped_records, 1u) << "cut " << cut;
        EXPECT_NE(c->tail.reason.find("torn"), std::string::npos) << c->tail.reason;
      }
    } else {
      EXPECT_EQ(c->valid_bytes, 0u);
      EXPECT_EQ(c->tail.dropped_bytes, cut);
    }
  }
}

// Any single flipped bit in a record drops that record and those after it.
TEST(Journal, EveryFlippedByteIsCaught) {
  const std::string j = syntheticJournal(3);
  const std::vector<std::size_t> ends = recordEnds(j);
  for (std::size_t at = kJournalHeaderBytes; at < j.size(); ++at) {
    for (int bit : {0, 7}) {
      std::string bad = j;
      bad[at] = static_cast<char>(bad[at] ^ (1 << bit));
      Result<JournalContents> c = parseJournal(bad, "j");
      ASSERT_TRUE(c.isOk());
      std::size_t intact = 0;
      while (intact < ends.size() && ends[intact] <= at) ++intact;
      EXPECT_EQ(c->records.size(), intact) << "byte " << at << " bit " << bit;
      EXPECT_FALSE(c->tail.clean()) << "byte " << at;
    }
  }
}

TEST(Journal, DroppedTailCountsTheRecordsLost) {
  std::string j = syntheticJournal(6);
  const std::vector<std::size_t> ends = recordEnds(j);
  // Corrupt the payload of record 3 (index 2): records 3..6 are lost.
  j[ends[1] + kRecordHeaderBytes] ^= 0x55;
  Result<JournalContents> c = parseJournal(j, "j");
  ASSERT_TRUE(c.isOk());
  EXPECT_EQ(c->records.size(), 2u);
  EXPECT_EQ(c->tail.dropped_records, 4u);
  EXPECT_EQ(c->tail.dropped_bytes, j.size() - ends[1]);
  EXPECT_NE(c->tail.reason.find("CRC mismatch in record 3"), std::string::npos) << c->tail.reason;
}

TEST(Journal, BrokenSequenceChainEndsTheValidPrefix) {
  std::string j = encodeJournalHeader();
  j += encodeJournalRecord(7, 1, "a");
  j += encodeJournalRecord(8, 1, "b");
  j += encodeJournalRecord(10, 1, "c");  // 9 is missing
  Result<JournalContents> c = parseJournal(j, "j");
  ASSERT_TRUE(c.isOk());
  EXPECT_EQ(c->records.size(), 2u);
  EXPECT_NE(c->tail.reason.find("sequence 10 follows 8"), std::string::npos) << c->tail.reason;
}

TEST(JournalWriter, AppendsReopensAndTruncatesATornTail) {
  TempDir dir;
  auto fs = posixFileSystem();
  const std::string path = dir.file("j.smj");
  {
    auto w = JournalWriter::create(*fs, path, 1, FsyncPolicy::kNever);
    ASSERT_TRUE(w.isOk()) << w.status();
    EXPECT_EQ(*(*w)->append(1, "one"), 1u);
    EXPECT_EQ(*(*w)->append(1, "two"), 2u);
  }
  // A torn third record, as a crash mid-write leaves it.
  {
    auto f = fs->openAppend(path);
    ASSERT_OK((*f)->append(encodeJournalRecord(3, 1, "three").substr(0, 9)));
  }
  Result<std::string> bytes = fs->readFile(path);
  Result<JournalContents> c = parseJournal(*bytes, path);
  ASSERT_EQ(c->records.size(), 2u);
  ASSERT_EQ(c->tail.dropped_bytes, 9u);
  {
    auto w = JournalWriter::openExisting(*fs, path, c->valid_bytes, 3, FsyncPolicy::kNever);
    ASSERT_TRUE(w.isOk()) << w.status();
    EXPECT_EQ(*(*w)->append(1, "three"), 3u);
  }
  c = parseJournal(*fs->readFile(path), path);
  ASSERT_EQ(c->records.size(), 3u);
  EXPECT_TRUE(c->tail.clean());
  EXPECT_EQ(c->records[2].payload, "three");
}

TEST(JournalWriter, AlwaysSyncsEveryRecordNeverSyncsNone) {
  TempDir dir;
  for (FsyncPolicy policy : {FsyncPolicy::kAlways, FsyncPolicy::kNever}) {
    FaultInjectingFileSystem fs;
    auto w = JournalWriter::create(fs, dir.file(std::string(toString(policy))), 1, policy);
    ASSERT_TRUE(w.isOk());
    const std::uint64_t before = fs.syncCalls();
    for (int i = 0; i < 5; ++i) ASSERT_TRUE((*w)->append(1, "x").isOk());
    EXPECT_EQ(fs.syncCalls() - before, policy == FsyncPolicy::kAlways ? 5u : 0u)
        << toString(policy);
  }
}

TEST(JournalWriter, DiskFullFailsTheWriterForGood) {
  TempDir dir;
  FaultInjectingFileSystem fs;
  const std::string path = dir.file("j.smj");
  auto w = JournalWriter::create(fs, path, 1, FsyncPolicy::kAlways);
  ASSERT_TRUE(w.isOk());
  ASSERT_TRUE((*w)->append(1, "acknowledged").isOk());
  FaultPlan plan;
  plan.write_budget_bytes = 10;
  fs.setFaults(plan);
  const Status s = (*w)->append(1, "this one does not fit").status();
  EXPECT_EQ(s.code(), StatusCode::kResourceExhausted);
  EXPECT_NE(s.message().find(path), std::string::npos) << s;
  fs.clearFaults();
  // Space is back, but the tail is torn: the writer stays failed.
  EXPECT_EQ((*w)->append(1, "later").status(), s);
  EXPECT_EQ((*w)->failure(), s);
  Result<JournalContents> c = parseJournal(*fs.readFile(path), path);
  ASSERT_EQ(c->records.size(), 1u);
  EXPECT_EQ(c->records[0].payload, "acknowledged");
  EXPECT_EQ(c->tail.dropped_bytes, 10u);
}

TEST(JournalWriter, SyncFailureUnderAlwaysIsReported) {
  TempDir dir;
  FaultInjectingFileSystem fs;
  auto w = JournalWriter::create(fs, dir.file("j"), 1, FsyncPolicy::kAlways);
  ASSERT_TRUE(w.isOk());
  FaultPlan plan;
  plan.fail_sync = true;
  fs.setFaults(plan);
  EXPECT_EQ((*w)->append(1, "x").status().code(), StatusCode::kUnavailable);
  EXPECT_FALSE((*w)->failure().isOk());
}

// The power-loss promise of each policy, through the fault layer.
TEST(JournalWriter, PowerLossKeepsEverythingUnderAlwaysAndTheSyncedPrefixOtherwise) {
  TempDir dir;
  for (FsyncPolicy policy :
       {FsyncPolicy::kAlways, FsyncPolicy::kEverySecond, FsyncPolicy::kNever}) {
    FaultInjectingFileSystem fs;
    const std::string path = dir.file("j-" + std::string(toString(policy)));
    {
      auto w = JournalWriter::create(fs, path, 1, policy);
      ASSERT_TRUE(w.isOk());
      for (int i = 0; i < 3; ++i) ASSERT_TRUE((*w)->append(1, "early").isOk());
      ASSERT_OK((*w)->syncIfDirty());  // what the everysec thread does
      for (int i = 0; i < 4; ++i) ASSERT_TRUE((*w)->append(1, "late").isOk());
    }
    ASSERT_OK(fs.simulatePowerLoss());
    Result<JournalContents> c = parseJournal(*fs.readFile(path), path);
    ASSERT_TRUE(c.isOk());
    EXPECT_EQ(c->records.size(), policy == FsyncPolicy::kAlways ? 7u : 3u) << toString(policy);
    EXPECT_TRUE(c->tail.clean());
  }
}

TEST(JournalSyncer, SyncsDirtyJournalsWithinItsPeriod) {
  TempDir dir;
  FaultInjectingFileSystem fs;
  std::shared_ptr<JournalWriter> w =
      std::move(JournalWriter::create(fs, dir.file("j"), 1, FsyncPolicy::kEverySecond)).value();
  JournalSyncer syncer(std::chrono::milliseconds(20));
  syncer.add(w);
  const std::uint64_t before = fs.syncCalls();
  ASSERT_TRUE(w->append(1, "x").isOk());
  for (int i = 0; i < 500 && fs.syncCalls() == before; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_GT(fs.syncCalls(), before);
  // Clean journals are not synced again.
  const std::uint64_t after = fs.syncCalls();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(fs.syncCalls(), after);
}

}  // namespace
}  // namespace semmap::persist

namespace semmap::persist {
namespace {

std::string sourceFile(const char* relative) {
  // append, not operator+: GCC 12's false -Warray-bounds under PCH.
  std::string path = SEMMAP_SOURCE_DIR;
  path.append("/").append(relative);
  return path;
}

// testdata/journal_v1.smj: a version-1 journal (16-byte header, no
// generation) of two frame records, sequences 1 and 2, client frame
// sequences 7 and 8, each carrying testdata/update_v1.bin; written byte for
// byte to the version-1 layout documented in journal.h (a Python script
// with its own CRC-32C, so this build's encoder did not make it).
TEST(Journal, VersionOneStillLoadsAndTakesAppends) {
  const std::string bytes =
      testing::readFileText(sourceFile("tests/common/persist/testdata/journal_v1.smj"));
  ASSERT_GT(bytes.size(), kJournalHeaderBytesV1);
  Result<JournalContents> c = parseJournal(bytes, "journal_v1.smj");
  ASSERT_TRUE(c.isOk()) << c.status();
  EXPECT_EQ(c->version, 1u);
  EXPECT_EQ(c->generation, 0u);
  EXPECT_TRUE(c->tail.clean()) << c->tail.reason;
  ASSERT_EQ(c->records.size(), 2u);
  EXPECT_EQ(c->records[0].sequence, 1u);
  EXPECT_EQ(c->records[1].sequence, 2u);
  EXPECT_EQ(c->records[0].type, 1u);
  const std::string update =
      testing::readFileText(sourceFile("tests/common/persist/testdata/update_v1.bin"));
  // The payload is the frame record: u64 frame sequence, then the update.
  ASSERT_EQ(c->records[1].payload.size(), 8 + update.size());
  std::uint64_t frame_sequence = 0;
  std::memcpy(&frame_sequence, c->records[1].payload.data(), 8);
  EXPECT_EQ(frame_sequence, 8u);
  EXPECT_EQ(c->records[1].payload.substr(8), update);
  Result<std::uint64_t> generation =
      readJournalGeneration(sourceFile("tests/common/persist/testdata/journal_v1.smj"));
  ASSERT_TRUE(generation.isOk()) << generation.status();
  EXPECT_EQ(*generation, 0u);

  // A restored version-1 journal is appended to as it is.
  TempDir dir;
  const std::string path = dir.file("journal.smj");
  std::ofstream(path, std::ios::binary) << bytes;
  auto fs = posixFileSystem();
  auto writer = JournalWriter::openExisting(*fs, path, c->valid_bytes, 3, FsyncPolicy::kNever);
  ASSERT_TRUE(writer.isOk()) << writer.status();
  ASSERT_TRUE((*writer)->append(1, "third").isOk());
  writer->reset();
  Result<JournalContents> again = parseJournal(testing::readFileText(path), "appended");
  ASSERT_TRUE(again.isOk()) << again.status();
  EXPECT_EQ(again->version, 1u);
  ASSERT_EQ(again->records.size(), 3u);
  EXPECT_EQ(again->records[2].payload, "third");
}

TEST(Journal, TheHeaderCarriesTheWritersGeneration) {
  TempDir dir;
  const std::string path = dir.file("journal.smj");
  auto fs = posixFileSystem();
  auto writer = JournalWriter::create(*fs, path, 1, FsyncPolicy::kNever, 1234567890123ull);
  ASSERT_TRUE(writer.isOk()) << writer.status();
  ASSERT_TRUE((*writer)->append(1, "x").isOk());
  Result<std::uint64_t> generation = readJournalGeneration(path);
  ASSERT_TRUE(generation.isOk()) << generation.status();
  EXPECT_EQ(*generation, 1234567890123ull);
  Result<JournalContents> c = parseJournal(testing::readFileText(path), "j");
  ASSERT_TRUE(c.isOk());
  EXPECT_EQ(c->version, kJournalFormatVersion);
  EXPECT_EQ(c->generation, 1234567890123ull);
  EXPECT_EQ(c->records.size(), 1u);
  EXPECT_EQ(readJournalGeneration(dir.file("missing")).status().code(), StatusCode::kNotFound);
  std::ofstream(dir.file("foreign")) << "not a journal at all, but long enough";
  EXPECT_EQ(readJournalGeneration(dir.file("foreign")).status().code(), StatusCode::kDataLoss);
}

}  // namespace
}  // namespace semmap::persist
