#include "lib/mapping_client.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <sys/random.h>

#include <grpcpp/grpcpp.h>

#include "convert/convert.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "semmap/v1/mapping_service.grpc.pb.h"

namespace semmap::client {
namespace {

std::chrono::system_clock::time_point deadlineIn(double seconds) {
  return std::chrono::system_clock::now() +
         std::chrono::microseconds(static_cast<long long>(seconds * 1e6));
}

Result<std::string> readPem(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return notFoundError(std::string(what) + " " + path + " cannot be read");
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (buffer.str().find("-----BEGIN") == std::string::npos) {
    return invalidArgumentError(std::string(what) + " " + path + " is not a PEM file");
  }
  return buffer.str();
}

bool tokenCharsOk(const std::string& token) {
  for (const unsigned char c : token) {
    if (c <= 0x20 || c >= 0x7f) return false;
  }
  return !token.empty();
}

}  // namespace

std::string newSessionId() {
  // 128 bits from the kernel, as the server's own ids: unguessable, and two
  // robots never pick the same.
  unsigned char bytes[16];
  std::size_t got = 0;
  while (got < sizeof(bytes)) {
    const ssize_t n = getrandom(bytes + got, sizeof(bytes) - got, 0);
    if (n > 0) got += static_cast<std::size_t>(n);
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id = "s";
  for (const unsigned char b : bytes) {
    id.push_back(kHex[b >> 4]);
    id.push_back(kHex[b & 15]);
  }
  return id;
}

Result<std::string> resolveToken(const std::string& token_file) {
  if (token_file.empty()) {
    const char* env = std::getenv("SEMMAP_TOKEN");
    return std::string(env == nullptr ? "" : env);
  }
  std::ifstream in(token_file);
  if (!in) return notFoundError("--token-file " + token_file + " cannot be read");
  std::string line;
  std::getline(in, line);
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t'))
    line.pop_back();
  if (!tokenCharsOk(line)) {
    return invalidArgumentError("--token-file " + token_file +
                                ": the first line must be the token (printable, no spaces)");
  }
  return line;
}

Status ClientOptions::validate() const {
  if (address.empty()) return invalidArgumentError("client address is empty");
  if (!(deadline_s > 0) || !std::isfinite(deadline_s)) {
    return invalidArgumentError("client deadline_s " + std::to_string(deadline_s) +
                                " must be positive");
  }
  if (max_message_bytes < (1u << 20) || max_message_bytes > (std::size_t{2000} << 20)) {
    return invalidArgumentError("client max_message_bytes " + std::to_string(max_message_bytes) +
                                " must be in 1 MiB..2000 MiB");
  }
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return invalidArgumentError("--tls-cert and --tls-key go together");
  }
  if (!tls_cert_file.empty() && tls_ca_file.empty()) {
    return invalidArgumentError("--tls-cert needs --tls-ca (the CA that signed the server)");
  }
  // Not echoed: the message must not carry the token.
  if (!token.empty() && !tokenCharsOk(token))
    return invalidArgumentError("the token holds spaces or non-printable characters");
  return okStatus();
}

Result<v1::FrameRequest> makeFrameRequest(const RgbdFrame& frame, std::uint64_t sequence,
                                          v1::LabellingForm labelling,
                                          const FrameEncoding& encoding) {
  v1::FrameRequest request;
  request.set_sequence(sequence);
  request.set_labelling(labelling);
  SEMMAP_RETURN_IF_ERROR(convert::frameToProto(
      frame, encoding.color, encoding.depth, encoding.depth_units_per_m, request.mutable_frame()));
  return request;
}

// ------------------------------------------------------------- FrameStream

struct FrameStream::Impl {
  grpc::ClientContext context;
  std::unique_ptr<grpc::ClientReaderWriter<v1::FrameRequest, v1::FrameAck>> stream;
  AckCallback on_ack;
  std::thread reader;
  std::atomic<std::size_t> acks{0};
  std::atomic<bool> ended{false};
  bool finished = false;
  bool writes_done = false;

