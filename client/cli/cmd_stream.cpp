// `semmap stream`: plays a dataset into a session of a semmap-server, in
// real time (--rate) or as fast as the server acknowledges, with a live
// progress line. Optionally saves the returned labellings and, on labelled
// data, evaluates the forest's 2D labels against the fused map's
// back-projection (the thesis's 2D-vs-3D table, SPEC §6) through the
// service.
//
// Frames are read and encoded by a reader thread a few frames ahead, so
// PNG decoding does not eat into the frame period.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "cli/forest_cli.h"
#include "cli/paired_table.h"
#include "cli/remote_cli.h"
#include "semmap/core/timer.h"
#include "semmap/eval/segmentation_metrics.h"

namespace semmap::cli {
namespace {

constexpr const char* kCmd = "stream";
/// Frames read and encoded ahead of the sender.
constexpr std::size_t kReadAhead = 6;
/// At most this many frames are kept for --eval (truth + 2D labels).
constexpr std::size_t kDefaultMaxEvalFrames = 100;

struct PendingFrame {
  std::size_t index = 0;  ///< position in the played sequence
  std::string name;
  v1::FrameRequest request;
  cv::Mat truth;  ///< CV_16UC1, only for evaluated frames
};

/// A flattened view of the --data sources.
struct Playlist {
  std::vector<std::unique_ptr<FrameSource>> sources;
  std::vector<std::pair<std::size_t, std::size_t>> items;  ///< (source, index)
};

/// Checks that the dataset's labels mean the same classes as the model's.
Status checkSameClasses(const ClassTable& data, const ClassTable& model) {
  bool same = data.size() == model.size();
  for (int c = 0; same && c < data.size(); ++c) {
    same = data.find(model.name(static_cast<ClassId>(c))) == static_cast<ClassId>(c);
  }
  if (same) return okStatus();
  auto names = [](const ClassTable& t) {
    std::string s;
    for (int c = 0; c < t.size(); ++c) s += (c ? "," : "") + t.name(static_cast<ClassId>(c));
    return s;
  };
  return invalidArgumentError("--eval: the dataset's classes (" + names(data) +
                              ") are not the model's (" + names(model) + ")");
}

struct Progress {
  std::mutex mutex;
  std::size_t acks = 0;
  std::size_t fused = 0;
  std::size_t duplicates = 0;
  std::map<std::string, std::size_t> errors;  ///< code name -> count
  std::vector<double> latency_ms;
  double label_ms_sum = 0, fuse_ms_sum = 0;
  std::string first_error;
  std::condition_variable acked;
};

void addStreamFlags(ArgParser& p) {
  addServerOptions(p);
  addDatasetOptions(p);
  p.option("session", "ID", "stream into this existing session (with --model: the id to create)");
  p.option("model", "NAME",
           "create a new session labelled by this model (default: the server's only model)");
  addSessionOptions(p);
  p.option("rate", "HZ", "frames per second to play at; 0 = as fast as the server acknowledges",
           "30");
  p.option("labelling", "FORM", "labelling returned per frame: none, argmax, quantised, float",
           "none");
  p.option("encoding", "ENC", "frame encoding on the wire: raw, png or jpeg", "raw");
  p.option("inflight", "W", "unacknowledged frames before the sender waits (1..16)", "4");
  p.option("save-labels", "DIR",
           "write each frame's returned argmax as NAME-label.png (+ classes.txt)");
  p.flag("eval",
         "on labelled data: evaluate 2D labels vs the map's back-projection after the stream");
  p.option("eval-frames", "N", "evaluate at most N evenly spaced frames",
           std::to_string(kDefaultMaxEvalFrames));
  p.option("eval-json", "FILE", "write the 2D and 3D tables as JSON");
  p.flag("resume",
         "continue an interrupted stream of the same --data/--frames into --session: frames "
         "the session already fused (its last sequence) are skipped");
  p.option("sequence-base", "N",
           "frame k of this stream carries session sequence N+k+1 (default: the session's last "
           "sequence, so a new stream never repeats one; 0 with --resume)");
  p.flag("close", "close the session at the end (default: keep it for queries)");
  p.flag("quiet", "no progress line");
}

/// The stream's own flags, checked.
struct StreamSettings {
  double rate_hz = 0;  ///< 0 = as fast as the server acknowledges
  bool eval = false;
  v1::LabellingForm labelling = v1::LABELLING_NONE;
  client::FrameEncoding encoding{};
  int inflight = 1;
  int max_eval_frames = 1;
  std::string labels_dir;  ///< --save-labels, "" = none
};

Result<StreamSettings> streamSettingsFromArgs(const ArgParser& p) {
  StreamSettings s;
  auto rate = p.getDouble("rate");
  if (!rate.isOk() || !(*rate >= 0) || *rate > 1000)
    return invalidArgumentError("--rate: '" + p.get("rate") + "' must be in 0..1000 Hz");
  s.rate_hz = *rate;
  s.eval = p.flagSet("eval");
  s.labels_dir = p.get("save-labels");
  SEMMAP_ASSIGN_OR_RETURN(s.labelling, parseLabellingForm(p.get("labelling")));
  // --eval and --save-labels need the labels back.
  if ((s.eval || p.has("save-labels")) && s.labelling == v1::LABELLING_NONE)
    s.labelling = v1::LABELLING_ARGMAX;
  SEMMAP_ASSIGN_OR_RETURN(s.encoding, parseFrameEncoding(p.get("encoding")));
  auto inflight = p.getInt("inflight");
  if (!inflight.isOk() || *inflight < 1 || *inflight > 16)
    return invalidArgumentError("--inflight: '" + p.get("inflight") + "' must be in 1..16");
  s.inflight = *inflight;
  auto max_eval = p.getInt("eval-frames");
  if (!max_eval.isOk() || *max_eval < 1)
    return invalidArgumentError("--eval-frames: '" + p.get("eval-frames") + "' must be ≥ 1");
  s.max_eval_frames = *max_eval;
  return s;
}

/// The --data sources as one list of frames; every source must have poses.
Result<Playlist> posedPlaylist(const ArgParser& p) {
  Playlist list;
  SEMMAP_ASSIGN_OR_RETURN(list.sources, openDatasets(p));
  for (std::size_t s = 0; s < list.sources.size(); ++s) {
    if (!list.sources[s]->hasPoses()) {
      return invalidArgumentError("--data " + list.sources[s]->path() +
                                  ": frames have no poses (T_W_C), so they cannot be fused");
    }
    for (std::size_t i = 0; i < list.sources[s]->size(); ++i) list.items.emplace_back(s, i);
  }
  return list;
}

/// --session alone: that session; otherwise a new session of --model (the
/// server's only model when not given) with the session flags.
Result<v1::SessionInfo> openSession(client::MappingClient& client, const ArgParser& p) {
  if (p.has("session") && !p.has("model")) return client.getSession(p.get("session"));
  std::string model = p.get("model");
  if (model.empty()) {
    SEMMAP_ASSIGN_OR_RETURN(model, defaultModel(client));
  }
  SEMMAP_ASSIGN_OR_RETURN(const v1::CreateSessionRequest request,
                          sessionRequestFromArgs(p, model, p.get("session")));
  return client.createSession(request);
}

/// Where the stream starts. Session sequences make the stream idempotent:
/// the server acknowledges a frame at or below the session's last fused one
/// as a duplicate and does not fuse it again.
struct StreamStart {
  std::uint64_t sequence_base = 0;  ///< frame k carries sequence base + k + 1
  std::size_t skip = 0;             ///< frames already fused (--resume)
};

Result<StreamStart> streamStart(const ArgParser& p, const v1::SessionInfo& session,
                                std::size_t frames) {
  StreamStart start;
  const bool resume = p.flagSet("resume");
  start.sequence_base = resume ? 0 : session.last_sequence();
  if (p.has("sequence-base")) {
    auto base = p.getInt("sequence-base");
    if (!base.isOk() || *base < 0)
      return invalidArgumentError("--sequence-base: '" + p.get("sequence-base") + "' must be >= 0");
    start.sequence_base = static_cast<std::uint64_t>(*base);
  }
  if (!resume) return start;
  if (!p.has("session"))
    return invalidArgumentError("--resume needs --session (the interrupted one)");
  start.skip = session.last_sequence() > start.sequence_base
                   ? static_cast<std::size_t>(std::min<std::uint64_t>(
                         session.last_sequence() - start.sequence_base, frames))
                   : 0;
  std::printf("resuming session %s after sequence %llu: skipping %zu of %zu frames\n",
              session.session_id().c_str(),
              static_cast<unsigned long long>(session.last_sequence()), start.skip, frames);
  return start;
}

/// Every how many frames one is kept for --eval (at most --eval-frames);
/// the data must be labelled with the model's classes.
Result<std::size_t> evalStep(const Playlist& list, const ClassTable& model_classes,
                             int max_eval_frames) {
  const auto& data_classes = list.sources[0]->classTable();
  if (!data_classes)
    return invalidArgumentError("--eval: --data " + list.sources[0]->path() + " has no labels");
  SEMMAP_RETURN_IF_ERROR(checkSameClasses(*data_classes, model_classes));
  const auto n = static_cast<std::size_t>(max_eval_frames);
  return std::max<std::size_t>(1, (list.items.size() + n - 1) / n);
}

/// Plays a playlist into one StreamFrames call: a reader thread decodes and
/// encodes a few frames ahead (kReadAhead), the calling thread sends them at
/// the rate and within the window, and the stream's callback counts the
/// acknowledgements into `progress` (and keeps the labels --eval and
/// --save-labels want).
class StreamPlayer {
 public:
  StreamPlayer(const Playlist& list, const StreamSettings& settings, std::string session_id,
               StreamStart start, std::size_t eval_step, const ClassTable& classes)
      : list_(list),
        settings_(settings),
        session_id_(std::move(session_id)),
        start_(start),
        eval_step_(eval_step),
        classes_(classes),
        sent_(list.items.size()),
        names_(list.items.size()) {}

