#include "service_fixture.h"

namespace semmap::testing {
namespace fs = std::filesystem;

void ServiceTest::SetUp() {
  dir_ = std::make_unique<TempDir>();
  model_dir_ = dir_->file("models");
  map_dir_ = dir_->file("maps");
  fs::create_directories(model_dir_);
  fs::create_directories(map_dir_);
  ASSERT_OK(writeTinyForest(model_dir_ + "/tiny.forest"));
  options_.listen_address = "127.0.0.1:0";
  options_.metrics_address = "127.0.0.1:0";
  options_.model_dir = model_dir_;
  options_.map_dir = map_dir_;
  options_.threads = 2;
  options_.shutdown_grace_s = 2.0;
  options_.log_level = "warn";
}

void ServiceTest::startServer() {
  auto server = server::Server::start(options_);
  ASSERT_OK(server.status());
  server_ = std::move(server).value();
  client::ClientOptions co = client_options_;
  co.address = server_->address();
  co.deadline_s = 60.0;
  auto c = client::MappingClient::connect(co);
  ASSERT_OK(c.status());
  client_ = std::move(c).value();
  ASSERT_OK(client_->waitForReady(10.0));
}

void ServiceTest::TearDown() {
  client_.reset();
  if (server_) server_->shutdown();
  server_.reset();
  dir_.reset();
}

}  // namespace semmap::testing
