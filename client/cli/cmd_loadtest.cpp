// `semmap loadtest`: N concurrent streaming sessions against a semmap-server
// on this machine, with optional batch-labelling and query traffic; reports
// sustained throughput, latency quantiles per call type, errors by code and
// the server's memory.
//
// Bounded on purpose: loopback targets only (the service has no
// authentication and a load test must never hit somebody else's machine),
// at most kMaxSessions sessions, kMaxDurationS seconds, kMaxRateHz per
// stream. Frames are read (or rendered) and encoded once before the clock
// starts and cycled, so the client's own cost is a memcpy per frame and
// what is measured is the server: decoding, labelling, fusion, replies.
//
// Frame latency = acknowledgement received − request handed to gRPC, which
// includes wire time, queueing in the server, labelling and fusion. Each
// stream keeps at most --inflight frames unacknowledged (closed loop), so at
// full speed the latency is the server's and not that of a queue the client
// filled; when the server cannot keep the rate, frames go out late and the
// shortfall shows in frames/s.
// Only calls started after the warm-up and before the end count.
//
// --resume is for runs through a proxy in front of replicas
// (docs/operations.md): a stream cut by a transport failure (its replica
// killed, drained or stalled) asks its session where it is and goes on from
// the last fused frame, as a robot's client would; every frame carries a
// session-wide sequence, so the server acknowledges a resent frame it
// already fused as a duplicate. At the end each session's last fused
// sequence is compared with the highest one acknowledged: an acknowledged
// frame missing from its session is "lost" and fails the run.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "cli/forest_cli.h"
#include "cli/remote_cli.h"
#include "semmap/core/timer.h"
#include "semmap/eval/segmentation_metrics.h"
#include "semmap/synth/sequence.h"

