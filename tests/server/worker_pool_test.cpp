#include "semmap/server/worker_pool.h"

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace semmap::server {
namespace {

// A gate that holds the only worker until released, so tasks queue up.
struct Gate {
  std::mutex m;
  std::condition_variable cv;
  bool open = false;
  void wait() {
    std::unique_lock<std::mutex> l(m);
    cv.wait(l, [&] { return open; });
  }
  void release() {
    {
      std::lock_guard<std::mutex> l(m);
      open = true;
    }
    cv.notify_all();
  }
};

TEST(WorkerPool, LanesTakeTurnsRoundRobin) {
  WorkerPool pool(1);
  auto gate_lane = pool.createLane("gate", 1);
  auto a = pool.createLane("a", 1);
  auto b = pool.createLane("b", 1);
  Gate gate;
  std::mutex m;
  std::vector<int> order;  // a_i = i, b_i = 10 + i
  std::atomic<bool> holding{false};
  ASSERT_TRUE(pool.submit(gate_lane, [&](int) {
    holding = true;
    gate.wait();
  }));
  while (!holding.load()) std::this_thread::yield();
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(pool.submit(a, [&, i](int) {
      std::lock_guard<std::mutex> l(m);
      order.push_back(i);
    }));
  }
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(pool.submit(b, [&, i](int) {
      std::lock_guard<std::mutex> l(m);
      order.push_back(10 + i);
    }));
  }
  EXPECT_EQ(pool.queuedTasks(), 6);
  gate.release();
  pool.shutdown();
  EXPECT_EQ(order, (std::vector<int>{0, 10, 1, 11, 2, 12}))
      << "a busy lane must not starve another";
  EXPECT_FALSE(pool.submit(a, [](int) {})) << "no work after shutdown";
}

TEST(WorkerPool, SerialLaneNeverRunsTwoTasksAtOnceAndKeepsOrder) {
  WorkerPool pool(4);
  auto lane = pool.createLane("session", 1);
  std::atomic<int> running{0};
  std::atomic<int> max_running{0};
  std::mutex m;
  std::vector<int> order;
  for (int i = 0; i < 50; ++i) {
    pool.submit(lane, [&, i](int) {
      const int now = running.fetch_add(1) + 1;
      int seen = max_running.load();
      while (now > seen && !max_running.compare_exchange_weak(seen, now)) {}
      {
        std::lock_guard<std::mutex> l(m);
        order.push_back(i);
      }
      running.fetch_sub(1);
    });
  }
  pool.shutdown();
  EXPECT_EQ(max_running.load(), 1);
  ASSERT_EQ(order.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(order[static_cast<std::size_t>(i)], i);
}

TEST(WorkerPool, WideLaneRunsInParallelAndSharesThreads) {
  WorkerPool pool(2);
  auto lane = pool.createLane("batch", 2);
  Gate gate;
  std::atomic<int> started{0};
  std::atomic<int> min_share{100};
  for (int i = 0; i < 2; ++i) {
    pool.submit(lane, [&](int share) {
      started.fetch_add(1);
      min_share.store(std::min(min_share.load(), share));
      gate.wait();
    });
  }
  while (started.load() < 2) std::this_thread::yield();  // both run at once
  gate.release();
  pool.shutdown();
  EXPECT_EQ(min_share.load(), 1) << "two running tasks share two threads";
}

TEST(WorkerPool, EscapedExceptionsAreCaughtAndCounted) {
  WorkerPool pool(1);
  auto lane = pool.createLane("x", 1);
  std::atomic<bool> after{false};
  pool.submit(lane, [](int) { throw std::runtime_error("boom"); });
  pool.submit(lane, [&](int) { after = true; });
  pool.shutdown();
  EXPECT_TRUE(after.load());
  EXPECT_EQ(pool.escapedExceptions(), 1u);
}

TEST(WorkerPool, FollowUpsOfAcceptedWorkRunWhileShutdownDrains) {
  // A frame's fusion is a follow-up of its labelling: once the labelling was
  // accepted, shutdown must still run the fusion, in its lane's order.
  WorkerPool pool(2);
  auto label_lane = pool.createLane("label", 1);
  auto fuse_lane = pool.createLane("fuse", 1);
  Gate gate;
  std::mutex m;
  std::vector<std::string> done;
  auto record = [&](const std::string& what) {
    std::lock_guard<std::mutex> l(m);
    done.push_back(what);
  };
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(pool.submit(label_lane, [&, i](int) {
      if (i == 0) gate.wait();
      EXPECT_TRUE(
          pool.submitFollowUp(fuse_lane, [&, i](int) { record("fuse " + std::to_string(i)); }));
    }));
  }
  std::thread stopper([&] { pool.shutdown(); });
  // New work is refused once shutdown began; follow-ups are not.
  while (pool.submit(label_lane, [](int) {})) std::this_thread::yield();
  gate.release();
  stopper.join();
  EXPECT_EQ(done, (std::vector<std::string>{"fuse 0", "fuse 1", "fuse 2"}));
  EXPECT_FALSE(pool.submitFollowUp(fuse_lane, [](int) {}));
}

}  // namespace
}  // namespace semmap::server
