#include "semmap/server/session_manager.h"

#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap::server {
namespace {

SemanticMap emptyMap() {
  auto classes = ClassTable::create({{0, "background", {0, 0, 0}}, {1, "mug", {255, 0, 0}}});
  EXPECT_OK(classes.status());
  auto map = SemanticMap::create(MapOptions{}, *classes);
  EXPECT_OK(map.status());
  return std::move(map).value();
}

TEST(SessionManager, AssignsIdsAndRejectsTakenOnes) {
  WorkerPool pool(1);
  SessionManager m({.max_sessions = 4, .idle_timeout_s = 0}, pool);
  auto a = m.create("", nullptr, emptyMap(), false);
  ASSERT_OK(a.status());
  EXPECT_FALSE((*a)->id().empty());
  EXPECT_OK(SessionManager::validateId((*a)->id()));
  auto b = m.create("", nullptr, emptyMap(), false);
  ASSERT_OK(b.status());
  EXPECT_NE((*a)->id(), (*b)->id());
  ASSERT_OK(m.create("robot-1", nullptr, emptyMap(), false).status());
  EXPECT_STATUS_CODE(m.create("robot-1", nullptr, emptyMap(), false).status(), StatusCode::kAlreadyExists);
  EXPECT_STATUS_CODE(m.create("has space", nullptr, emptyMap(), false).status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(m.create(std::string(65, 'x'), nullptr, emptyMap(), false).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_EQ(m.size(), 3);
}

TEST(SessionManager, LimitAndClose) {
  WorkerPool pool(1);
  SessionManager m({.max_sessions = 1, .idle_timeout_s = 0}, pool);
  auto a = m.create("a", nullptr, emptyMap(), false);
  ASSERT_OK(a.status());
  EXPECT_STATUS_CODE(m.create("b", nullptr, emptyMap(), false).status(), StatusCode::kResourceExhausted);
  auto closed = m.close("a");
  ASSERT_OK(closed.status());
  EXPECT_TRUE((*closed)->closed());
  EXPECT_STATUS_CODE(m.get("a").status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(m.close("a").status(), StatusCode::kNotFound);
  EXPECT_OK(m.create("b", nullptr, emptyMap(), false).status());
}

TEST(SessionManager, ExpiresOnlyIdleSessionsWithoutStreams) {
  WorkerPool pool(1);
  SessionManager m({.max_sessions = 4, .idle_timeout_s = 0.05}, pool);
  auto idle = m.create("idle", nullptr, emptyMap(), false);
  auto busy = m.create("busy", nullptr, emptyMap(), false);
  ASSERT_OK(idle.status());
  ASSERT_OK(busy.status());
  (*busy)->active_streams.fetch_add(1);
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  const auto expired = m.expireIdle();
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0], "idle");
  EXPECT_TRUE((*idle)->closed());
  EXPECT_OK(m.get("busy").status());
}

TEST(SessionManager, FusionStepsRunInTicketOrderWhateverOrderLabellingFinishes) {
  WorkerPool pool(2);
  SessionManager m({.max_sessions = 1, .idle_timeout_s = 0}, pool);
  auto s = m.create("s", nullptr, emptyMap(), false);
  ASSERT_OK(s.status());
  Session& session = **s;
  EXPECT_EQ(session.labelLane()->name(), "session s labelling");
  std::vector<std::uint64_t> tickets;
  for (int i = 0; i < 6; ++i) tickets.push_back(session.takeTicket());
  EXPECT_EQ(tickets, (std::vector<std::uint64_t>{0, 1, 2, 3, 4, 5}));
  std::mutex mutex;
  std::vector<std::uint64_t> order;
  auto step = [&](std::uint64_t t) {
    return [&, t](bool cancelled) {
      EXPECT_FALSE(cancelled);
      std::lock_guard<std::mutex> lock(mutex);
      order.push_back(t);
    };
  };
  // Labelling finished in the order 3, 1, 0, 5, 2, 4: nothing may fuse
  // before 0, and then only in ticket order.
  for (std::uint64_t t : {3, 1}) session.releaseInOrder(t, step(t), pool);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_TRUE(order.empty());
  }
  for (std::uint64_t t : {0, 5, 2, 4}) session.releaseInOrder(t, step(t), pool);
  pool.shutdown();  // runs everything queued
  EXPECT_EQ(order, (std::vector<std::uint64_t>{0, 1, 2, 3, 4, 5}));
}

TEST(SessionManager, StepsReleasedAfterShutdownAreCancelledNotLost) {
  WorkerPool pool(1);
  SessionManager m({.max_sessions = 1, .idle_timeout_s = 0}, pool);
  auto s = m.create("s", nullptr, emptyMap(), false);
  ASSERT_OK(s.status());
  const std::uint64_t t = (*s)->takeTicket();
  pool.shutdown();
  int cancelled = 0, ran = 0;
  (*s)->releaseInOrder(t, [&](bool c) { (c ? cancelled : ran) += 1; }, pool);
  EXPECT_EQ(cancelled, 1);
  EXPECT_EQ(ran, 0);
}

}  // namespace
}  // namespace semmap::server
