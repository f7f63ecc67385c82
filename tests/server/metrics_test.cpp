#include "semmap/server/metrics.h"

#include <gtest/gtest.h>

namespace semmap::server {
namespace {

TEST(LatencyHistogram, CountsIntoBucketsAndInterpolatesQuantiles) {
  LatencyHistogram h;
  for (int i = 0; i < 90; ++i) h.add(3.0);    // (2, 5] bucket
  for (int i = 0; i < 10; ++i) h.add(150.0);  // (100, 200]
  EXPECT_EQ(h.count, 100u);
  EXPECT_DOUBLE_EQ(h.sum_ms, 90 * 3.0 + 10 * 150.0);
  EXPECT_EQ(h.counts[3], 90u);
  EXPECT_EQ(h.counts[10], 10u);
  EXPECT_GT(h.quantileMs(0.5), 2.0);
  EXPECT_LE(h.quantileMs(0.5), 5.0);
  EXPECT_GT(h.quantileMs(0.99), 100.0);
  EXPECT_LE(h.quantileMs(0.99), 200.0);
  LatencyHistogram slow;
  slow.add(1e6);
  EXPECT_EQ(slow.counts.back(), 1u);
}

TEST(MetricsRegistry, RecordsCallsByCodeAndRendersPrometheus) {
  MetricsRegistry m;
  m.recordRpc("CreateSession", StatusCode::kOk, 1.0);
  m.recordRpc("CreateSession", StatusCode::kAlreadyExists, 0.2);
  m.recordRpc("GetStats", StatusCode::kOk, 0.1);
  m.frames_fused += 7;
  const auto rpcs = m.rpcs();
  ASSERT_EQ(rpcs.size(), 2u);
  EXPECT_EQ(rpcs[0].method, "CreateSession");
  EXPECT_EQ(rpcs[0].calls, 2u);
  EXPECT_EQ(rpcs[0].codes.at("ALREADY_EXISTS"), 1u);

  LiveGauges g;
  g.sessions.push_back({"s\"1", "", 3, 4096, 2});
  g.worker_threads = 2;
  const std::string text = m.renderPrometheus(g, 12.5);
  EXPECT_NE(text.find("semmap_rpc_calls_total{method=\"CreateSession\",code=\"OK\"} 1\n"),
            std::string::npos);
  EXPECT_NE(text.find("semmap_rpc_latency_ms_bucket{method=\"CreateSession\",le=\"+Inf\"} 2\n"),
            std::string::npos);
  EXPECT_NE(text.find("semmap_frames_fused_total 7\n"), std::string::npos);
  EXPECT_NE(text.find("semmap_session_memory_bytes{session=\"s\\\"1\"} 4096\n"), std::string::npos)
      << "label values are escaped";
  EXPECT_NE(text.find("# TYPE semmap_rpc_latency_ms histogram\n"), std::string::npos);
  EXPECT_NE(text.find("semmap_sessions 1\n"), std::string::npos);
}

}  // namespace
}  // namespace semmap::server
