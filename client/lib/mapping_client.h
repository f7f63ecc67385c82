#pragma once

/// @file
/// The C++ client library of the semmap service: what robot processes and
/// the `semmap` CLI link. Blocking calls with a deadline each; frames stream
/// through FrameStream with a callback per acknowledgement.
///
/// Errors come back as semmap::Status with the server's code and message
/// (convert::fromGrpcStatus). No gRPC types in this header (pimpl).
///
/// Threads: a MappingClient may be used from several threads at once (gRPC
/// channels and stubs are thread safe). A FrameStream belongs to one writer
/// thread; its ack callback runs on the stream's own reader thread.

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"
#include "semmap/v1/mapping_service.pb.h"

namespace grpc {
class Channel;
}  // namespace grpc

namespace semmap::client {

struct ClientOptions {
  static constexpr double kDefaultDeadlineS = 30.0;
  static constexpr std::size_t kDefaultMaxMessageBytes = 64u << 20;  ///< the server's default

  std::string address = "127.0.0.1:50051";
  /// Deadline of every unary call and of the whole of LabelBatch/ExportMap.
  double deadline_s = kDefaultDeadlineS;
  std::size_t max_message_bytes = kDefaultMaxMessageBytes;
  /// PEM CA bundle that signed the server's certificate: set = TLS.
  std::string tls_ca_file;
  /// PEM client certificate and key for mutual TLS (both or neither; they
  /// need tls_ca_file).
  std::string tls_cert_file;
  std::string tls_key_file;
  /// Bearer token sent as `authorization: Bearer <token>` on every call
  /// (servers with --auth-tokens); empty = none. Never logged.
  std::string token;
  Status validate() const;
};

/// The metadata key that routes a session's calls (docs/operations.md,
/// "Replicas behind a proxy"): every call bound to a session carries its id
/// under this key, so a proxy hashing on it sends all of them, the creation
/// included, to one replica.
inline constexpr const char* kSessionKeyHeader = "x-semmap-session";

/// A new session id ("s" + 32 hex digits, 128 random bits from the kernel),
/// the form the server gives when a request names none. createSession and
/// importMap call it for a request without an id, so the id is known, and
/// routed by, before the session exists.
std::string newSessionId();

/// The token for a client: the first line of `token_file` when it is not
/// empty, else the SEMMAP_TOKEN environment variable, else empty. kNotFound
/// when the file cannot be read, kInvalidArgument when it holds no token.
Result<std::string> resolveToken(const std::string& token_file);

/// How frames are encoded on the wire.
struct FrameEncoding {
  v1::ColorImage::Encoding color = v1::ColorImage::RAW_RGB8;
  v1::DepthImage::Encoding depth = v1::DepthImage::RAW_U16;
  double depth_units_per_m = 1000.0;
};

/// Builds a FrameRequest from an engine frame (for streams and batches).
Result<v1::FrameRequest> makeFrameRequest(const RgbdFrame& frame, std::uint64_t sequence,
                                          v1::LabellingForm labelling = v1::LABELLING_NONE,
                                          const FrameEncoding& encoding = {});

/// One StreamFrames call. write() blocks while the server applies
/// back-pressure. finish() half-closes, waits for the remaining acks and
/// returns the call's status. Destroying an unfinished stream cancels it.
class FrameStream {
 public:
  using AckCallback = std::function<void(const v1::FrameAck& ack)>;
  ~FrameStream();
  FrameStream(const FrameStream&) = delete;
  FrameStream& operator=(const FrameStream&) = delete;

  /// kUnavailable/kCancelled etc. when the stream already ended (then
  /// finish() tells why).
  Status write(const v1::FrameRequest& request);
  Status finish();
  /// Acks received so far.
  std::size_t acksReceived() const;
  /// True once the server's side has ended (no more acks will come: the
  /// server finished, or the connection broke); finish() then returns at
  /// once with the reason. Lets a sender waiting for acks stop waiting.
  bool ended() const;

  struct Impl;

 private:
  friend class MappingClient;
  explicit FrameStream(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class MappingClient {
 public:
  /// Creates the channel (connection is lazy; see waitForReady).
  static Result<std::unique_ptr<MappingClient>> connect(const ClientOptions& options);
  ~MappingClient();
  MappingClient(const MappingClient&) = delete;
  MappingClient& operator=(const MappingClient&) = delete;

  /// kUnavailable when the server does not answer within timeout_s.
  Status waitForReady(double timeout_s);

  Result<std::vector<v1::ModelInfo>> listModels();
  Result<v1::ReloadModelsResponse> reloadModels();

  /// `label_stride` 0 = the server's default (every pixel). An empty
  /// `session_id` is replaced by newSessionId() before the call (the reply
  /// names it).
  Result<v1::SessionInfo> createSession(const std::string& model,
                                        const std::string& session_id = "",
                                        const v1::MapOptions& map_options = {},
                                        int label_stride = 0);
  /// The whole request as it is (the CLI builds it from its flags).
  Result<v1::SessionInfo> createSession(const v1::CreateSessionRequest& request);
  Result<v1::SessionInfo> getSession(const std::string& session_id);
  Result<std::vector<v1::SessionInfo>> listSessions();
  Result<v1::SessionInfo> closeSession(const std::string& session_id);

  /// Opens a stream; `on_ack` is called for every acknowledgement, in order.
  /// `session_id`: the session its frames go to (the routing key; empty =
  /// no key, for a single server: the stream then goes round-robin through
  /// a proxy).
  Result<std::unique_ptr<FrameStream>> openStream(FrameStream::AckCallback on_ack,
                                                  const std::string& session_id = "");
  /// Streams `frames` into `session_id` and returns their acks in order.
  Result<std::vector<v1::FrameAck>> streamFrames(const std::string& session_id,
                                                 const std::vector<RgbdFrame>& frames,
                                                 v1::LabellingForm labelling = v1::LABELLING_NONE,
                                                 const FrameEncoding& encoding = {});

  /// Results sorted by frame index.
  Result<std::vector<v1::LabelResult>> labelBatch(const v1::LabelBatchRequest& request);
  Result<v1::BackProjectResponse> backProject(const v1::BackProjectRequest& request);
  Result<v1::QueryObjectsResponse> queryObjects(const v1::QueryObjectsRequest& request);
  Result<v1::QueryOccupancyResponse> queryOccupancy(const v1::QueryOccupancyRequest& request);
  /// Reassembles the chunks; kDataLoss when they do not add up.
  Result<std::string> exportMap(const std::string& session_id, const std::string& format = "smap",
                                std::size_t chunk_bytes = 0);
  /// Sends a "smap" file in chunks and opens a session on it (an empty
  /// `session_id` is chosen by newSessionId() first); `floor` as in
  /// CreateSessionRequest.
  Result<v1::SessionInfo> importMap(const std::string& bytes, const std::string& session_id = "",
                                    const std::string& model = "",
                                    std::size_t chunk_bytes = 1u << 20,
                                    const v1::FloorSpec& floor = {});
  Result<v1::SaveMapResponse> saveMap(const std::string& session_id,
                                      const std::string& file_name = "");
  Result<v1::Stats> getStats();

  /// The standard health service: true when `service` ("" = the server as
  /// a whole, or "semmap.v1.MappingService") is SERVING.
  Result<bool> checkHealth(const std::string& service = "");

  std::shared_ptr<grpc::Channel> channel() const;
  const ClientOptions& options() const;

 private:
  struct Impl;
  explicit MappingClient(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace semmap::client
