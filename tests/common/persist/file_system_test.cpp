#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "semmap/core/file_system.h"
#include "semmap/persist/crc32c.h"
#include "semmap/persist/fault_file_system.h"
#include "testing/test_util.h"

namespace semmap::persist {
namespace {

using semmap::testing::TempDir;

std::string readAll(const std::string& path) {
  Result<std::string> r = posixFileSystem()->readFile(path);
  return r.isOk() ? *r : std::string("<missing>");
}

/// Opens `path` (truncated when `truncate`), appends `bytes` and syncs the
/// file (not its folder); the file stays open for more.
Result<std::unique_ptr<AppendFile>> appendSynced(FileSystem& fs, const std::string& path,
                                                 std::string_view bytes, bool truncate = false) {
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<AppendFile> f, fs.openAppend(path, truncate));
  SEMMAP_RETURN_IF_ERROR(f->append(bytes));
  SEMMAP_RETURN_IF_ERROR(f->sync());
  return f;
}

TEST(Crc32c, KnownVectors) {
  // The check value of CRC-32C (RFC 3720 appendix B.4 lists the same).
  EXPECT_EQ(crc32c("123456789"), 0xE3069283u);
  EXPECT_EQ(crc32c(""), 0u);
  EXPECT_EQ(crc32c(std::string(32, '\0')), 0x8A9136AAu);
  // Continuing a CRC equals one pass over the concatenation, across the
  // 8-byte fast path and the byte tail.
  const std::string text = "the quick brown fox jumps over the lazy dog, twice over";
  for (std::size_t cut = 0; cut <= text.size(); ++cut) {
    EXPECT_EQ(
        crc32c(std::string_view(text).substr(cut), crc32c(std::string_view(text).substr(0, cut))),
        crc32c(text));
  }
}

TEST(PosixFileSystem, AtomicWriteReplacesAndLeavesNoTemporary) {
  TempDir dir;
  auto fs = posixFileSystem();
  const std::string path = dir.file("a.bin");
  ASSERT_OK(writeFileAtomic(*fs, path, "first"));
  ASSERT_OK(writeFileAtomic(*fs, path, "second"));
  EXPECT_EQ(readAll(path), "second");
  EXPECT_FALSE(fs->exists(path + ".tmp"));
}

TEST(PosixFileSystem, AppendTruncateListRemove) {
  TempDir dir;
  auto fs = posixFileSystem();
  const std::string path = dir.file("j");
  {
    Result<std::unique_ptr<AppendFile>> f = fs->openAppend(path);
    ASSERT_TRUE(f.isOk()) << f.status();
    ASSERT_OK((*f)->append("hello "));
    ASSERT_OK((*f)->append("world"));
    ASSERT_OK((*f)->sync());
    EXPECT_EQ((*f)->size(), 11u);
  }
  {
    Result<std::unique_ptr<AppendFile>> f = fs->openAppend(path);
    ASSERT_TRUE(f.isOk());
    EXPECT_EQ((*f)->size(), 11u);  // opens at the end
  }
  ASSERT_OK(fs->truncate(path, 5));
  EXPECT_EQ(readAll(path), "hello");
  Result<std::vector<std::string>> names = fs->listDirectory(dir.path().string());
  ASSERT_TRUE(names.isOk());
  EXPECT_EQ(*names, std::vector<std::string>{"j"});
  ASSERT_OK(fs->removeFile(path));
  ASSERT_OK(fs->removeFile(path));  // missing is fine
  EXPECT_STATUS_CODE(fs->readFile(path).status(), StatusCode::kNotFound);
}

TEST(CheckWritableDirectory, NamesThePathAndTheReason) {
  TempDir dir;
  auto fs = posixFileSystem();
  const std::string missing = dir.file("no/such/folder");
  const Status s = checkWritableDirectory(*fs, missing, /*create=*/false);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find(missing), std::string::npos) << s;
  EXPECT_NE(s.message().find("does not exist"), std::string::npos) << s;

  EXPECT_OK(checkWritableDirectory(*fs, missing, /*create=*/true));
  EXPECT_TRUE(std::filesystem::is_directory(missing));
  EXPECT_TRUE(fs->listDirectory(missing)->empty());  // the probe is gone

  // A regular file in the way (unlike permissions, this fails for root too).
  const std::string file = dir.file("plain");
  std::ofstream(file) << "x";
  const Status not_dir = checkWritableDirectory(*fs, file, /*create=*/true);
  EXPECT_FALSE(not_dir.isOk());
  EXPECT_NE(not_dir.message().find(file), std::string::npos) << not_dir;
  const Status below_file = checkWritableDirectory(*fs, file + "/sub", /*create=*/true);
  EXPECT_FALSE(below_file.isOk());
  EXPECT_NE(below_file.message().find("Not a directory"), std::string::npos) << below_file;
}

