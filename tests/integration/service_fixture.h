#pragma once

// Shared set-up of the service integration tests: the test data of
// service_data.h and a real server on 127.0.0.1 port 0 reached through the
// client library.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "lib/mapping_client.h"
#include "semmap/server/server.h"
#include "semmap/server/server_options.h"
#include "service_data.h"
#include "testing/test_util.h"

namespace semmap::testing {

/// A server with a model dir holding "tiny.forest", and a connected client.
class ServiceTest : public ::testing::Test {
 protected:
  /// Tests adjust options_ before calling startServer().
  void SetUp() override;
  void TearDown() override;
  void startServer();

  server::ServerOptions options_;
  std::unique_ptr<TempDir> dir_;
  std::string model_dir_;
  std::string map_dir_;
  std::unique_ptr<server::Server> server_;
  std::unique_ptr<client::MappingClient> client_;
  /// What startServer()'s client connects with (its address is the server's).
  client::ClientOptions client_options_;
};

}  // namespace semmap::testing
