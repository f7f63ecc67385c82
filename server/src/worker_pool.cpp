#include "semmap/server/worker_pool.h"

#include <algorithm>
#include <exception>

#include <spdlog/spdlog.h>

#include "semmap/core/check.h"

namespace semmap::server {

WorkerPool::WorkerPool(int threads) : num_threads_(threads) {
  SEMMAP_CHECK(threads >= 1) << "WorkerPool needs at least one thread, got " << threads;
  workers_.reserve(static_cast<std::size_t>(threads));
  for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { workerLoop(); });
}

WorkerPool::~WorkerPool() {
  shutdown();
}

std::shared_ptr<WorkerPool::Lane> WorkerPool::createLane(std::string name, int max_concurrency) {
  SEMMAP_CHECK(max_concurrency >= 1) << "lane concurrency must be >= 1";
  return std::shared_ptr<Lane>(new Lane(std::move(name), max_concurrency));
}

bool WorkerPool::submit(const std::shared_ptr<Lane>& lane, Task task) {
  return enqueue(lane, std::move(task), /*follow_up=*/false);
}

bool WorkerPool::submitFollowUp(const std::shared_ptr<Lane>& lane, Task task) {
  return enqueue(lane, std::move(task), /*follow_up=*/true);
}

bool WorkerPool::enqueue(const std::shared_ptr<Lane>& lane, Task task, bool follow_up) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // New work stops at shutdown; a follow-up only once no worker is left
    // to run it.
    if (stopping_ && (!follow_up || running_ == 0)) return false;
    lane->tasks_.push_back(std::move(task));
    ++queued_;
    if (!lane->in_ring_ && lane->running_ < lane->max_concurrency_) {
      lane->in_ring_ = true;
      ring_.push_back(lane);
    }
  }
  cv_.notify_one();
  return true;
}

void WorkerPool::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && workers_.empty()) return;
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& t : workers_) {
    if (t.joinable()) t.join();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  workers_.clear();
}

int WorkerPool::queuedTasks() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queued_;
}

int WorkerPool::laneDepth(const Lane& lane) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(lane.tasks_.size()) + lane.running_;
}

void WorkerPool::workerLoop() {
  const int total_threads = num_threads_;
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    cv_.wait(lock, [this] { return !ring_.empty() || (stopping_ && queued_ == 0); });
    if (ring_.empty()) return;  // stopping and drained
    std::shared_ptr<Lane> lane = std::move(ring_.front());
    ring_.pop_front();
    Task task = std::move(lane->tasks_.front());
    lane->tasks_.pop_front();
    --queued_;
    ++lane->running_;
    ++running_;
    // Round robin: the lane goes to the back if it may run more at once.
    if (!lane->tasks_.empty() && lane->running_ < lane->max_concurrency_) {
      ring_.push_back(lane);
    } else {
      lane->in_ring_ = false;
    }
    const int share = std::max(1, total_threads / std::max(1, running_));
    lock.unlock();
    try {
      task(share);
    } catch (const std::exception& e) {
      escaped_.fetch_add(1);
      spdlog::error("[worker lane={}] task threw: {}", lane->name(), e.what());
    } catch (...) {
      escaped_.fetch_add(1);
      spdlog::error("[worker lane={}] task threw a non-standard exception", lane->name());
    }
    task = nullptr;  // release captures outside the lock's critical path
    lock.lock();
    --lane->running_;
    --running_;
    if (!lane->tasks_.empty() && !lane->in_ring_ && lane->running_ < lane->max_concurrency_) {
      lane->in_ring_ = true;
      ring_.push_back(lane);
      cv_.notify_one();
    }
    if (stopping_ && queued_ == 0) cv_.notify_all();
  }
}

}  // namespace semmap::server
