#include "semmap/core/file_system.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace semmap {
namespace {

namespace fs = std::filesystem;

/// Closes a descriptor on scope exit.
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_;
};

class PosixAppendFile final : public AppendFile {
 public:
  PosixAppendFile(int fd, std::string path, std::uint64_t size)
      : fd_(fd), path_(std::move(path)), size_(size) {}
  ~PosixAppendFile() override { ::close(fd_); }

  Status append(std::string_view bytes) override {
    const char* p = bytes.data();
    std::size_t left = bytes.size();
    while (left > 0) {
      const ssize_t n = ::write(fd_, p, left);
      if (n < 0) {
        if (errno == EINTR) continue;
        return ioError("write to", path_, errno);
      }
      p += n;
      left -= static_cast<std::size_t>(n);
      size_ += static_cast<std::uint64_t>(n);
    }
    return okStatus();
  }

  Status sync() override {
    if (::fdatasync(fd_) != 0) return ioError("fdatasync of", path_, errno);
    return okStatus();
  }

  std::uint64_t size() const override { return size_; }
  const std::string& path() const override { return path_; }

 private:
  int fd_;
  std::string path_;
  std::uint64_t size_;
};

class PosixFileSystem final : public FileSystem {
 public:
  Result<std::string> readFile(const std::string& path) override {
    Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
    if (fd.get() < 0) {
      if (errno == ENOENT) return notFoundError(path + " does not exist");
      return ioError("open", path, errno);
    }
    struct stat st {};
    if (::fstat(fd.get(), &st) != 0) return ioError("stat", path, errno);
    std::string out;
    out.resize(static_cast<std::size_t>(st.st_size));
    std::size_t done = 0;
    for (;;) {
      if (done == out.size()) out.resize(out.size() + 65536);  // grew since fstat
      const ssize_t n = ::read(fd.get(), out.data() + done, out.size() - done);
      if (n < 0) {
        if (errno == EINTR) continue;
        return ioError("read", path, errno);
      }
      if (n == 0) break;
      done += static_cast<std::size_t>(n);
    }
    out.resize(done);
    return out;
  }

  Result<std::unique_ptr<AppendFile>> openAppend(const std::string& path, bool truncate) override {
    const int flags = O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | (truncate ? O_TRUNC : 0);
    Fd fd(::open(path.c_str(), flags, 0644));
    if (fd.get() < 0) return ioError("open for writing", path, errno);
    struct stat st {};
    if (::fstat(fd.get(), &st) != 0) return ioError("stat", path, errno);
    return std::unique_ptr<AppendFile>(
        new PosixAppendFile(fd.release(), path, static_cast<std::uint64_t>(st.st_size)));
  }

  Status truncate(const std::string& path, std::uint64_t size) override {
    Fd fd(::open(path.c_str(), O_WRONLY | O_CLOEXEC));
    if (fd.get() < 0) return ioError("open for truncation", path, errno);
    if (::ftruncate(fd.get(), static_cast<off_t>(size)) != 0)
      return ioError("truncate", path, errno);
    if (::fdatasync(fd.get()) != 0) return ioError("fdatasync of", path, errno);
    return okStatus();
  }

  Status rename(const std::string& from, const std::string& to) override {
    if (::rename(from.c_str(), to.c_str()) != 0)
      return ioError("rename " + from + " to", to, errno);
    return okStatus();
  }

  Status removeFile(const std::string& path) override {
    if (::unlink(path.c_str()) != 0 && errno != ENOENT) return ioError("remove", path, errno);
    return okStatus();
  }

  Status syncDirectory(const std::string& path) override {
    Fd fd(::open(path.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
    if (fd.get() < 0) return ioError("open folder", path, errno);
    if (::fsync(fd.get()) != 0) return ioError("fsync of folder", path, errno);
    return okStatus();
  }

  Status createDirectories(const std::string& path) override {
    std::error_code ec;
    fs::path p(path);
    // Create the missing folders from the outermost, syncing each into its
    // parent, so the chain survives a power loss.
    std::vector<fs::path> missing;
    for (fs::path q = p; !q.empty() && !fs::exists(q, ec); q = q.parent_path()) {
      missing.push_back(q);
      if (q == q.parent_path()) break;
    }
    for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
      if (::mkdir(it->c_str(), 0755) != 0 && errno != EEXIST)
        return ioError("create folder", it->string(), errno);
      const fs::path parent = it->has_parent_path() ? it->parent_path() : fs::path(".");
      SEMMAP_RETURN_IF_ERROR(syncDirectory(parent.string()));
    }
    if (!fs::is_directory(p, ec)) return ioError("use as a folder", path, ENOTDIR);
    return okStatus();
  }

  Status removeAll(const std::string& path) override {
    std::error_code ec;
    fs::remove_all(path, ec);
    if (ec) return ioError("remove", path, ec.value());
    return okStatus();
  }

  Result<std::vector<std::string>> listDirectory(const std::string& path) override {
    std::error_code ec;
    if (!fs::exists(path, ec)) return notFoundError("folder " + path + " does not exist");
    std::vector<std::string> names;
    for (fs::directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec))
      names.push_back(it->path().filename().string());
    if (ec) return ioError("list folder", path, ec.value());
    std::sort(names.begin(), names.end());
    return names;
  }

  bool exists(const std::string& path) override {
    std::error_code ec;
    return fs::exists(path, ec);
  }
};

}  // namespace

Status ioError(std::string_view what, const std::string& path, int err) {
  std::string message = std::string(what) + " " + path + ": " + std::strerror(err);
  if (err == ENOSPC || err == EDQUOT) return resourceExhaustedError(std::move(message));
  return unavailableError(std::move(message));
}

std::shared_ptr<FileSystem> posixFileSystem() {
  static const std::shared_ptr<FileSystem> instance = std::make_shared<PosixFileSystem>();
  return instance;
}

std::string parentDirectory(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

Status writeFileAtomic(FileSystem& fs, const std::string& path, std::string_view bytes) {
  const std::string tmp = path + ".tmp";
  Status status = [&]() -> Status {
    SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<AppendFile> file, fs.openAppend(tmp, true));
    SEMMAP_RETURN_IF_ERROR(file->append(bytes));
    SEMMAP_RETURN_IF_ERROR(file->sync());
    file.reset();
    SEMMAP_RETURN_IF_ERROR(fs.rename(tmp, path));
    return fs.syncDirectory(parentDirectory(path));
  }();
  if (!status.isOk()) (void)fs.removeFile(tmp);
  return status;
}

Status checkWritableDirectory(FileSystem& fs, const std::string& dir, bool create) {
  if (dir.empty()) return invalidArgumentError("the folder path is empty");
  std::error_code ec;
  if (!std::filesystem::exists(dir, ec)) {
    if (!create) return notFoundError("folder " + dir + " does not exist");
    SEMMAP_RETURN_IF_ERROR(fs.createDirectories(dir));
  }
  if (!std::filesystem::is_directory(dir, ec))
    return failedPreconditionError(dir + " is not a folder");
  const std::string probe = (std::filesystem::path(dir) / ".semmap-write-probe").string();
  Status status = [&]() -> Status {
    SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<AppendFile> file, fs.openAppend(probe, true));
    SEMMAP_RETURN_IF_ERROR(file->append("probe"));
    return file->sync();
  }();
  (void)fs.removeFile(probe);
  if (!status.isOk())
    return Status(status.code(), "folder " + dir + " is not writable: " + status.message());
  return okStatus();
}

}  // namespace semmap