  /// The outcome of play(): a failed reader or call, and the wall time.
  struct Played {
    Status reader = okStatus();
    Status call = okStatus();
    double elapsed_s = 0;
  };

  /// Plays every frame (from start.skip). An error only when the stream
  /// could not be opened; what went wrong later is in Played.
  Result<Played> play(client::MappingClient& client, bool live) {
    std::thread reader([this] { readAhead(); });
    auto stream = client.openStream([this](const v1::FrameAck& ack) { onAck(ack); }, session_id_);
    if (!stream.isOk()) {
      stopReader(reader);
      return stream.status();
    }
    Stopwatch clock;
    const auto start = std::chrono::steady_clock::now();
    auto last_print = start;
    std::size_t written = 0;
    PendingFrame pending;
    while (nextFrame(pending)) {
      if (settings_.rate_hz > 0) {
        std::this_thread::sleep_until(start +
                                      std::chrono::microseconds(static_cast<long long>(
                                          1e6 * static_cast<double>(written) / settings_.rate_hz)));
      }
      waitForWindow(written, pending);
      if (!(*stream)->write(pending.request).isOk()) break;
      ++written;
      if (live) {
        const auto now = std::chrono::steady_clock::now();
        if (now - last_print > std::chrono::milliseconds(100)) {
          printProgress(clock.elapsedS(), false);
          last_print = now;
        }
      }
    }
    stopReader(reader);
    Played played;
    played.call = (*stream)->finish();
    played.elapsed_s = clock.elapsedS();
    played.reader = reader_status_;
    if (live) printProgress(played.elapsed_s, true);
    return played;
  }

