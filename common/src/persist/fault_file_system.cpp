#include "semmap/persist/fault_file_system.h"

#include <set>

namespace semmap::persist {

class FaultInjectingFileSystem::File final : public AppendFile {
 public:
  File(FaultInjectingFileSystem& owner, std::unique_ptr<AppendFile> base, int inode)
      : owner_(owner), base_(std::move(base)), inode_(inode) {}

  Status append(std::string_view bytes) override {
    std::uint64_t allowed = bytes.size();
    const Status fault = owner_.onAppend(base_->path(), bytes.size(), &allowed);
    if (allowed > 0) SEMMAP_RETURN_IF_ERROR(base_->append(bytes.substr(0, allowed)));
    return fault;
  }
  Status sync() override { return owner_.onSync(base_->path(), inode_); }
  std::uint64_t size() const override { return base_->size(); }
  const std::string& path() const override { return base_->path(); }

 private:
  FaultInjectingFileSystem& owner_;
  std::unique_ptr<AppendFile> base_;
  int inode_;
};

FaultInjectingFileSystem::FaultInjectingFileSystem(std::shared_ptr<FileSystem> base)
    : base_(std::move(base)) {}

void FaultInjectingFileSystem::setFaults(const FaultPlan& plan) {
  std::lock_guard<std::mutex> lock(mutex_);
  plan_ = plan;
  has_plan_ = true;
}

void FaultInjectingFileSystem::clearFaults() {
  std::lock_guard<std::mutex> lock(mutex_);
  plan_ = {};
  has_plan_ = false;
}

std::uint64_t FaultInjectingFileSystem::syncCalls() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return sync_calls_;
}

std::uint64_t FaultInjectingFileSystem::appendedBytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return appended_bytes_;
}

bool FaultInjectingFileSystem::applies(const std::string& path) const {
  return has_plan_ &&
         (plan_.path_contains.empty() || path.find(plan_.path_contains) != std::string::npos);
}

int FaultInjectingFileSystem::inodeOfLocked(const std::string& path) {
  const auto it = live_.find(path);
  if (it != live_.end()) return it->second;
  const int inode = next_inode_++;
  Result<std::string> content = base_->readFile(path);
  inodes_[inode].synced = content.isOk() ? std::move(content).value() : std::string();
  live_[path] = inode;
  if (content.isOk()) durable_[path] = inode;  // it was there before we looked
  return inode;
}

Status FaultInjectingFileSystem::onAppend(const std::string& path, std::uint64_t bytes,
                                          std::uint64_t* allowed) {
  std::lock_guard<std::mutex> lock(mutex_);
  *allowed = bytes;
  Status fault;
  if (applies(path) && plan_.write_budget_bytes) {
    if (bytes > *plan_.write_budget_bytes) {
      *allowed = *plan_.write_budget_bytes;
      fault = ioError("write to", path, plan_.write_errno);
    }
    *plan_.write_budget_bytes -= *allowed;
  }
  appended_bytes_ += *allowed;
  return fault;
}

Status FaultInjectingFileSystem::onSync(const std::string& path, int inode) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++sync_calls_;
  if (applies(path) && plan_.fail_sync) return ioError("fdatasync of", path, plan_.sync_errno);
  // What is in the real file now is what a successful fdatasync made durable.
  Result<std::string> content = base_->readFile(path);
  if (!content.isOk()) return content.status();
  inodes_[inode].synced = std::move(content).value();
  return okStatus();
}

Result<std::string> FaultInjectingFileSystem::readFile(const std::string& path) {
  return base_->readFile(path);
}

Result<std::unique_ptr<AppendFile>> FaultInjectingFileSystem::openAppend(const std::string& path,
                                                                         bool truncate) {
  int inode = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (applies(path) && plan_.fail_open)
      return ioError("open for writing", path, plan_.open_errno);
    inode = inodeOfLocked(path);
  }
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<AppendFile> base, base_->openAppend(path, truncate));
  return std::unique_ptr<AppendFile>(new File(*this, std::move(base), inode));
}

Status FaultInjectingFileSystem::truncate(const std::string& path, std::uint64_t size) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (applies(path) && plan_.fail_sync) return ioError("fdatasync of", path, plan_.sync_errno);
  const int inode = inodeOfLocked(path);
  SEMMAP_RETURN_IF_ERROR(base_->truncate(path, size));
  ++sync_calls_;
  Result<std::string> content = base_->readFile(path);
  if (!content.isOk()) return content.status();
  inodes_[inode].synced = std::move(content).value();
  return okStatus();
}

Status FaultInjectingFileSystem::rename(const std::string& from, const std::string& to) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (applies(from) && plan_.fail_rename)
    return ioError("rename " + from + " to", to, plan_.rename_errno);
  const int inode = inodeOfLocked(from);
  (void)inodeOfLocked(to);  // so the old target is remembered as durable
  SEMMAP_RETURN_IF_ERROR(base_->rename(from, to));
  live_.erase(from);
  live_[to] = inode;
  return okStatus();
}

Status FaultInjectingFileSystem::removeFile(const std::string& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  (void)inodeOfLocked(path);
  SEMMAP_RETURN_IF_ERROR(base_->removeFile(path));
  live_.erase(path);
  return okStatus();
}

Status FaultInjectingFileSystem::syncDirectory(const std::string& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (applies(path) && plan_.fail_sync) return ioError("fsync of folder", path, plan_.sync_errno);
  SEMMAP_RETURN_IF_ERROR(base_->syncDirectory(path));
  ++sync_calls_;
  for (auto it = durable_.begin(); it != durable_.end();) {
    if (parentDirectory(it->first) == path && live_.count(it->first) == 0)
      it = durable_.erase(it);
    else
      ++it;
  }
  for (const auto& [name, inode] : live_) {
    if (parentDirectory(name) == path) durable_[name] = inode;
  }
  return okStatus();
}

Status FaultInjectingFileSystem::createDirectories(const std::string& path) {
  return base_->createDirectories(path);
}

Status FaultInjectingFileSystem::removeAll(const std::string& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  SEMMAP_RETURN_IF_ERROR(base_->removeAll(path));
  // Taken as durable at once (see the class comment on folders).
  const std::string prefix = path + "/";
  for (auto* names : {&live_, &durable_}) {
    for (auto it = names->begin(); it != names->end();) {
      if (it->first == path || it->first.rfind(prefix, 0) == 0)
        it = names->erase(it);
      else
        ++it;
    }
  }
  return okStatus();
}

Result<std::vector<std::string>> FaultInjectingFileSystem::listDirectory(const std::string& path) {
  return base_->listDirectory(path);
}

bool FaultInjectingFileSystem::exists(const std::string& path) {
  return base_->exists(path);
}

Status FaultInjectingFileSystem::simulatePowerLoss() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::set<std::string> names;
  for (const auto& [name, inode] : live_) names.insert(name);
  for (const auto& [name, inode] : durable_) names.insert(name);
  for (const std::string& name : names) {
    const auto it = durable_.find(name);
    if (it == durable_.end()) {
      SEMMAP_RETURN_IF_ERROR(base_->removeFile(name));
      continue;
    }
    SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<AppendFile> file, base_->openAppend(name, true));
    SEMMAP_RETURN_IF_ERROR(file->append(inodes_[it->second].synced));
  }
  live_ = durable_;
  return okStatus();
}

}  // namespace semmap::persist