  void readLoop() {
    v1::FrameAck ack;
    while (stream->Read(&ack)) {
      acks.fetch_add(1);
      if (on_ack) on_ack(ack);
    }
    ended.store(true);
  }
};

FrameStream::FrameStream(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

FrameStream::~FrameStream() {
  if (!impl_->finished) {
    impl_->context.TryCancel();
    if (impl_->reader.joinable()) impl_->reader.join();
    impl_->stream->Finish();
  }
}

Status FrameStream::write(const v1::FrameRequest& request) {
  if (impl_->finished || impl_->writes_done)
    return failedPreconditionError("stream already finished");
  if (!impl_->stream->Write(request)) {
    return unavailableError("the stream has ended; finish() returns the server's status");
  }
  return okStatus();
}

Status FrameStream::finish() {
  if (impl_->finished) return failedPreconditionError("stream already finished");
  if (!impl_->writes_done) {
    impl_->stream->WritesDone();
    impl_->writes_done = true;
  }
  if (impl_->reader.joinable()) impl_->reader.join();
  impl_->finished = true;
  return convert::fromGrpcStatus(impl_->stream->Finish());
}

std::size_t FrameStream::acksReceived() const {
  return impl_->acks.load();
}

bool FrameStream::ended() const {
  return impl_->ended.load();
}

// ----------------------------------------------------------- MappingClient

struct MappingClient::Impl {
  ClientOptions options;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::MappingService::Stub> stub;
  std::unique_ptr<grpc::health::v1::Health::Stub> health;

  void prepare(grpc::ClientContext& ctx) const {
    ctx.set_deadline(deadlineIn(options.deadline_s));
    authorize(ctx);
  }
  /// A call bound to `session_id`: it also carries the routing key.
  void prepare(grpc::ClientContext& ctx, const std::string& session_id) const {
    prepare(ctx);
    route(ctx, session_id);
  }
  static void route(grpc::ClientContext& ctx, const std::string& session_id) {
    if (!session_id.empty()) ctx.AddMetadata(kSessionKeyHeader, session_id);
  }
  // Metadata rather than call credentials: gRPC sends call credentials only
  // over TLS, and a loopback server may have tokens without TLS.
  void authorize(grpc::ClientContext& ctx) const {
    if (!options.token.empty()) ctx.AddMetadata("authorization", "Bearer " + options.token);
  }
};

MappingClient::MappingClient(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MappingClient::~MappingClient() = default;

Result<std::unique_ptr<MappingClient>> MappingClient::connect(const ClientOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(static_cast<int>(options.max_message_bytes));
  args.SetMaxSendMessageSize(static_cast<int>(options.max_message_bytes));
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (!options.tls_ca_file.empty()) {
    grpc::SslCredentialsOptions tls;
    SEMMAP_ASSIGN_OR_RETURN(tls.pem_root_certs, readPem(options.tls_ca_file, "--tls-ca"));
    if (!options.tls_cert_file.empty()) {
      SEMMAP_ASSIGN_OR_RETURN(tls.pem_cert_chain, readPem(options.tls_cert_file, "--tls-cert"));
      SEMMAP_ASSIGN_OR_RETURN(tls.pem_private_key, readPem(options.tls_key_file, "--tls-key"));
    }
    credentials = grpc::SslCredentials(tls);
  }
  impl->channel = grpc::CreateCustomChannel(options.address, credentials, args);
  if (!impl->channel) return invalidArgumentError("cannot create a channel to " + options.address);
  impl->stub = v1::MappingService::NewStub(impl->channel);
  impl->health = grpc::health::v1::Health::NewStub(impl->channel);
  return std::unique_ptr<MappingClient>(new MappingClient(std::move(impl)));
}

Status MappingClient::waitForReady(double timeout_s) {
  if (impl_->channel->WaitForConnected(deadlineIn(timeout_s))) return okStatus();
  return unavailableError("server at " + impl_->options.address + " did not answer within " +
                          std::to_string(timeout_s) + " s");
}

std::shared_ptr<grpc::Channel> MappingClient::channel() const {
  return impl_->channel;
}
const ClientOptions& MappingClient::options() const {
  return impl_->options;
}

Result<std::vector<v1::ModelInfo>> MappingClient::listModels() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::ListModelsResponse response;
  SEMMAP_RETURN_IF_ERROR(
      convert::fromGrpcStatus(impl_->stub->ListModels(&ctx, v1::ListModelsRequest(), &response)));
  return std::vector<v1::ModelInfo>(response.models().begin(), response.models().end());
}

Result<v1::ReloadModelsResponse> MappingClient::reloadModels() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::ReloadModelsResponse response;
  SEMMAP_RETURN_IF_ERROR(convert::fromGrpcStatus(
      impl_->stub->ReloadModels(&ctx, v1::ReloadModelsRequest(), &response)));
  return response;
}

Result<v1::SessionInfo> MappingClient::createSession(const std::string& model,
                                                     const std::string& session_id,
                                                     const v1::MapOptions& map_options,
                                                     int label_stride) {
  if (label_stride < 0)
    return invalidArgumentError("label_stride " + std::to_string(label_stride) + " is negative");
  v1::CreateSessionRequest request;
  request.set_model(model);
  request.set_session_id(session_id);
  *request.mutable_map_options() = map_options;
  request.set_label_stride(static_cast<std::uint32_t>(label_stride));
  return createSession(request);
}

Result<v1::SessionInfo> MappingClient::createSession(const v1::CreateSessionRequest& request) {
  // The id is chosen here, before the call, so that the creation hashes to
  // the replica every later call of the session hashes to.
  v1::CreateSessionRequest named = request;
  if (named.session_id().empty()) named.set_session_id(newSessionId());
  grpc::ClientContext ctx;
  impl_->prepare(ctx, named.session_id());
  v1::SessionInfo response;
  SEMMAP_RETURN_IF_ERROR(
      convert::fromGrpcStatus(impl_->stub->CreateSession(&ctx, named, &response)));
  return response;
}

Result<v1::SessionInfo> MappingClient::getSession(const std::string& session_id) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx, session_id);
  v1::GetSessionRequest request;
  request.set_session_id(session_id);
  v1::SessionInfo response;
  SEMMAP_RETURN_IF_ERROR(
      convert::fromGrpcStatus(impl_->stub->GetSession(&ctx, request, &response)));
  return response;
}