TEST(FaultInjectingFileSystem, DiskFullWritesThePrefixThenFails) {
  TempDir dir;
  FaultInjectingFileSystem fs;
  const std::string path = dir.file("f");
  Result<std::unique_ptr<AppendFile>> f = fs.openAppend(path);
  ASSERT_TRUE(f.isOk());
  FaultPlan plan;
  plan.write_budget_bytes = 4;
  fs.setFaults(plan);
  const Status s = (*f)->append("abcdefgh");
  EXPECT_EQ(s.code(), StatusCode::kResourceExhausted);
  EXPECT_NE(s.message().find(path), std::string::npos) << s;
  EXPECT_NE(s.message().find("No space left on device"), std::string::npos) << s;
  EXPECT_EQ(readAll(path), "abcd");
  EXPECT_EQ((*fs.openAppend(path))->size(), 4u);
  EXPECT_EQ((*f)->append("x").code(), StatusCode::kResourceExhausted);
  fs.clearFaults();
  EXPECT_OK((*f)->append("x"));
}

TEST(FaultInjectingFileSystem, SyncAndOpenFailuresAreUnavailableWithErrnoText) {
  TempDir dir;
  FaultInjectingFileSystem fs;
  Result<std::unique_ptr<AppendFile>> f = fs.openAppend(dir.file("f"));
  ASSERT_TRUE(f.isOk());
  FaultPlan plan;
  plan.fail_sync = true;
  plan.fail_open = true;
  fs.setFaults(plan);
  const Status s = (*f)->sync();
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_NE(s.message().find("Input/output error"), std::string::npos) << s;
  EXPECT_EQ(fs.openAppend(dir.file("g")).status().code(), StatusCode::kUnavailable);
  EXPECT_FALSE(writeFileAtomic(fs, dir.file("h"), "x").isOk());
  EXPECT_FALSE(fs.exists(dir.file("h")));
  EXPECT_FALSE(fs.exists(dir.file("h.tmp")));
}

TEST(FaultInjectingFileSystem, FaultsCanTargetOnePath) {
  TempDir dir;
  FaultInjectingFileSystem fs;
  FaultPlan plan;
  plan.fail_open = true;
  plan.path_contains = "victim";
  fs.setFaults(plan);
  EXPECT_FALSE(fs.openAppend(dir.file("victim.bin")).isOk());
  EXPECT_TRUE(fs.openAppend(dir.file("bystander.bin")).isOk());
}

TEST(FaultInjectingFileSystem, PowerLossDropsBytesNotSynced) {
  TempDir dir;
  FaultInjectingFileSystem fs;
  const std::string path = dir.file("log");
  {
    Result<std::unique_ptr<AppendFile>> f = appendSynced(fs, path, "durable");
    ASSERT_OK(f.status());
    ASSERT_OK(fs.syncDirectory(dir.path().string()));
    ASSERT_OK((*f)->append("+lost"));
  }
  EXPECT_EQ(readAll(path), "durable+lost");  // a process crash keeps it
  ASSERT_OK(fs.simulatePowerLoss());
  EXPECT_EQ(readAll(path), "durable");
}

TEST(FaultInjectingFileSystem, PowerLossForgetsNamesWithoutAFolderSync) {
  TempDir dir;
  FaultInjectingFileSystem fs;
  const std::string path = dir.file("new");
  ASSERT_OK(appendSynced(fs, path, "synced data, unsynced name").status());
  ASSERT_OK(fs.simulatePowerLoss());
  EXPECT_FALSE(fs.exists(path));
}

TEST(FaultInjectingFileSystem, PowerLossAfterAtomicWriteKeepsOldOrNew) {
  TempDir dir;
  const std::string path = dir.file("snap");
  std::ofstream(path) << "old";  // existed before: durable
  {
    FaultInjectingFileSystem fs;
    // A rename without the folder sync: the old file comes back.
    ASSERT_OK(appendSynced(fs, path + ".tmp", "new", true).status());
    ASSERT_OK(fs.rename(path + ".tmp", path));
    EXPECT_EQ(readAll(path), "new");
    ASSERT_OK(fs.simulatePowerLoss());
    EXPECT_EQ(readAll(path), "old");
    // The full protocol survives.
    ASSERT_OK(writeFileAtomic(fs, path, "new"));
    ASSERT_OK(fs.simulatePowerLoss());
    EXPECT_EQ(readAll(path), "new");
    EXPECT_FALSE(fs.exists(path + ".tmp"));
  }
}

}  // namespace
}  // namespace semmap::persist