  Progress progress;
  std::map<std::size_t, cv::Mat> truth_by_index;  ///< evaluated frames
  std::map<std::size_t, cv::Mat> label2d_by_index;

 private:
  /// The reader thread: frames from start.skip on, as requests, into the
  /// queue (at most kReadAhead ahead of the sender).
  void readAhead() {
    for (std::size_t k = start_.skip; k < list_.items.size() && !stop_.load(); ++k) {
      const auto [s, i] = list_.items[k];
      auto frame = list_.sources[s]->read(i);
      Status status = frame.status();
      PendingFrame pending;
      if (status.isOk()) {
        auto request = client::makeFrameRequest(*frame, k, settings_.labelling, settings_.encoding);
        status = request.status();
        if (status.isOk()) {
          pending.index = k;
          pending.name = frame->name;
          pending.request = std::move(*request);
          pending.request.set_session_id(session_id_);
          pending.request.set_session_sequence(start_.sequence_base + k + 1);
          if (settings_.eval && k % eval_step_ == 0 && frame->hasLabels())
            pending.truth = frame->labels;
        }
      }
      std::unique_lock<std::mutex> lock(queue_mutex_);
      if (!status.isOk()) {
        reader_status_ = status;
        break;
      }
      queue_cv_.wait(lock, [&] { return queue_.size() < kReadAhead || stop_.load(); });
      queue_.push_back(std::move(pending));
      queue_cv_.notify_all();
    }
    std::lock_guard<std::mutex> lock(queue_mutex_);
    reader_done_ = true;
    queue_cv_.notify_all();
  }