Result<std::vector<v1::SessionInfo>> MappingClient::listSessions() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::ListSessionsResponse response;
  SEMMAP_RETURN_IF_ERROR(convert::fromGrpcStatus(
      impl_->stub->ListSessions(&ctx, v1::ListSessionsRequest(), &response)));
  return std::vector<v1::SessionInfo>(response.sessions().begin(), response.sessions().end());
}

Result<v1::SessionInfo> MappingClient::closeSession(const std::string& session_id) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx, session_id);
  v1::CloseSessionRequest request;
  request.set_session_id(session_id);
  v1::CloseSessionResponse response;
  SEMMAP_RETURN_IF_ERROR(
      convert::fromGrpcStatus(impl_->stub->CloseSession(&ctx, request, &response)));
  return response.final_info();
}

Result<std::unique_ptr<FrameStream>> MappingClient::openStream(FrameStream::AckCallback on_ack,
                                                               const std::string& session_id) {
  auto impl = std::make_unique<FrameStream::Impl>();
  impl->on_ack = std::move(on_ack);
  impl_->authorize(impl->context);
  Impl::route(impl->context, session_id);
  impl->stream = impl_->stub->StreamFrames(&impl->context);
  if (!impl->stream) return unavailableError("cannot open a stream to " + impl_->options.address);
  FrameStream::Impl* raw = impl.get();
  impl->reader = std::thread([raw] { raw->readLoop(); });
  return std::unique_ptr<FrameStream>(new FrameStream(std::move(impl)));
}

Result<std::vector<v1::FrameAck>> MappingClient::streamFrames(const std::string& session_id,
                                                              const std::vector<RgbdFrame>& frames,
                                                              v1::LabellingForm labelling,
                                                              const FrameEncoding& encoding) {
  std::mutex mutex;
  std::vector<v1::FrameAck> acks;
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<FrameStream> stream,
                          openStream(
                              [&](const v1::FrameAck& ack) {
                                std::lock_guard<std::mutex> lock(mutex);
                                acks.push_back(ack);
                              },
                              session_id));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    SEMMAP_ASSIGN_OR_RETURN(v1::FrameRequest request,
                            makeFrameRequest(frames[i], i, labelling, encoding));
    request.set_session_id(session_id);
    if (!stream->write(request).isOk()) break;  // finish() reports why
  }
  SEMMAP_RETURN_IF_ERROR(stream->finish());
  std::lock_guard<std::mutex> lock(mutex);
  return acks;
}

Result<std::vector<v1::LabelResult>> MappingClient::labelBatch(
    const v1::LabelBatchRequest& request) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  auto reader = impl_->stub->LabelBatch(&ctx, request);
  std::vector<v1::LabelResult> results;
  v1::LabelResult result;
  while (reader->Read(&result)) results.push_back(result);
  SEMMAP_RETURN_IF_ERROR(convert::fromGrpcStatus(reader->Finish()));
  std::sort(results.begin(), results.end(), [](const v1::LabelResult& a, const v1::LabelResult& b) {
    return a.index() < b.index();
  });
  return results;
}

