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

/// A SessionManager of at most 4 sessions that expires them after
/// `idle_timeout_s`, on a one-thread worker pool of its own.
struct IdleManager {
  explicit IdleManager(double idle_timeout_s)
      : m({.max_sessions = 4, .idle_timeout_s = idle_timeout_s}, pool) {}

  /// A session `id` on an empty map, null (and the test failed) when it
  /// cannot be created.
  std::shared_ptr<Session> create(const std::string& id) {
    auto session = m.create("", id, nullptr, emptyMap(), false);
    EXPECT_OK(session.status());
    return session.isOk() ? *session : nullptr;
  }

  WorkerPool pool{1};
  SessionManager m;
};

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
  IdleManager t(0.05);
  const auto idle = t.create("idle");
  const auto busy = t.create("busy");
  ASSERT_TRUE(idle && busy);
  busy->streamOpened();
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  const auto expired = t.m.expireIdle();
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0], "idle");
  EXPECT_TRUE(idle->closed());
  EXPECT_OK(t.m.get("busy").status());
}

// Issue 21: looking a session up to read it (GetSession) is not use; only
// kUse restarts the idle timer.
TEST(SessionManager, PeekingDoesNotRestartTheIdleTimer) {
  IdleManager t(0.05);
  const auto polled = t.create("polled");
  const auto used = t.create("used");
  ASSERT_TRUE(polled && used);
  for (int i = 0; i < 6; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_OK(t.m.get("polled", SessionAccess::kPeek).status());
    ASSERT_OK(t.m.get("used", SessionAccess::kUse).status());
  }
  EXPECT_GT(polled->idleSeconds(), 0.1);
  EXPECT_LT(used->idleSeconds(), 0.05);
  const auto expired = t.m.expireIdle();
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0], "polled");
}

}  // namespace
}  // namespace semmap::server
