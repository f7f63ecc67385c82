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

}  // namespace
}  // namespace semmap::server