  /// The next frame the reader prepared; false when it has no more.
  bool nextFrame(PendingFrame& pending) {
    std::unique_lock<std::mutex> lock(queue_mutex_);
    queue_cv_.wait(lock, [&] { return !queue_.empty() || reader_done_; });
    if (queue_.empty()) return false;
    pending = std::move(queue_.front());
    queue_.pop_front();
    queue_cv_.notify_all();
    return true;
  }

  void stopReader(std::thread& reader) {
    stop_ = true;
    queue_cv_.notify_all();
    reader.join();
  }

  /// Waits until fewer than --inflight frames are unacknowledged, then
  /// notes the frame as sent. Bounded so that latency is the server's, not
  /// a queue we filled; a stream the server ended stops acknowledging,
  /// hence the timeout.
  void waitForWindow(std::size_t written, const PendingFrame& pending) {
    std::unique_lock<std::mutex> lock(progress.mutex);
    progress.acked.wait_for(lock, std::chrono::seconds(60), [&] {
      return written - progress.acks < static_cast<std::size_t>(settings_.inflight);
    });
    names_[pending.index] = pending.name;
    if (!pending.truth.empty()) truth_by_index[pending.index] = pending.truth;
    sent_[pending.index] = std::chrono::steady_clock::now();
  }

  void onAck(const v1::FrameAck& ack) {
    const auto now = std::chrono::steady_clock::now();
    const std::size_t k = static_cast<std::size_t>(ack.sequence());
    const bool want_labels = settings_.eval || !settings_.labels_dir.empty();
    cv::Mat argmax;
    if (ack.code() == 0 && ack.has_labelling() && want_labels) {
      auto decoded = convert::labellingFromProto(ack.labelling());
      if (decoded.isOk()) argmax = decoded->labels;
    }
    std::lock_guard<std::mutex> lock(progress.mutex);
    ++progress.acks;
    progress.acked.notify_all();
    if (k < sent_.size()) {
      progress.latency_ms.push_back(
          std::chrono::duration<double, std::milli>(now - sent_[k]).count());
    }
    if (ack.code() != 0) {
      ++progress.errors[codeName(ack.code())];
      if (progress.first_error.empty())
        progress.first_error = codeName(ack.code()) + ": " + ack.message();
      return;
    }
    if (ack.fused()) ++progress.fused;
    if (ack.duplicate()) ++progress.duplicates;
    progress.label_ms_sum += ack.timings().label_ms();
    progress.fuse_ms_sum += ack.timings().fuse_ms();
    if (argmax.empty()) return;
    if (!settings_.labels_dir.empty() && k < names_.size()) {
      const Status s = writeImage(settings_.labels_dir + "/" + names_[k] + "-label.png",
                                  labelsToFile(argmax, classes_));
      if (!s.isOk() && progress.first_error.empty()) progress.first_error = s.toString();
    }
    if (truth_by_index.count(k)) label2d_by_index[k] = argmax;
  }

  void printProgress(double elapsed_s, bool final_line) {
    std::lock_guard<std::mutex> lock(progress.mutex);
    const double elapsed = std::max(1e-6, elapsed_s);
    std::vector<double> lat = progress.latency_ms;
    const double p50 = quantile(lat, 0.5);
    const double p99 = quantile(lat, 0.99);
    std::size_t errors = 0;
    for (const auto& [code, n] : progress.errors) errors += n;
    std::fprintf(stderr,
                 "\r[stream] %zu/%zu frames  %5.1f fps  latency p50 %5.1f ms p99 %5.1f ms  fused "
                 "%zu  errors %zu ",
                 progress.acks, list_.items.size() - start_.skip,
                 static_cast<double>(progress.acks) / elapsed, std::isfinite(p50) ? p50 : 0.0,
                 std::isfinite(p99) ? p99 : 0.0, progress.fused, errors);
    if (final_line) std::fputc('\n', stderr);
  }

