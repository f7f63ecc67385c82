#pragma once

// Helpers shared by the `semmap` subcommands that talk to a semmap-server
// (stream, label --server, query, backproject, export, import, sessions,
// models, stats, loadtest). Header-only because only cmd_*.cpp files are
// compiled into the executable; everything here is cheap and stateless.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "cli/cli_util.h"
#include "cli/forest_cli.h"
#include "cli/map_options_cli.h"
#include "convert/convert.h"
#include "lib/mapping_client.h"
#include "semmap/args/arg_parser.h"
#include "semmap/core/json.h"
#include "semmap/core/result.h"

namespace semmap::cli {

inline constexpr const char* kDefaultServerAddress = "127.0.0.1:50051";
/// How long a command waits for the server's channel before giving up.
inline constexpr double kDefaultConnectTimeoutS = 5.0;

/// Declares --server, --deadline, the TLS options and --token-file.
inline void addServerOptions(ArgParser& p) {
  p.option("server", "ADDR", "semmap-server address (host:port)", kDefaultServerAddress);
  p.option("deadline", "S", "deadline of each call in seconds",
           std::to_string(static_cast<int>(client::ClientOptions::kDefaultDeadlineS)));
  p.option("tls-ca", "FILE", "PEM CA that signed the server's certificate: connect with TLS");
  p.option("tls-cert", "FILE", "PEM client certificate for mutual TLS (with --tls-key)");
  p.option("tls-key", "FILE", "PEM private key of --tls-cert");
  p.option("token-file", "FILE",
           "file whose first line is the bearer token (default: $SEMMAP_TOKEN)");
}

/// The client options the flags of addServerOptions() describe.
inline Result<client::ClientOptions> clientOptionsFromArgs(const ArgParser& p) {
  client::ClientOptions options;
  options.address = p.get("server");
  if (options.address.empty()) options.address = kDefaultServerAddress;
  if (p.has("deadline")) {
    SEMMAP_ASSIGN_OR_RETURN(options.deadline_s, p.getDouble("deadline"));
  }
  if (p.has("tls-ca")) options.tls_ca_file = p.get("tls-ca");
  if (p.has("tls-cert")) options.tls_cert_file = p.get("tls-cert");
  if (p.has("tls-key")) options.tls_key_file = p.get("tls-key");
  SEMMAP_ASSIGN_OR_RETURN(options.token,
                          client::resolveToken(p.has("token-file") ? p.get("token-file") : ""));
  SEMMAP_RETURN_IF_ERROR(options.validate());
  return options;
}

/// Connects to --server and waits until the channel is ready, so a wrong
/// address fails in seconds with kUnavailable instead of at the first call.
inline Result<std::unique_ptr<client::MappingClient>> connectFromArgs(const ArgParser& p) {
  SEMMAP_ASSIGN_OR_RETURN(const client::ClientOptions options, clientOptionsFromArgs(p));
  SEMMAP_ASSIGN_OR_RETURN(std::unique_ptr<client::MappingClient> c,
                          client::MappingClient::connect(options));
  SEMMAP_RETURN_IF_ERROR(c->waitForReady(std::min(kDefaultConnectTimeoutS, options.deadline_s)));
  return c;
}

/// The host part of a gRPC target ("127.0.0.1:50051", "[::1]:5", "ipv4:…",
/// "dns:///localhost:5"); empty for unix sockets.
inline std::string hostOfAddress(std::string_view address) {
  for (std::string_view prefix : {"dns:///", "dns:", "ipv4:", "ipv6:"}) {
    if (address.starts_with(prefix)) {
      address.remove_prefix(prefix.size());
      break;
    }
  }
  if (address.starts_with("[")) {
    const auto close = address.find(']');
    return std::string(
        address.substr(1, close == std::string_view::npos ? std::string_view::npos : close - 1));
  }
  const auto colon = address.rfind(':');
  // More than one ':' without brackets is a bare IPv6 address.
  if (colon != std::string_view::npos && address.find(':') == colon)
    return std::string(address.substr(0, colon));
  return std::string(address);
}

/// True for loopback targets only: 127.0.0.0/8, ::1, localhost and unix
/// domain sockets. The load test refuses anything else so that it can never
/// be pointed at somebody else's machine by mistake.
inline bool isLoopbackAddress(std::string_view address) {
  if (address.starts_with("unix:") || address.starts_with("unix-abstract:")) return true;
  const std::string host = hostOfAddress(address);
  if (host == "localhost" || host == "::1" || host == "0:0:0:0:0:0:0:1") return true;
  // Dotted quad 127.a.b.c with each part 0..255.
  const std::vector<std::string> parts = split(host, '.');
  if (parts.size() != 4 || parts[0] != "127") return false;
  for (const std::string& part : parts) {
    if (part.empty() || part.size() > 3) return false;
    for (char c : part) {
      if (c < '0' || c > '9') return false;
    }
    if (std::stoi(part) > 255) return false;
  }
  return true;
}

inline Result<v1::LabellingForm> parseLabellingForm(const std::string& text) {
  if (text == "none") return v1::LABELLING_NONE;
  if (text == "argmax") return v1::LABELLING_ARGMAX;
  if (text == "quantised" || text == "quantized") return v1::LABELLING_QUANTISED;
  if (text == "float") return v1::LABELLING_FLOAT;
  return invalidArgumentError("--labelling: '" + text +
                              "' is not none, argmax, quantised or float");
}

/// "raw" (RGB8 + uint16 mm, the fastest on loopback), "png" (PNG colour +
/// 16-bit PNG depth, about 3x smaller) or "jpeg" (JPEG colour + PNG depth).
inline Result<client::FrameEncoding> parseFrameEncoding(const std::string& text) {
  client::FrameEncoding e;
  if (text == "raw") return e;
  if (text == "png") {
    e.color = v1::ColorImage::PNG;
    e.depth = v1::DepthImage::PNG_U16;
    return e;
  }
  if (text == "jpeg") {
    e.color = v1::ColorImage::JPEG;
    e.depth = v1::DepthImage::PNG_U16;
    return e;
  }
  return invalidArgumentError("--encoding: '" + text + "' is not raw, png or jpeg");
}

/// "x,y,z" in metres.
inline Result<Eigen::Vector3d> parseVec3(const std::string& text, const std::string& what) {
  const std::vector<std::string> parts = split(text, ',');
  if (parts.size() != 3) return invalidArgumentError(what + ": '" + text + "' is not x,y,z");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    SEMMAP_ASSIGN_OR_RETURN(v[i], parseDouble(trim(parts[static_cast<std::size_t>(i)]), what));
  }
  return v;
}

