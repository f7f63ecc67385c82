#include "semmap/server/server_options.h"

#include <fstream>

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap::server {
namespace {

TEST(ServerOptions, DefaultsAreValidAndLoopback) {
  const ServerOptions o;
  EXPECT_OK(o.validate());
  EXPECT_EQ(o.listen_address.rfind("127.0.0.1:", 0), 0u);
  EXPECT_EQ(o.metrics_address.rfind("127.0.0.1:", 0), 0u);
  // A raw 1280x720 frame with float depth must fit.
  EXPECT_GT(o.max_message_bytes, 1280u * 720u * (3u + 4u));
}

TEST(ServerOptions, RejectsBadValues) {
  auto bad = [](auto mutate) {
    ServerOptions o;
    mutate(o);
    return o.validate();
  };
  EXPECT_STATUS_CODE(bad([](ServerOptions& o) { o.listen_address = "nohost"; }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](ServerOptions& o) { o.listen_address = "h:99999"; }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](ServerOptions& o) { o.max_sessions = 0; }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](ServerOptions& o) { o.max_message_bytes = 1000; }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](ServerOptions& o) { o.max_stream_inflight = 0; }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](ServerOptions& o) { o.session_idle_timeout_s = -1; }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](ServerOptions& o) { o.log_level = "loud"; }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](ServerOptions& o) { o.model_extension = "forest"; }),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(bad([](ServerOptions& o) { o.max_depth_m = 0.05; }),
                     StatusCode::kInvalidArgument);
}

// Issue 21: a session queue smaller than one stream's window is accepted
// (two small streams may want it) but warned about at start, naming both.
TEST(ServerOptions, WarnsWhenTheSessionQueueIsBelowTheStreamWindow) {
  ServerOptions o;
  EXPECT_TRUE(o.warnings().empty()) << "the defaults are consistent";
  o.max_stream_inflight = 20;
  o.max_session_queue = 1;
  ASSERT_OK(o.validate());
  const std::vector<std::string> w = o.warnings();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("--max-session-queue 1 is below --max-stream-inflight 20"), std::string::npos)
      << w[0];
  EXPECT_NE(w[0].find("19 of them are refused with RESOURCE_EXHAUSTED"), std::string::npos) << w[0];
  o.max_session_queue = 20;
  EXPECT_TRUE(o.warnings().empty());
}

TEST(ServerArgs, FlagsOverrideTheConfigFile) {
  testing::TempDir dir;
  const std::string config = dir.file("server.conf");
  std::ofstream(config)
      << "# comment\nmax-sessions = 5\nthreads=3  # trailing\nlog-level = debug\n";
  auto parsed =
      parseServerArgs({"--config", config, "--max-sessions", "7", "--listen", "127.0.0.1:0"});
  ASSERT_OK(parsed.status());
  EXPECT_EQ(parsed->options.max_sessions, 7);
  EXPECT_EQ(parsed->options.threads, 3);
  EXPECT_EQ(parsed->options.log_level, "debug");
  EXPECT_EQ(parsed->options.listen_address, "127.0.0.1:0");
}

TEST(ServerArgs, ReportsBadFilesAndFlags) {
  testing::TempDir dir;
  const std::string config = dir.file("bad.conf");
  std::ofstream(config) << "max-sessions = 5\nno-such-option = 1\n";
  EXPECT_STATUS_CODE(parseServerArgs({"--config", config}).status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseServerArgs({"--config", dir.file("missing.conf")}).status(),
                     StatusCode::kNotFound);
  EXPECT_STATUS_CODE(parseServerArgs({"--max-sessions", "many"}).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseServerArgs({"--max-sessions", "0"}).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseServerArgs({"--bogus"}).status(), StatusCode::kInvalidArgument);
  auto off = parseServerArgs({"--metrics-listen", "off", "--max-message-mb", "16"});
  ASSERT_OK(off.status());
  EXPECT_TRUE(off->options.metrics_address.empty());
  EXPECT_EQ(off->options.max_message_bytes, 16u << 20);
  auto help = parseServerArgs({"--help"});
  ASSERT_OK(help.status());
  EXPECT_TRUE(help->help);
  EXPECT_NE(help->help_text.find("--model-dir"), std::string::npos);
}