Result<v1::BackProjectResponse> MappingClient::backProject(const v1::BackProjectRequest& request) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx, request.session_id());
  v1::BackProjectResponse response;
  SEMMAP_RETURN_IF_ERROR(
      convert::fromGrpcStatus(impl_->stub->BackProject(&ctx, request, &response)));
  return response;
}

Result<v1::QueryObjectsResponse> MappingClient::queryObjects(
    const v1::QueryObjectsRequest& request) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx, request.session_id());
  v1::QueryObjectsResponse response;
  SEMMAP_RETURN_IF_ERROR(
      convert::fromGrpcStatus(impl_->stub->QueryObjects(&ctx, request, &response)));
  return response;
}

Result<v1::QueryOccupancyResponse> MappingClient::queryOccupancy(
    const v1::QueryOccupancyRequest& request) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx, request.session_id());
  v1::QueryOccupancyResponse response;
  SEMMAP_RETURN_IF_ERROR(
      convert::fromGrpcStatus(impl_->stub->QueryOccupancy(&ctx, request, &response)));
  return response;
}

Result<std::string> MappingClient::exportMap(const std::string& session_id,
                                             const std::string& format, std::size_t chunk_bytes) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx, session_id);
  v1::ExportMapRequest request;
  request.set_session_id(session_id);
  request.set_format(format);
  request.set_chunk_bytes(static_cast<std::uint32_t>(chunk_bytes));
  auto reader = impl_->stub->ExportMap(&ctx, request);
  std::string bytes;
  std::uint64_t total = 0;
  bool saw_last = false;
  v1::MapChunk chunk;
  Status order = okStatus();
  while (reader->Read(&chunk)) {
    if (chunk.offset() != bytes.size() && order.isOk()) {
      order = dataLossError("export chunk at offset " + std::to_string(chunk.offset()) + " after " +
                            std::to_string(bytes.size()) + " bytes");
    }
    bytes += chunk.data();
    total = chunk.total_bytes();
    saw_last = chunk.last();
  }
  SEMMAP_RETURN_IF_ERROR(convert::fromGrpcStatus(reader->Finish()));
  SEMMAP_RETURN_IF_ERROR(order);
  if (!saw_last || bytes.size() != total) {
    return dataLossError("export ended after " + std::to_string(bytes.size()) + " of " +
                         std::to_string(total) + " bytes");
  }
  return bytes;
}

Result<v1::SessionInfo> MappingClient::importMap(const std::string& bytes,
                                                 const std::string& session_id,
                                                 const std::string& model, std::size_t chunk_bytes,
                                                 const v1::FloorSpec& floor) {
  // Named before the call, as createSession.
  const std::string id = session_id.empty() ? newSessionId() : session_id;
  grpc::ClientContext ctx;
  impl_->prepare(ctx, id);
  v1::SessionInfo response;
  auto writer = impl_->stub->ImportMap(&ctx, &response);
  chunk_bytes = std::max<std::size_t>(1024, chunk_bytes);
  std::size_t offset = 0;
  bool first = true;
  while (first || offset < bytes.size()) {
    v1::ImportMapChunk chunk;
    if (first) {
      chunk.set_session_id(id);
      chunk.set_model(model);
      *chunk.mutable_floor() = floor;
    }
    const std::size_t n = std::min(chunk_bytes, bytes.size() - offset);
    chunk.set_data(bytes.substr(offset, n));
    offset += n;
    first = false;
    if (!writer->Write(chunk)) break;  // Finish() says why
  }
  writer->WritesDone();
  SEMMAP_RETURN_IF_ERROR(convert::fromGrpcStatus(writer->Finish()));
  return response;
}

Result<v1::SaveMapResponse> MappingClient::saveMap(const std::string& session_id,
                                                   const std::string& file_name) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx, session_id);
  v1::SaveMapRequest request;
  request.set_session_id(session_id);
  request.set_file_name(file_name);
  v1::SaveMapResponse response;
  SEMMAP_RETURN_IF_ERROR(convert::fromGrpcStatus(impl_->stub->SaveMap(&ctx, request, &response)));
  return response;
}

Result<v1::Stats> MappingClient::getStats() {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  v1::Stats response;
  SEMMAP_RETURN_IF_ERROR(
      convert::fromGrpcStatus(impl_->stub->GetStats(&ctx, v1::GetStatsRequest(), &response)));
  return response;
}

Result<bool> MappingClient::checkHealth(const std::string& service) {
  grpc::ClientContext ctx;
  impl_->prepare(ctx);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  SEMMAP_RETURN_IF_ERROR(convert::fromGrpcStatus(impl_->health->Check(&ctx, request, &response)));
  return response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
}

}  // namespace semmap::client