namespace semmap::cli {
namespace {

constexpr const char* kCmd = "loadtest";
constexpr int kMaxSessions = 64;
constexpr double kMaxDurationS = 600.0;
constexpr double kMaxRateHz = 240.0;
constexpr int kMaxBatchClients = 8;
constexpr double kMaxQueryRateHz = 200.0;
constexpr int kDefaultPreloadFrames = 30;
/// How often a sender waiting for acks checks that its stream still lives.
constexpr std::chrono::milliseconds kEndPoll{50};

using Clock = std::chrono::steady_clock;

/// One finished call (or frame) of one kind.
struct Sample {
  double start_s = 0;  ///< since the load test's t0
  double latency_ms = 0;
  std::int32_t code = 0;
  /// Frames only: the server's own account of the frame (its StageTimings),
  /// so a report can say where the latency went.
  double queue_ms = 0, decode_ms = 0, label_ms = 0, fuse_ms = 0, server_total_ms = 0;
};

class SampleLog {
 public:
  void add(const Sample& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    samples_.push_back(s);
  }
  std::vector<Sample> window(double from_s, double to_s) const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<Sample> out;
    for (const Sample& s : samples_) {
      if (s.start_s >= from_s && s.start_s < to_s) out.push_back(s);
    }
    return out;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<Sample> samples_;
};

struct Summary {
  std::string kind;
  std::size_t count = 0, ok = 0;
  double per_s = 0, p50 = 0, p95 = 0, p99 = 0, max = 0;
  std::map<std::string, std::size_t> errors;
  double units_per_s = 0;  ///< frames per second (batch: frames inside the calls)
};

Summary summarize(const std::string& kind, const std::vector<Sample>& samples, double window_s,
                  double units_per_call = 1.0) {
  Summary s;
  s.kind = kind;
  s.count = samples.size();
  std::vector<double> ok_latency;
  for (const Sample& x : samples) {
    if (x.code == 0) {
      ++s.ok;
      ok_latency.push_back(x.latency_ms);
    } else {
      ++s.errors[codeName(x.code)];
    }
  }
  s.per_s = static_cast<double>(s.ok) / window_s;
  s.units_per_s = s.per_s * units_per_call;
  s.p50 = quantile(ok_latency, 0.50);
  s.p95 = quantile(ok_latency, 0.95);
  s.p99 = quantile(ok_latency, 0.99);
  s.max = ok_latency.empty() ? std::nan("") : ok_latency.back();
  return s;
}

struct Config {
  int sessions = 1;
  double rate_hz = 30;
  double duration_s = 10;
  double warmup_s = 2;
  std::string model;
  int stride = 1;
  int batch_clients = 0;
  int batch_frames = 4;
  double query_hz = 0;
  std::string query_class;
  v1::LabellingForm labelling = v1::LABELLING_NONE;
  int max_inflight = 2;
  int preload = kDefaultPreloadFrames;  ///< distinct frames cycled
  bool resume = false;                  ///< --resume: streams go on after a failover
};

/// A stream's end that a client retries through a proxy: the replica went
/// away (UNAVAILABLE), the proxy reset the stream (UNKNOWN "Stream removed",
/// CANCELLED) or a restoring owner was slow (DEADLINE_EXCEEDED).
bool isTransportFailure(StatusCode code) {
  return code == StatusCode::kUnavailable || code == StatusCode::kUnknown ||
         code == StatusCode::kCancelled || code == StatusCode::kDeadlineExceeded;
}

Result<std::vector<RgbdFrame>> loadFrames(const ArgParser& p, int preload) {
  std::vector<RgbdFrame> frames;
  if (p.has("data")) {
    SEMMAP_ASSIGN_OR_RETURN(auto sources, openDatasets(p));
    const FrameSource& source = *sources[0];
    if (!source.hasPoses())
      return invalidArgumentError("--data " + source.path() + ": frames have no poses");
    const std::size_t n = std::min<std::size_t>(source.size(), static_cast<std::size_t>(preload));
    // Evenly spaced, so the cycled frames cover the sequence's views.
    for (std::size_t k = 0; k < n; ++k) {
      SEMMAP_ASSIGN_OR_RETURN(RgbdFrame f, source.read(k * source.size() / n));
      frames.push_back(std::move(f));
    }
    return frames;
  }
  // No data: a synthetic tabletop orbit at Kinect size.
  synth::SequenceOptions options;
  const std::vector<std::string> size = split(p.get("synth-size"), 'x');
  if (size.size() != 2)
    return invalidArgumentError("--synth-size: '" + p.get("synth-size") + "' is not WxH");
  SEMMAP_ASSIGN_OR_RETURN(const long long w, parseInt(size[0], "--synth-size"));
  SEMMAP_ASSIGN_OR_RETURN(const long long h, parseInt(size[1], "--synth-size"));
  options.width_px = static_cast<int>(w);
  options.height_px = static_cast<int>(h);
  options.trajectory.num_frames = preload;
  SEMMAP_ASSIGN_OR_RETURN(synth::SyntheticSequence sequence, synth::makeSequence(options, 1));
  return synth::renderAll(sequence);
}

void addLoadtestFlags(ArgParser& p) {
  addServerOptions(p);
  p.option("sessions", "N",
           "concurrent streaming sessions (1.." + std::to_string(kMaxSessions) + ")", "1");
  p.option("rate", "HZ", "frames per second per stream; 0 = as fast as the server acknowledges",
           "30");
  p.option("duration", "S",
           "measured seconds (after the warm-up), at most " + std::to_string(int(kMaxDurationS)),
           "10");
  p.option("warmup", "S", "seconds of load before measuring", "2");
  addDatasetOptions(p);
  p.option("preload", "N", "distinct frames read from --data (evenly spaced) and cycled",
           std::to_string(kDefaultPreloadFrames));
  p.option("synth-size", "WxH", "without --data: size of the synthetic frames", "640x480");
  p.option("model", "NAME", "model of the sessions and batches (default: the server's only model)");
  p.option("stride", "K", "label stride of the sessions (1..16)", "1");
  p.option("voxel-size", "M", "voxel size of the sessions' maps (default: the server's)");
  p.option("labelling", "FORM", "labelling returned per streamed frame: none, argmax, quantised",
           "none");
  p.option("inflight", "W",
           "unacknowledged frames per stream before the sender waits (closed loop; 1..16), so "
           "latency measures the server and not a queue the client filled",
           "2");
  p.option("encoding", "ENC", "frame encoding: raw, png or jpeg", "raw");
  p.option("batch", "N",
           "concurrent LabelBatch clients (0.." + std::to_string(kMaxBatchClients) + ")", "0");
  p.option("batch-frames", "F", "frames per LabelBatch call", "4");
  p.option("queries", "HZ", "QueryObjects calls per second, round robin over the sessions", "0");
  p.option("query-class", "NAME", "class the queries ask for (default: the model's class 1)");
  p.flag("resume",
         "after a stream's transport failure (a replica behind a proxy killed or drained) ask the "
         "session where it is and go on from its last fused frame; at the end check that no "
         "acknowledged frame is missing from its session");
  p.option("json", "FILE", "also write the results as JSON");
}

/// The load's shape from the flags; an error names the flag and its range
/// (a usage error: the caller exits with kExitUsage).
Result<Config> configFromArgs(const ArgParser& p) {
  Config cfg;
  auto v = p.getInt("sessions");
  if (!v.isOk() || *v < 1 || *v > kMaxSessions)
    return invalidArgumentError("--sessions: must be in 1.." + std::to_string(kMaxSessions));
  cfg.sessions = *v;
  auto r = p.getDouble("rate");
  if (!r.isOk() || !(*r >= 0) || *r > kMaxRateHz)
    return invalidArgumentError("--rate: must be in 0..240 Hz");
  cfg.rate_hz = *r;
  auto d = p.getDouble("duration");
  if (!d.isOk() || !(*d > 0) || *d > kMaxDurationS)
    return invalidArgumentError("--duration: must be in (0, 600] s");
  cfg.duration_s = *d;
  auto w = p.getDouble("warmup");
  if (!w.isOk() || !(*w >= 0) || *w > 60)
    return invalidArgumentError("--warmup: must be in 0..60 s");
  cfg.warmup_s = *w;
  auto s = p.getInt("stride");
  if (!s.isOk() || *s < 1 || *s > 16) return invalidArgumentError("--stride: must be in 1..16");
  cfg.stride = *s;
  auto b = p.getInt("batch");
  if (!b.isOk() || *b < 0 || *b > kMaxBatchClients)
    return invalidArgumentError("--batch: must be in 0..8");
  cfg.batch_clients = *b;
  auto bf = p.getInt("batch-frames");
  if (!bf.isOk() || *bf < 1 || *bf > 64)
    return invalidArgumentError("--batch-frames: must be in 1..64");
  cfg.batch_frames = *bf;
  auto q = p.getDouble("queries");
  if (!q.isOk() || !(*q >= 0) || *q > kMaxQueryRateHz)
    return invalidArgumentError("--queries: must be in 0..200 Hz");
  cfg.query_hz = *q;
  auto l = parseLabellingForm(p.get("labelling"));
  if (!l.isOk() || *l == v1::LABELLING_FLOAT)
    return invalidArgumentError("--labelling: none, argmax or quantised");
  cfg.labelling = *l;
  auto inflight = p.getInt("inflight");
  if (!inflight.isOk() || *inflight < 1 || *inflight > 16)
    return invalidArgumentError("--inflight: must be in 1..16");
  cfg.max_inflight = *inflight;
  auto preload = p.getInt("preload");
  if (!preload.isOk() || *preload < 1 || *preload > 300)
    return invalidArgumentError("--preload: must be in 1..300");
  cfg.preload = *preload;
  cfg.resume = p.flagSet("resume");
  return cfg;
}

/// --model (default: the server's only model) and --query-class (default:
/// the model's class 1).
Status resolveModelAndQueryClass(client::MappingClient& client, const ArgParser& p, Config& cfg) {
  cfg.model = p.get("model");
  if (cfg.model.empty()) {
    SEMMAP_ASSIGN_OR_RETURN(cfg.model, defaultModel(client));
  }
  cfg.query_class = p.get("query-class");
  if (!cfg.query_class.empty()) return okStatus();
  SEMMAP_ASSIGN_OR_RETURN(const auto models, client.listModels());
  for (const auto& m : models) {
    if (m.name() == cfg.model && m.classes_size() > 1) cfg.query_class = m.classes(1).name();
  }
  return okStatus();
}

/// The frames every stream cycles, read and encoded once before the clock.
struct PreparedFrames {
  std::vector<v1::FrameRequest> requests;
  int width = 0, height = 0;
  std::string source_name;
};

Result<PreparedFrames> prepareFrames(const ArgParser& p, const Config& cfg,
                                     client::FrameEncoding encoding) {
  SEMMAP_ASSIGN_OR_RETURN(const std::vector<RgbdFrame> frames, loadFrames(p, cfg.preload));
  if (frames.empty()) return invalidArgumentError("no frames to send");
  PreparedFrames out;
  for (const RgbdFrame& frame : frames) {
    auto r = client::makeFrameRequest(frame, 0, cfg.labelling, encoding);
    if (!r.isOk()) return r.status().withContext(frame.name);
    out.requests.push_back(std::move(*r));
  }
  out.width = frames[0].width();
  out.height = frames[0].height();
  out.source_name = p.has("data") ? p.get("data") : "synthetic tabletop";
  return out;
}

/// The sessions, created before the clock starts; on failure the ones
/// already made are closed.
Result<std::vector<std::string>> createSessions(client::MappingClient& client, const ArgParser& p,
                                                const Config& cfg) {
  std::vector<std::string> session_ids;
  for (int s = 0; s < cfg.sessions; ++s) {
    SEMMAP_ASSIGN_OR_RETURN(const v1::CreateSessionRequest request,
                            sessionRequestFromArgs(p, cfg.model, ""));
    auto info = client.createSession(request);
    if (!info.isOk()) {
      for (const auto& id : session_ids) (void)client.closeSession(id);
      return info.status().withContext("creating session " + std::to_string(s + 1));
    }
    session_ids.push_back(info->session_id());
  }
  return session_ids;
}

/// One session's account of its acknowledged frames, for --resume. Written
/// by its sender thread and its stream's reader thread.
struct SessionProgress {
  std::atomic<std::uint64_t> max_acked{0};   ///< highest session sequence acknowledged OK
  std::atomic<std::uint64_t> lost{0};        ///< acknowledged, then missing from the session
  std::atomic<int> resumes{0};               ///< streams opened again after a failure
  std::atomic<std::uint64_t> duplicates{0};  ///< resent frames the session already had