/// The name of a canonical code number as it appears in FrameAck.code.
inline std::string codeName(std::int32_t code) {
  return std::string(toString(convert::codeFromProto(code)));
}

/// The q-quantile (0..1) of `values` by linear interpolation between
/// closest ranks; NaN when empty. Sorts `values`.
inline double quantile(std::vector<double>& values, double q) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const auto hi = std::min(lo + 1, values.size() - 1);
  const double t = pos - static_cast<double>(lo);
  return values[lo] * (1.0 - t) + values[hi] * t;
}

/// Upper-bound estimate of a quantile from one of the server's latency
/// histograms (bucket counts, the last for +inf); NaN when empty.
inline double histogramQuantile(const v1::LatencyHistogram& h, double q) {
  if (h.count() == 0) return std::nan("");
  const double target = q * static_cast<double>(h.count());
  double seen = 0;
  for (int i = 0; i < h.counts_size(); ++i) {
    seen += static_cast<double>(h.counts(i));
    if (seen >= target) {
      return i < h.upper_bounds_ms_size() ? h.upper_bounds_ms(i)
                                          : std::numeric_limits<double>::infinity();
    }
  }
  return std::numeric_limits<double>::infinity();
}

/// A finite number as JSON, null otherwise.
inline std::string jsonNumber(double v, int precision = 6) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
  return buf;
}

inline std::string formatBytes(std::uint64_t bytes) {
  char buf[32];
  if (bytes >= (1u << 20)) {
    std::snprintf(buf, sizeof(buf), "%.1f MiB", static_cast<double>(bytes) / (1 << 20));
  } else if (bytes >= 1024) {
    std::snprintf(buf, sizeof(buf), "%.1f KiB", static_cast<double>(bytes) / 1024);
  } else {
    std::snprintf(buf, sizeof(buf), "%llu B", static_cast<unsigned long long>(bytes));
  }
  return buf;
}

/// Declares the options a new session takes: --stride (the labeller's
/// label_stride), --up/--floor-height (forest_cli.h) and the map options
/// (map_options_cli.h).
inline void addSessionOptions(ArgParser& p) {
  p.option("stride", "K", "label every K-th pixel in x and y and interpolate (1..16)", "1");
  addFloorOptions(p);
  addMapOptionFlags(p);
}

inline Result<v1::CreateSessionRequest> sessionRequestFromArgs(const ArgParser& p,
                                                               const std::string& model,
                                                               const std::string& session_id) {
  v1::CreateSessionRequest r;
  r.set_model(model);
  r.set_session_id(session_id);
  SEMMAP_ASSIGN_OR_RETURN(const int stride, p.getInt("stride"));
  if (stride < 1 || stride > 16)
    return invalidArgumentError("--stride: " + p.get("stride") + " is not in 1..16");
  r.set_label_stride(static_cast<std::uint32_t>(stride));
  SEMMAP_ASSIGN_OR_RETURN(const FloorOptions floor, readFloorOptions(p));
  convert::floorToProto(floor, r.mutable_floor());
  SEMMAP_ASSIGN_OR_RETURN(*r.mutable_map_options(), mapOptionsFromArgs(p));
  return r;
}

/// The model to use when --model is not given: the only one the server has.
inline Result<std::string> defaultModel(client::MappingClient& c) {
  SEMMAP_ASSIGN_OR_RETURN(const std::vector<v1::ModelInfo> models, c.listModels());
  if (models.size() == 1) return models[0].name();
  if (models.empty())
    return failedPreconditionError(
        "the server has no models loaded (see semmap-server --model-dir)");
  std::string names;
  for (const auto& m : models) names += (names.empty() ? "" : ", ") + m.name();
  return invalidArgumentError("--model: the server has several models (" + names + "); name one");
}

}  // namespace semmap::cli