TEST(ServerArgs, DurabilityOptions) {
  auto defaults = parseServerArgs({});
  ASSERT_OK(defaults.status());
  EXPECT_TRUE(defaults->options.data_dir.empty());
  EXPECT_EQ(defaults->options.fsync_policy, persist::FsyncPolicy::kEverySecond);
  EXPECT_EQ(defaults->options.retention_s, 7 * 86400.0);
  auto set = parseServerArgs({"--data-dir", "d", "--fsync", "always", "--retention", "12h",
                              "--snapshot-every-frames", "50", "--snapshot-journal-mb", "8"});
  ASSERT_OK(set.status());
  EXPECT_EQ(set->options.data_dir, "d");
  EXPECT_EQ(set->options.fsync_policy, persist::FsyncPolicy::kAlways);
  EXPECT_EQ(set->options.retention_s, 12 * 3600.0);
  EXPECT_EQ(set->options.snapshot_every_frames, 50u);
  EXPECT_EQ(set->options.snapshot_journal_bytes, 8u << 20);
  EXPECT_EQ(parseServerArgs({"--retention", "90s"})->options.retention_s, 90.0);
  EXPECT_EQ(parseServerArgs({"--retention", "30m"})->options.retention_s, 1800.0);
  EXPECT_EQ(parseServerArgs({"--retention", "2d"})->options.retention_s, 2 * 86400.0);
  for (const std::vector<std::string>& bad : {std::vector<std::string>{"--fsync", "sometimes"},
                                              {"--retention", "0"},
                                              {"--retention", "soon"},
                                              {"--snapshot-journal-mb", "0"},
                                              {"--snapshot-every-s", "-1"}}) {
    const Status s = parseServerArgs(bad).status();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << bad[0] << " " << bad[1];
    EXPECT_NE(s.message().find(bad[0].substr(2)), std::string::npos) << s;
  }
}

TEST(ServerOptions, NonLoopbackIsRefusedWithoutTls) {
  auto parsed = parseServerArgs({"--listen", "0.0.0.0:50051"});
  ASSERT_FALSE(parsed.isOk());
  EXPECT_NE(parsed.status().message().find("--tls-cert FILE --tls-key FILE"), std::string::npos)
      << parsed.status();
  EXPECT_NE(parsed.status().message().find("--insecure"), std::string::npos) << parsed.status();
  auto insecure = parseServerArgs({"--listen", "0.0.0.0:50051", "--insecure"});
  ASSERT_OK(insecure.status());
  EXPECT_TRUE(insecure->options.insecure);
  EXPECT_STATUS_CODE(parseServerArgs({"--tls-cert", "c.pem"}).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseServerArgs({"--tls-client-ca", "ca.pem"}).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseServerArgs({"--tls-reload-interval-s", "0"}).status(),
                     StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap::server

namespace semmap::server {
namespace {

TEST(ServerArgs, ClusterOptions) {
  auto ok = parseServerArgs({"--data-dir", "/tmp", "--etcd", "http://127.0.0.1:2379", "--advertise",
                             "r1:50051", "--lease-ttl-s", "5", "--drain-delay-s", "1.5"});
  ASSERT_OK(ok.status());
  EXPECT_EQ(ok->options.etcd_endpoint, "http://127.0.0.1:2379");
  EXPECT_EQ(ok->options.advertise_address, "r1:50051");
  EXPECT_EQ(ok->options.lease_ttl_s, 5);
  EXPECT_DOUBLE_EQ(ok->options.drain_delay_s, 1.5);
  // Ownership is of files the replicas share: no data folder, no cluster.
  EXPECT_STATUS_CODE(parseServerArgs({"--etcd", "http://127.0.0.1:2379"}).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseServerArgs({"--data-dir", "/tmp", "--etcd", "127.0.0.1:2379"}).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseServerArgs({"--data-dir", "/tmp", "--etcd", "http://127.0.0.1:2379",
                                      "--lease-ttl-s", "1"})
                         .status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(parseServerArgs({"--drain-delay-s", "-1"}).status(),
                     StatusCode::kInvalidArgument);
  ServerOptions defaults;
  EXPECT_TRUE(defaults.etcd_endpoint.empty()) << "a single server by default";
  EXPECT_EQ(defaults.drain_delay_s, 0.0);
}

}  // namespace
}  // namespace semmap::server