  void noteAcknowledged(std::uint64_t session_sequence) {
    std::uint64_t m = max_acked.load();
    while (session_sequence > m && !max_acked.compare_exchange_weak(m, session_sequence)) {}
  }
  /// The session's owner says its last fused frame is `fused`: every
  /// acknowledged frame above it was lost.
  void noteFused(std::uint64_t fused) {
    const std::uint64_t m = max_acked.load();
    if (fused < m) lost += m - fused;
  }
};

/// One run of the load: the streams, batch clients and query loop, each on
/// its own thread from t0 to t_end, logging their calls.
class LoadRun {
 public:
  LoadRun(client::MappingClient& client, const Config& cfg, const PreparedFrames& frames,
          const std::vector<std::string>& session_ids)
      : client_(client),
        cfg_(cfg),
        requests_(frames.requests),
        session_ids_(session_ids),
        total_s_(cfg.warmup_s + cfg.duration_s),
        t0_(Clock::now()),
        t_end_(t0_ + std::chrono::microseconds(static_cast<long long>(total_s_ * 1e6))) {
    for (int s = 0; s < cfg.sessions; ++s) {
      per_session.push_back(std::make_unique<SampleLog>());
      progress_.push_back(std::make_unique<SessionProgress>());
    }
  }

  /// Runs every thread to t_end, with a live progress line on a terminal.
  void run() {
    std::vector<std::thread> threads;
    for (int s = 0; s < cfg_.sessions; ++s) threads.emplace_back([this, s] { streamSession(s); });
    for (int b = 0; b < cfg_.batch_clients; ++b)
      threads.emplace_back([this, b] { batchClient(b); });
    if (cfg_.query_hz > 0) threads.emplace_back([this] { queryLoop(); });
    const bool live = isatty(fileno(stderr));
    while (Clock::now() < t_end_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      if (live) {
        const double t = since(Clock::now());
        const auto done = frame_log.window(0, 1e9).size();
        std::fprintf(stderr, "\r[loadtest] %5.1f/%.0f s  %zu frames acknowledged (%.1f/s)%s ", t,
                     total_s_, done, static_cast<double>(done) / std::max(t, 1e-3),
                     t < cfg_.warmup_s ? "  warming up" : "");
      }
    }
    for (auto& t : threads) t.join();
    if (live) std::fputc('\n', stderr);
  }