  const Playlist& list_;
  const StreamSettings& settings_;
  const std::string session_id_;
  const StreamStart start_;
  const std::size_t eval_step_;
  const ClassTable& classes_;
  std::vector<std::chrono::steady_clock::time_point> sent_;  ///< by frame index
  std::vector<std::string> names_;                           ///< by frame index

  std::mutex queue_mutex_;
  std::condition_variable queue_cv_;
  std::deque<PendingFrame> queue_;
  bool reader_done_ = false;
  Status reader_status_ = okStatus();
  std::atomic<bool> stop_{false};
};

void printStreamSummary(Progress& progress, double elapsed_s) {
  std::lock_guard<std::mutex> lock(progress.mutex);
  std::vector<double> lat = progress.latency_ms;
  const double n = std::max<double>(1, static_cast<double>(progress.acks));
  std::printf(
      "streamed %zu frames in %.1f s (%.1f fps): %zu fused, latency p50 %.1f ms, p95 %.1f ms, "
      "p99 %.1f ms; "
      "server label %.1f ms, fuse %.1f ms per frame\n",
      progress.acks, elapsed_s, static_cast<double>(progress.acks) / std::max(1e-6, elapsed_s),
      progress.fused, quantile(lat, 0.5), quantile(lat, 0.95), quantile(lat, 0.99),
      progress.label_ms_sum / n, progress.fuse_ms_sum / n);
  if (progress.duplicates > 0) {
    std::printf("  %zu frames were already fused (duplicates, not fused again)\n",
                progress.duplicates);
  }
  for (const auto& [code, count] : progress.errors)
    std::printf("  %zu frames failed with %s\n", count, code.c_str());
  if (!progress.first_error.empty())
    std::printf("  first error: %s\n", progress.first_error.c_str());
}

/// --eval: the map rendered into each evaluated view with the frame's own
/// depth (thesis 4.4.1), after every frame has been fused, against the
/// frame's 2D labels; prints the table and writes --eval-json. The status
/// of a failed --eval-json write comes back in `json_status`.
Status evaluateAgainstMap(client::MappingClient& client, const ArgParser& p, const Playlist& list,
                          const StreamSettings& settings, const std::string& session_id,
                          const StreamPlayer& player, const ClassTable& classes,
                          Status* json_status) {
  PairedEvaluation paired(classes.size());
  std::size_t evaluated = 0;
  for (const auto& [k, truth] : player.truth_by_index) {
    auto it = player.label2d_by_index.find(k);
    if (it == player.label2d_by_index.end()) continue;
    const auto [s, i] = list.items[k];
    SEMMAP_ASSIGN_OR_RETURN(const RgbdFrame frame, list.sources[s]->read(i));
    SEMMAP_ASSIGN_OR_RETURN(
        const v1::FrameRequest request,
        client::makeFrameRequest(frame, k, v1::LABELLING_NONE, settings.encoding));
    v1::BackProjectRequest bp;
    bp.set_session_id(session_id);
    *bp.mutable_intrinsics() = request.frame().intrinsics();
    *bp.mutable_t_w_c() = request.frame().t_w_c();
    *bp.mutable_depth() = request.frame().depth();
    bp.set_labelling(v1::LABELLING_ARGMAX);
    auto response = client.backProject(bp);
    if (!response.isOk()) return response.status().withContext("back-projecting " + frame.name);
    SEMMAP_ASSIGN_OR_RETURN(const auto decoded, convert::labellingFromProto(response->labelling()));
    SEMMAP_RETURN_IF_ERROR(paired.accumulate(truth, it->second, decoded.labels, frame.name));
    ++evaluated;
  }
  std::printf(
      "\n2D forest labels vs 3D map back-projection on %zu frames (SPEC §6, VOC accuracy):\n%s",
      evaluated, pairedTable(paired, classes, "3D map back-proj. (%)").c_str());
  if (p.has("eval-json")) {
    const std::string json =
        "{\"frames\": " + std::to_string(evaluated) +
        ", \"common_2d\": " + reportToJson(computeReport(paired.commonA(), classes), "2D") +
        ", \"common_3d\": " + reportToJson(computeReport(paired.commonB(), classes), "3D") +
        ", \"all_2d\": " + reportToJson(computeReport(paired.allA(), classes), "2D all") +
        ", \"all_3d\": " + reportToJson(computeReport(paired.allB(), classes), "3D all") + "}\n";
    *json_status = writeTextFile(p.get("eval-json"), json);
  }
  return okStatus();
}

int runStream(const std::vector<std::string>& args) {
  ArgParser p("semmap stream",
              "Play a posed RGB-D dataset into a semmap-server session (real time or as fast as "
              "possible), with a "
              "live progress line; optionally save the labellings and print the 2D-vs-3D table.");
  addStreamFlags(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  auto settings = streamSettingsFromArgs(p);
  if (!settings.isOk()) return reportError(kCmd, settings.status());
  auto list = posedPlaylist(p);
  if (!list.isOk()) return reportError(kCmd, list.status());

  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError(kCmd, c.status());
  client::MappingClient& client = **c;
  auto session = openSession(client, p);
  if (!session.isOk()) return reportError(kCmd, session.status());
  auto classes = convert::classTableFromProto(session->classes());
  if (!classes.isOk()) return reportError(kCmd, classes.status());
  const std::string& session_id = session->session_id();
  auto start = streamStart(p, *session, list->items.size());
  if (!start.isOk()) return reportError(kCmd, start.status());

  std::size_t eval_step = 1;
  if (settings->eval) {
    auto step = evalStep(*list, *classes, settings->max_eval_frames);
    if (!step.isOk()) return reportError(kCmd, step.status());
    eval_step = *step;
  }
  if (!settings->labels_dir.empty()) {
    if (const Status s = ensureDirectory(settings->labels_dir); !s.isOk())
      return reportError(kCmd, s);
    if (const Status s = classes->writeFile(settings->labels_dir + "/classes.txt"); !s.isOk())
      return reportError(kCmd, s);
  }

  std::printf(
      "streaming %zu frames into session %s (model %s v%llu, voxel %.3f m, stride %u) at %s\n",
      list->items.size(), session_id.c_str(), session->model().c_str(),
      static_cast<unsigned long long>(session->model_version()), session->voxel_size_m(),
      session->label_stride(),
      settings->rate_hz > 0 ? (std::to_string(static_cast<int>(settings->rate_hz)) + " Hz").c_str()
                            : "full speed");
  std::fflush(stdout);

  StreamPlayer player(*list, *settings, session_id, *start, eval_step, *classes);
  const bool live = !p.flagSet("quiet") && isatty(fileno(stderr));
  auto played = player.play(client, live);
  if (!played.isOk()) return reportError(kCmd, played.status());
  printStreamSummary(player.progress, played->elapsed_s);
  if (!played->reader.isOk()) return reportError(kCmd, played->reader);
  if (!played->call.isOk()) return reportError(kCmd, played->call.withContext("stream ended"));

  auto info = client.getSession(session_id);
  if (info.isOk()) {
    std::printf("session %s: %llu frames fused, %llu voxels, %s\n", session_id.c_str(),
                static_cast<unsigned long long>(info->frames_fused()),
                static_cast<unsigned long long>(info->voxels()),
                formatBytes(info->memory_bytes()).c_str());
  }

  int rc = kExitOk;
  if (settings->eval) {
    Status json_status = okStatus();
    if (const Status s = evaluateAgainstMap(client, p, *list, *settings, session_id, player,
                                            *classes, &json_status);
        !s.isOk()) {
      return reportError(kCmd, s);
    }
    if (!json_status.isOk()) rc = reportError(kCmd, json_status);
  }
  if (p.flagSet("close")) {
    auto closed = client.closeSession(session_id);
    if (!closed.isOk()) return reportError(kCmd, closed.status());
    std::printf("closed session %s\n", session_id.c_str());
  }
  if (!player.progress.errors.empty()) rc = kExitFailure;
  return rc;
}

const CommandRegistration kRegistration(
    {"stream", "play a posed dataset into a semmap-server session (live progress)", &runStream});

}  // namespace
}  // namespace semmap::cli
