#include "semmap/server/session_manager.h"

#include <chrono>
#include <thread>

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
  auto a = m.create("", "", nullptr, emptyMap(), false);
  ASSERT_OK(a.status());
  EXPECT_FALSE((*a)->id().empty());
  EXPECT_OK(SessionManager::validateId((*a)->id()));
  auto b = m.create("", "", nullptr, emptyMap(), false);
  ASSERT_OK(b.status());
  EXPECT_NE((*a)->id(), (*b)->id());
  ASSERT_OK(m.create("", "robot-1", nullptr, emptyMap(), false).status());
  EXPECT_STATUS_CODE(m.create("", "robot-1", nullptr, emptyMap(), false).status(),
                     StatusCode::kAlreadyExists);
  EXPECT_STATUS_CODE(m.create("", "has space", nullptr, emptyMap(), false).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(m.create("", std::string(65, 'x'), nullptr, emptyMap(), false).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_EQ(m.size(), 3);
}

TEST(SessionManager, LimitAndClose) {
  WorkerPool pool(1);
  SessionManager m({.max_sessions = 1, .idle_timeout_s = 0}, pool);
  auto a = m.create("", "a", nullptr, emptyMap(), false);
  ASSERT_OK(a.status());
  EXPECT_STATUS_CODE(m.create("", "b", nullptr, emptyMap(), false).status(),
                     StatusCode::kResourceExhausted);
  auto closed = m.close("a");
  ASSERT_OK(closed.status());
  EXPECT_TRUE((*closed)->closed());
  EXPECT_STATUS_CODE(m.get("a").status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(m.close("a").status(), StatusCode::kNotFound);
  EXPECT_OK(m.create("", "b", nullptr, emptyMap(), false).status());
}

TEST(SessionManager, ExpiresOnlyIdleSessionsWithoutStreams) {
  WorkerPool pool(1);
  SessionManager m({.max_sessions = 4, .idle_timeout_s = 0.05}, pool);
  auto idle = m.create("", "idle", nullptr, emptyMap(), false);
  auto busy = m.create("", "busy", nullptr, emptyMap(), false);
  ASSERT_OK(idle.status());
  ASSERT_OK(busy.status());
  (*busy)->streamOpened();
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  const auto expired = m.expireIdle();
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0], "idle");
  EXPECT_TRUE((*idle)->closed());
  EXPECT_OK(m.get("busy").status());
}

// Issue 21: looking a session up to read it (GetSession) is not use; only
// kUse restarts the idle timer.
TEST(SessionManager, PeekingDoesNotRestartTheIdleTimer) {
  WorkerPool pool(1);
  SessionManager m({.max_sessions = 4, .idle_timeout_s = 0.05}, pool);
  auto polled = m.create("", "polled", nullptr, emptyMap(), false);
  auto used = m.create("", "used", nullptr, emptyMap(), false);
  ASSERT_OK(polled.status());
  ASSERT_OK(used.status());
  for (int i = 0; i < 6; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_OK(m.get("polled", SessionAccess::kPeek).status());
    ASSERT_OK(m.get("used", SessionAccess::kUse).status());
  }
  EXPECT_GT((*polled)->idleSeconds(), 0.1);
  EXPECT_LT((*used)->idleSeconds(), 0.05);
  const auto expired = m.expireIdle();
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0], "polled");
}

}  // namespace
}  // namespace semmap::server
