#pragma once

/// @file
/// The one pool of worker threads that labelling and fusion of every session
/// and every batch job share, and how it shares them.
///
/// Work is submitted to *lanes*. A lane is a FIFO with a concurrency cap:
/// each session has a lane of cap 1 (its frames are fused one at a time in
/// arrival order, so the map needs no further lock against itself), each
/// LabelBatch call a lane of cap = threads (its frames are independent).
/// Free workers take the next task from the lanes in round-robin order, so a
/// session streaming at full speed cannot starve another session or a batch
/// job: with k busy lanes each gets about 1/k of the workers. A task is told
/// its fair share of threads (threads / running tasks, at least 1) to use for
/// its own inner parallelism (the forest labeller's pixel loop), so one lone
/// stream still uses every core.
///
/// Thread safe. Tasks must not throw (they are wrapped anyway and an escaped
/// exception is logged and counted).

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace semmap::server {

class WorkerPool {
 public:
  /// `threads_share` is the number of threads the task may use internally.
  using Task = std::function<void(int threads_share)>;

  class Lane {
   public:
    const std::string& name() const { return name_; }

   private:
    friend class WorkerPool;
    Lane(std::string name, int max_concurrency)
        : name_(std::move(name)), max_concurrency_(max_concurrency) {}
    std::string name_;
    int max_concurrency_;
    std::deque<Task> tasks_;  // guarded by the pool's mutex
    int running_ = 0;
    bool in_ring_ = false;
  };

  /// `threads` ≥ 1 worker threads, started now.
  explicit WorkerPool(int threads);
  /// Drains every queued task, then joins (see shutdown()).
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// A new lane; `max_concurrency` ≥ 1 tasks of it may run at once.
  std::shared_ptr<Lane> createLane(std::string name, int max_concurrency);

  /// Queues `task` at the back of `lane`. False (task dropped) after
  /// shutdown() began.
  bool submit(const std::shared_ptr<Lane>& lane, Task task);
  /// The next step of a task that is running on this pool (e.g. a frame's
  /// fusion after its labelling): queued like submit(), and also while
  /// shutdown() drains, so work that was accepted finishes every step in
  /// order. Only from inside a task of this pool (its worker is alive to
  /// run it); false only once the workers have exited.
  bool submitFollowUp(const std::shared_ptr<Lane>& lane, Task task);

  /// Stops accepting tasks, runs everything already queued, joins. Idempotent.
  void shutdown();

  int threads() const { return num_threads_; }
  /// Tasks queued and not yet started, over all lanes.
  int queuedTasks() const;
  /// Tasks queued or running in `lane`.
  int laneDepth(const Lane& lane) const;
  std::uint64_t escapedExceptions() const { return escaped_.load(); }

 private:
  bool enqueue(const std::shared_ptr<Lane>& lane, Task task, bool follow_up);
  void workerLoop();

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::shared_ptr<Lane>> ring_;
  std::vector<std::thread> workers_;
  int num_threads_ = 0;
  int queued_ = 0;
  int running_ = 0;
  bool stopping_ = false;
  std::atomic<std::uint64_t> escaped_{0};
};

}  // namespace semmap::server