  double totalS() const { return total_s_; }

  /// --resume, after the run: each session's last fused frame against the
  /// highest one acknowledged (asked for up to `budget_s`, since a session
  /// whose replica just died answers only once its new owner restored it).
  /// Fails when a session did not answer.
  Status checkAcknowledged(double budget_s) {
    const auto deadline =
        Clock::now() + std::chrono::microseconds(static_cast<long long>(budget_s * 1e6));
    for (int s = 0; s < cfg_.sessions; ++s) {
      const std::string& id = session_ids_[static_cast<std::size_t>(s)];
      for (;;) {
        auto info = client_.getSession(id);
        if (info.isOk()) {
          progress_[static_cast<std::size_t>(s)]->noteFused(info->last_sequence());
          break;
        }
        if (!isTransportFailure(info.status().code()) || Clock::now() >= deadline)
          return info.status().withContext("checking session " + id);
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
    return okStatus();
  }

  struct ResumeTotals {
    std::uint64_t resumes = 0, duplicates = 0, lost = 0;
  };
  ResumeTotals resumeTotals() const {
    ResumeTotals t;
    for (const auto& p : progress_) {
      t.resumes += static_cast<std::uint64_t>(p->resumes.load());
      t.duplicates += p->duplicates.load();
      t.lost += p->lost.load();
    }
    return t;
  }

  SampleLog frame_log, batch_log, query_log, stream_calls;
  std::vector<std::unique_ptr<SampleLog>> per_session;

 private:
  double since(Clock::time_point t) const { return std::chrono::duration<double>(t - t0_).count(); }

  /// Session s's stream: frames at the rate (staggered over one period
  /// between sessions), at most --inflight unacknowledged. With --resume a
  /// stream that ends in a transport failure is opened again after asking
  /// the session for its last fused frame, until t_end.
  void streamSession(int s) {
    SessionProgress& progress = *progress_[static_cast<std::size_t>(s)];
    std::uint64_t seq = 0;  // frames sent over all of the session's streams
    std::uint64_t next_session_sequence = 1;
    for (bool resuming = false;; resuming = true) {
      if (resuming) {
        const auto asked_at = Clock::now();
        const Result<std::uint64_t> fused = lastFusedSequence(s);
        if (!fused.isOk()) {
          // A session its new owner cannot take (its session limit, say)
          // is an error of the run; the run ending while it was away is not.
          if (fused.status().code() != StatusCode::kDeadlineExceeded)
            stream_calls.add(
                {since(asked_at), msSince(asked_at), convert::codeToProto(fused.status().code())});
          return;
        }
        progress.noteFused(*fused);
        next_session_sequence = *fused + 1;
      }
      const auto call_start = Clock::now();
      const Status status = streamOnce(s, seq, next_session_sequence, resuming);
      const bool resumable = cfg_.resume && !status.isOk() && isTransportFailure(status.code()) &&
                             Clock::now() < t_end_;
      if (!resumable) {
        stream_calls.add(
            {since(call_start), msSince(call_start), convert::codeToProto(status.code())});
        return;
      }
      ++progress.resumes;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  /// One stream of session s from frame `seq` (session sequence
  /// `next_session_sequence` when --resume) until t_end or a failure; both
  /// counters advance by the frames sent.
  Status streamOnce(int s, std::uint64_t& seq, std::uint64_t& next_session_sequence, bool resumed) {
    SessionProgress& progress = *progress_[static_cast<std::size_t>(s)];
    // Send times by sequence number; the ack callback runs on the
    // stream's reader thread.
    std::mutex mutex;
    std::condition_variable acked;
    std::map<std::uint64_t, Clock::time_point> in_flight;
    auto on_ack = [&](const v1::FrameAck& ack) {
      const auto now = Clock::now();
      Clock::time_point sent;
      {
        std::lock_guard<std::mutex> lock(mutex);
        auto it = in_flight.find(ack.sequence());
        if (it == in_flight.end()) return;
        sent = it->second;
        in_flight.erase(it);
      }
      acked.notify_all();
      if (ack.code() == 0 && ack.duplicate()) {
        ++progress.duplicates;  // resent after a resume, fused before: not a new frame
        return;
      }
      if (ack.code() == 0) progress.noteAcknowledged(ack.session_sequence());
      Sample sample{since(sent), std::chrono::duration<double, std::milli>(now - sent).count(),
                    ack.code()};
      sample.queue_ms = ack.timings().queue_ms();
      sample.decode_ms = ack.timings().decode_ms();
      sample.label_ms = ack.timings().label_ms();
      sample.fuse_ms = ack.timings().fuse_ms();
      sample.server_total_ms = ack.timings().total_ms();
      frame_log.add(sample);
      per_session[static_cast<std::size_t>(s)]->add(sample);
    };
    auto stream = client_.openStream(on_ack, session_ids_[static_cast<std::size_t>(s)]);
    if (!stream.isOk()) return stream.status();
    // Streams start staggered over one frame period so they do not all
    // hit the server in the same millisecond; a resumed one starts now.
    const double period_s = cfg_.rate_hz > 0 ? 1.0 / cfg_.rate_hz : 0.0;
    const auto first = resumed ? Clock::now()
                               : t0_ + std::chrono::microseconds(static_cast<long long>(
                                           1e6 * period_s * s / cfg_.sessions));
    for (std::uint64_t k = 0;; ++k, ++seq) {
      const auto due =
          first + std::chrono::microseconds(static_cast<long long>(1e6 * period_s * k));
      if (due >= t_end_ || Clock::now() >= t_end_) break;
      std::this_thread::sleep_until(due);
      {
        std::unique_lock<std::mutex> lock(mutex);
        // Closed loop: with --inflight frames out, wait for an
        // acknowledgement; give up at the end of the run, or when the
        // stream ended (its acks will never come: a replica died).
        const auto room = [&] {
          return in_flight.size() < static_cast<std::size_t>(cfg_.max_inflight);
        };
        bool gave_up = false;
        while (!acked.wait_until(lock, std::min(t_end_, Clock::now() + kEndPoll), room)) {
          if (Clock::now() >= t_end_ || (*stream)->ended()) {
            gave_up = true;
            break;
          }
        }
        if (gave_up) break;
        in_flight[seq] = Clock::now();
      }
      v1::FrameRequest request = frameRequest(s, seq, k == 0);
      if (cfg_.resume) request.set_session_sequence(next_session_sequence++);
      if (!(*stream)->write(request).isOk()) break;
    }
    return (*stream)->finish();
  }

  /// The last fused session sequence of session s, asked until it answers
  /// (a new owner restores the session on this call) or the run ends
  /// (kDeadlineExceeded); any other failure is returned as it is.
  Result<std::uint64_t> lastFusedSequence(int s) {
    while (Clock::now() < t_end_) {
      auto info = client_.getSession(session_ids_[static_cast<std::size_t>(s)]);
      if (info.isOk()) return info->last_sequence();
      if (!isTransportFailure(info.status().code())) return info.status();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return Status(StatusCode::kDeadlineExceeded, "the run ended before the session answered");
  }

  /// Frame `seq` of session s; the first frame of each stream binds it to
  /// the session, later ones may leave the session empty.
  v1::FrameRequest frameRequest(int s, std::uint64_t seq, bool first_of_stream) const {
    const v1::FrameRequest& base =
        requests_[(seq + static_cast<std::uint64_t>(s)) % requests_.size()];
    if (first_of_stream) {
      v1::FrameRequest first_request = base;
      first_request.set_session_id(session_ids_[static_cast<std::size_t>(s)]);
      first_request.set_sequence(seq);
      return first_request;
    }
    v1::FrameRequest r;
    r.set_sequence(seq);
    r.set_labelling(base.labelling());
    *r.mutable_frame() = base.frame();
    return r;
  }

  /// Batch client b: LabelBatch calls back to back until t_end.
  void batchClient(int b) {
    v1::LabelBatchRequest request;
    request.set_model(cfg_.model);
    request.set_labelling(v1::LABELLING_ARGMAX);
    for (int k = 0; k < cfg_.batch_frames; ++k) {
      *request.add_frames() =
          requests_[static_cast<std::size_t>(b * cfg_.batch_frames + k) % requests_.size()].frame();
    }
    while (Clock::now() < t_end_) {
      const auto start = Clock::now();
      auto results = client_.labelBatch(request);
      std::int32_t code = convert::codeToProto(results.status().code());
      if (results.isOk()) {
        for (const auto& r : *results) {
          if (r.code() != 0) code = r.code();
        }
      }
      batch_log.add({since(start), msSince(start), code});
    }
  }

  /// QueryObjects at --queries Hz, round robin over the sessions.
  void queryLoop() {
    for (std::uint64_t k = 0;; ++k) {
      const auto due = t0_ + std::chrono::microseconds(static_cast<long long>(
                                 1e6 * static_cast<double>(k) / cfg_.query_hz));
      if (due >= t_end_) break;
      std::this_thread::sleep_until(due);
      v1::QueryObjectsRequest q;
      q.set_session_id(session_ids_[k % session_ids_.size()]);
      q.mutable_by_class()->set_class_name(cfg_.query_class);
      const auto start = Clock::now();
      auto r = client_.queryObjects(q);
      query_log.add({since(start), msSince(start), convert::codeToProto(r.status().code())});
    }
  }

  client::MappingClient& client_;
  const Config& cfg_;
  const std::vector<v1::FrameRequest>& requests_;
  const std::vector<std::string>& session_ids_;
  std::vector<std::unique_ptr<SessionProgress>> progress_;
  const double total_s_;
  const Clock::time_point t0_;
  const Clock::time_point t_end_;
};

/// What a run measured, inside the window after the warm-up.
struct LoadReport {
  std::vector<Summary> rows;  ///< frame, then batch call and query when run
  /// Server stages per frame: name -> (p50, p99) ms.
  std::vector<std::pair<std::string, std::pair<double, double>>> stages;
  std::vector<double> session_fps;
  std::map<std::string, std::size_t> all_errors;  ///< "kind CODE" -> count
  LoadRun::ResumeTotals resume;                   ///< --resume only
  bool resume_checked = false;  ///< --resume: every session answered the final check
};

LoadReport summarizeRun(const LoadRun& run, const Config& cfg) {
  const double from = cfg.warmup_s, to = run.totalS(), window = cfg.duration_s;
  LoadReport report;
  report.rows.push_back(summarize("frame", run.frame_log.window(from, to), window));
  if (cfg.batch_clients > 0) {
    report.rows.push_back(
        summarize("batch call", run.batch_log.window(from, to), window, cfg.batch_frames));
  }
  if (cfg.query_hz > 0)
    report.rows.push_back(summarize("query", run.query_log.window(from, to), window));
  for (const auto& log : run.per_session) {
    std::size_t ok = 0;
    for (const Sample& s : log->window(from, to)) ok += s.code == 0 ? 1 : 0;
    report.session_fps.push_back(static_cast<double>(ok) / window);
  }
  for (const Sample& s : run.stream_calls.window(-1, 1e9)) {
    if (s.code != 0) ++report.all_errors[codeName(s.code)];
  }
  for (const Summary& r : report.rows) {
    for (const auto& [code, n] : r.errors) report.all_errors[r.kind + " " + code] += n;
  }
  // Where a frame's time went, by the server's clock: what is left of the
  // client's latency beyond the server's total is the wire and gRPC.
  struct StageRow {
    const char* name;
    double Sample::*field;
  };
  const StageRow stage_rows[] = {{"queue", &Sample::queue_ms},
                                 {"decode", &Sample::decode_ms},
                                 {"label", &Sample::label_ms},
                                 {"fuse", &Sample::fuse_ms},
                                 {"total", &Sample::server_total_ms}};
  const std::vector<Sample> frames_ok = run.frame_log.window(from, to);
  for (const StageRow& row : stage_rows) {
    std::vector<double> v;
    for (const Sample& x : frames_ok) {
      if (x.code == 0) v.push_back(x.*(row.field));
    }
    if (v.empty()) break;
    const double p50 = quantile(v, 0.5), p99 = quantile(v, 0.99);
    report.stages.push_back({row.name, {p50, p99}});
  }
  return report;
}

/// The server's memory after the run: in total and of the largest test
/// session.
struct ServerMemory {
  Result<v1::Stats> stats = internalError("not asked");
  std::uint64_t max_session_bytes = 0;
};

ServerMemory serverMemory(client::MappingClient& client,
                          const std::vector<std::string>& session_ids) {
  ServerMemory out;
  out.stats = client.getStats();
  if (!out.stats.isOk()) return out;
  for (const auto& ss : out.stats->session_stats()) {
    for (const auto& id : session_ids) {
      if (ss.session_id() == id)
        out.max_session_bytes = std::max<std::uint64_t>(out.max_session_bytes, ss.memory_bytes());
    }
  }
  return out;
}

void printReport(LoadReport& report, const Config& cfg, const ServerMemory& memory,
                 const Result<v1::Stats>& stats_before) {
  std::printf("\n%-11s %7s %7s %8s %8s %8s %8s %8s\n", "call", "count", "ok", "ok/s", "p50 ms",
              "p95 ms", "p99 ms", "max ms");
  for (const Summary& r : report.rows) {
    std::printf("%-11s %7zu %7zu %8.1f %8.1f %8.1f %8.1f %8.1f\n", r.kind.c_str(), r.count, r.ok,
                r.per_s, r.p50, r.p95, r.p99, r.max);
  }
  if (!report.stages.empty()) {
    std::printf("server stages per frame (p50 / p99 ms):");
    for (const auto& [name, q] : report.stages)
      std::printf("  %s %.1f / %.1f", name.c_str(), q.first, q.second);
    std::printf("\n");
  }
  std::vector<double> fps_sorted = report.session_fps;
  std::printf(
      "\nsustained: %.1f frames/s in total, per session min %.1f / median %.1f / max %.1f "
      "frames/s\n",
      report.rows[0].per_s, *std::min_element(fps_sorted.begin(), fps_sorted.end()),
      quantile(fps_sorted, 0.5), *std::max_element(fps_sorted.begin(), fps_sorted.end()));
  if (cfg.batch_clients > 0)
    std::printf("batch: %.1f frames/s labelled\n", report.rows[1].units_per_s);
  if (report.all_errors.empty()) {
    std::printf("errors: none\n");
  } else {
    std::printf("errors:");
    for (const auto& [code, n] : report.all_errors) std::printf("  %s x%zu", code.c_str(), n);
    std::printf("\n");
  }
  if (cfg.resume) {
    std::printf(
        "resume: %llu stream%s resumed, %llu resent frame%s acknowledged as duplicates, "
        "acknowledged frames lost: %s\n",
        static_cast<unsigned long long>(report.resume.resumes),
        report.resume.resumes == 1 ? "" : "s",
        static_cast<unsigned long long>(report.resume.duplicates),
        report.resume.duplicates == 1 ? "" : "s",
        report.resume_checked ? std::to_string(report.resume.lost).c_str() : "not checked");
  }
  if (memory.stats.isOk()) {
    const std::uint64_t fused_before = stats_before.isOk() ? stats_before->frames_fused() : 0;
    std::printf(
        "server: frames fused +%llu, map memory %s in total, largest test session %s, %u worker "
        "threads\n",
        static_cast<unsigned long long>(memory.stats->frames_fused() - fused_before),
        formatBytes(memory.stats->memory_bytes()).c_str(),
        formatBytes(memory.max_session_bytes).c_str(), memory.stats->worker_threads());
  }
}

std::string reportJson(const LoadReport& report, const Config& cfg, const std::string& address,
                       const PreparedFrames& frames, const ServerMemory& memory) {
  std::string json = "{\"address\": \"" + jsonEscape(address) +
                     "\", \"sessions\": " + std::to_string(cfg.sessions) +
                     ", \"rate_hz\": " + jsonNumber(cfg.rate_hz) +
                     ", \"duration_s\": " + jsonNumber(cfg.duration_s) +
                     ", \"stride\": " + std::to_string(cfg.stride) +
                     ", \"width\": " + std::to_string(frames.width) +
                     ", \"height\": " + std::to_string(frames.height) + ", \"model\": \"" +
                     jsonEscape(cfg.model) + "\", \"calls\": [";
  for (std::size_t i = 0; i < report.rows.size(); ++i) {
    const Summary& r = report.rows[i];
    json += std::string(i ? ", " : "") + "{\"kind\": \"" + r.kind +
            "\", \"count\": " + std::to_string(r.count) + ", \"ok\": " + std::to_string(r.ok) +
            ", \"ok_per_s\": " + jsonNumber(r.per_s) +
            ", \"frames_per_s\": " + jsonNumber(r.units_per_s) +
            ", \"p50_ms\": " + jsonNumber(r.p50) + ", \"p95_ms\": " + jsonNumber(r.p95) +
            ", \"p99_ms\": " + jsonNumber(r.p99) + ", \"max_ms\": " + jsonNumber(r.max) + "}";
  }
  json += "], \"server_stages\": {";
  for (std::size_t i = 0; i < report.stages.size(); ++i) {
    json += std::string(i ? ", " : "") + "\"" + report.stages[i].first +
            "\": {\"p50_ms\": " + jsonNumber(report.stages[i].second.first) +
            ", \"p99_ms\": " + jsonNumber(report.stages[i].second.second) + "}";
  }
  json += "}, \"session_fps\": [";
  for (std::size_t i = 0; i < report.session_fps.size(); ++i)
    json += std::string(i ? ", " : "") + jsonNumber(report.session_fps[i]);
  json += "], \"errors\": {";
  bool first = true;
  for (const auto& [code, n] : report.all_errors) {
    json += std::string(first ? "" : ", ") + "\"" + jsonEscape(code) + "\": " + std::to_string(n);
    first = false;
  }
  json += "}";
  if (cfg.resume) {
    json += ", \"resumed_streams\": " + std::to_string(report.resume.resumes) +
            ", \"duplicate_acks\": " + std::to_string(report.resume.duplicates) +
            ", \"acknowledged_lost\": " +
            (report.resume_checked ? std::to_string(report.resume.lost) : std::string("null"));
  }
  json += ", \"server_memory_bytes\": " +
          std::to_string(memory.stats.isOk() ? memory.stats->memory_bytes() : 0) +
          ", \"max_session_memory_bytes\": " + std::to_string(memory.max_session_bytes) + "}\n";
  return json;
}

void printRunHeader(const ArgParser& p, const Config& cfg, const PreparedFrames& frames) {
  std::printf(
      "loadtest %s: %d session%s x %s, stride %d, %gs (+%gs warm-up), %dx%d frames from %s (%zu "
      "distinct), "
      "encoding %s, labelling %s, model %s%s%s\n",
      p.get("server").c_str(), cfg.sessions, cfg.sessions == 1 ? "" : "s",
      cfg.rate_hz > 0 ? (std::to_string(static_cast<int>(cfg.rate_hz)) + " Hz").c_str()
                      : "full speed",
      cfg.stride, cfg.duration_s, cfg.warmup_s, frames.width, frames.height,
      frames.source_name.c_str(), frames.requests.size(), p.get("encoding").c_str(),
      p.get("labelling").c_str(), cfg.model.c_str(),
      cfg.batch_clients ? (", " + std::to_string(cfg.batch_clients) + " batch clients").c_str()
                        : "",
      cfg.query_hz > 0
          ? (", queries " + std::to_string(static_cast<int>(cfg.query_hz)) + " Hz").c_str()
          : "");
  std::fflush(stdout);
}

int runLoadtest(const std::vector<std::string>& args) {
  ArgParser p("semmap loadtest",
              "Drive a semmap-server on this machine with N concurrent streaming sessions (plus "
              "optional batch and "
              "query traffic) and report throughput, latency quantiles per call type, errors by "
              "code and server "
              "memory. Loopback addresses only.");
  addLoadtestFlags(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;

  const std::string address = p.get("server");
  if (!isLoopbackAddress(address)) {
    std::fprintf(
        stderr,
        "semmap loadtest: refusing non-loopback address '%s' (127.0.0.0/8, ::1, localhost or unix: "
        "only)\n",
        address.c_str());
    return kExitUsage;
  }
  auto cfg = configFromArgs(p);
  if (!cfg.isOk()) {
    reportError(kCmd, cfg.status());
    return kExitUsage;
  }
  auto encoding = parseFrameEncoding(p.get("encoding"));
  if (!encoding.isOk()) return reportError(kCmd, encoding.status());

  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError(kCmd, c.status());
  client::MappingClient& client = **c;
  if (const Status s = resolveModelAndQueryClass(client, p, *cfg); !s.isOk())
    return reportError(kCmd, s);
  std::fprintf(stderr, "loadtest: preparing frames...\n");
  auto frames = prepareFrames(p, *cfg, *encoding);
  if (!frames.isOk()) return reportError(kCmd, frames.status());
  auto session_ids = createSessions(client, p, *cfg);
  if (!session_ids.isOk()) return reportError(kCmd, session_ids.status());
  const auto stats_before = client.getStats();

  LoadRun run(client, *cfg, *frames, *session_ids);
  printRunHeader(p, *cfg, *frames);
  run.run();
  Status checked = okStatus();
  if (cfg->resume) checked = run.checkAcknowledged(30.0);
  const ServerMemory memory = serverMemory(client, *session_ids);
  for (const auto& id : *session_ids) (void)client.closeSession(id);

  LoadReport report = summarizeRun(run, *cfg);
  if (cfg->resume) {
    report.resume = run.resumeTotals();
    report.resume_checked = checked.isOk();
  }
  printReport(report, *cfg, memory, stats_before);
  if (!checked.isOk()) reportError(kCmd, checked);
  if (p.has("json")) {
    const std::string json = reportJson(report, *cfg, address, *frames, memory);
    if (const Status s = writeTextFile(p.get("json"), json); !s.isOk()) return reportError(kCmd, s);
  }
  const bool resume_ok = !cfg->resume || (report.resume_checked && report.resume.lost == 0);
  return report.all_errors.empty() && resume_ok ? kExitOk : kExitFailure;
}

const CommandRegistration kRegistration(
    {"loadtest", "load-test a semmap-server on this machine (loopback only)", &runLoadtest});

}  // namespace
}  // namespace semmap::cli
