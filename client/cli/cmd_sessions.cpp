// `semmap models`, `semmap sessions` and `semmap stats`: what a running
// semmap-server holds, as readable tables or JSON.
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "cli/remote_cli.h"

namespace semmap::cli {

namespace {

std::string classNames(const google::protobuf::RepeatedPtrField<v1::ClassInfo>& classes) {
  std::string s;
  for (const auto& c : classes) s += (s.empty() ? "" : ",") + c.name();
  return s;
}

/// The class names as JSON array items (as `models --json` lists them).
std::string classNamesJson(const google::protobuf::RepeatedPtrField<v1::ClassInfo>& classes) {
  std::string s;
  for (const auto& c : classes) s += (s.empty() ? "\"" : ", \"") + jsonEscape(c.name()) + "\"";
  return s;
}

std::string sessionJson(const v1::SessionInfo& s) {
  // The fixed fields; persistence_error is at most a few hundred bytes.
  char buf[4096];
  std::snprintf(
      buf, sizeof(buf),
      "{\"session_id\": \"%s\", \"model\": \"%s\", \"model_version\": %llu, \"frames_fused\": "
      "%llu, "
      "\"frames_rejected\": %llu, \"voxels\": %llu, \"memory_bytes\": %llu, \"voxel_size_m\": %s, "
      "\"idle_s\": %s, \"active_streams\": %u, \"imported\": %s, \"label_stride\": %u, "
      "\"last_sequence\": %llu, \"persisted\": %s, \"read_only\": %s, "
      "\"persistence_error\": \"%s\", \"tenant\": \"%s\", \"classes\": [",
      jsonEscape(s.session_id()).c_str(), jsonEscape(s.model()).c_str(),
      static_cast<unsigned long long>(s.model_version()),
      static_cast<unsigned long long>(s.frames_fused()),
      static_cast<unsigned long long>(s.frames_rejected()),
      static_cast<unsigned long long>(s.voxels()),
      static_cast<unsigned long long>(s.memory_bytes()), jsonNumber(s.voxel_size_m()).c_str(),
      jsonNumber(s.idle_s(), 4).c_str(), s.active_streams(), s.imported() ? "true" : "false",
      s.label_stride(), static_cast<unsigned long long>(s.last_sequence()),
      s.persisted() ? "true" : "false", s.read_only() ? "true" : "false",
      jsonEscape(s.persistence_error()).c_str(), jsonEscape(s.tenant()).c_str());
  std::string json = buf + classNamesJson(s.classes()) + "]";
  // The floor the session labels with; absent where it is estimated.
  if (s.has_floor() && s.floor().has_up_w()) {
    const v1::Vec3& up = s.floor().up_w();
    json += ", \"up_w\": [" + jsonNumber(up.x()) + ", " + jsonNumber(up.y()) + ", " +
            jsonNumber(up.z()) + "]";
  }
  if (s.has_floor() && s.floor().has_floor_height_m())
    json += ", \"floor_height_m\": " + jsonNumber(s.floor().floor_height_m());
  return json + "}";
}

void printSessionTable(const std::vector<v1::SessionInfo>& sessions) {
  if (sessions.empty()) {
    std::printf("no sessions\n");
    return;
  }
  std::printf("%-24s %-16s %7s %8s %9s %11s %7s %6s %7s\n", "session", "model", "version", "frames",
              "voxels", "memory", "voxel_m", "stride", "idle_s");
  for (const auto& s : sessions) {
    std::printf("%-24s %-16s %7llu %8llu %9llu %11s %7.3f %6u %7.1f%s\n", s.session_id().c_str(),
                s.model().c_str(), static_cast<unsigned long long>(s.model_version()),
                static_cast<unsigned long long>(s.frames_fused()),
                static_cast<unsigned long long>(s.voxels()), formatBytes(s.memory_bytes()).c_str(),
                s.voxel_size_m(), s.label_stride(), s.idle_s(), s.imported() ? "  (imported)" : "");
    if (!s.tenant().empty()) std::printf("  tenant %s\n", s.tenant().c_str());
    if (s.floor().has_up_w()) {
      std::printf("  up %g,%g,%g", s.floor().up_w().x(), s.floor().up_w().y(),
                  s.floor().up_w().z());
      if (s.floor().has_floor_height_m())
        std::printf(", floor height %g m", s.floor().floor_height_m());
      std::printf("\n");
    }
    if (s.read_only())
      std::printf("  read-only after a disk error: %s\n", s.persistence_error().c_str());
  }
}

int runModels(const std::vector<std::string>& args) {
  ArgParser p("semmap models",
              "List the forests a semmap-server has loaded (or rescan its model directory).");
  addServerOptions(p);
  p.flag("reload",
         "rescan the server's model directory first (like SIGHUP) and report files that failed");
  p.flag("json", "print JSON");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError("models", c.status());
  std::vector<v1::ModelInfo> models;
  std::vector<v1::ModelLoadError> errors;
  if (p.flagSet("reload")) {
    auto r = (*c)->reloadModels();
    if (!r.isOk()) return reportError("models", r.status());
    models.assign(r->models().begin(), r->models().end());
    errors.assign(r->errors().begin(), r->errors().end());
  } else {
    auto r = (*c)->listModels();
    if (!r.isOk()) return reportError("models", r.status());
    models = std::move(*r);
  }
  if (p.flagSet("json")) {
    std::printf("{\"models\": [");
    for (std::size_t i = 0; i < models.size(); ++i) {
      const auto& m = models[i];
      std::printf("%s{\"name\": \"%s\", \"version\": %llu, \"file\": \"%s\", \"classes\": [",
                  i ? ", " : "", jsonEscape(m.name()).c_str(),
                  static_cast<unsigned long long>(m.version()), jsonEscape(m.file()).c_str());
      for (int k = 0; k < m.classes_size(); ++k) {
        std::printf("%s\"%s\"", k ? ", " : "", jsonEscape(m.classes(k).name()).c_str());
      }
      std::printf("], \"parameters\": {");
      bool first = true;
      for (const auto& [key, value] : m.parameters()) {
        std::printf("%s\"%s\": \"%s\"", first ? "" : ", ", jsonEscape(key).c_str(),
                    jsonEscape(value).c_str());
        first = false;
      }
      std::printf("}}");
    }
    std::printf("], \"errors\": [");
    for (std::size_t i = 0; i < errors.size(); ++i) {
      std::printf("%s{\"file\": \"%s\", \"code\": \"%s\", \"message\": \"%s\"}", i ? ", " : "",
                  jsonEscape(errors[i].file()).c_str(), codeName(errors[i].code()).c_str(),
                  jsonEscape(errors[i].message()).c_str());
    }
    std::printf("]}\n");
    return kExitOk;
  }
  if (models.empty()) std::printf("no models loaded\n");
  for (const auto& m : models) {
    std::printf("%s (version %llu, %s)\n  classes: %s\n", m.name().c_str(),
                static_cast<unsigned long long>(m.version()), m.file().c_str(),
                classNames(m.classes()).c_str());
    std::string params;
    for (const auto& [key, value] : m.parameters())
      params += (params.empty() ? "" : ", ") + key + " " + value;
    if (!params.empty()) std::printf("  parameters: %s\n", params.c_str());
  }
  for (const auto& e : errors) {
    std::printf("skipped %s: %s: %s\n", e.file().c_str(), codeName(e.code()).c_str(),
                e.message().c_str());
  }
  return kExitOk;
}

int runSessions(const std::vector<std::string>& args) {
  ArgParser p("semmap sessions",
              "List a semmap-server's sessions, or create, describe, save or close one.");
  addServerOptions(p);
  p.option("create", "MODEL",
           "create a session labelled by MODEL (with --session and the map options below)");
  p.option("session", "ID", "the session id to request for --create");
  addSessionOptions(p);
  p.option("info", "ID", "describe one session");
  p.option("save", "ID", "save the session's map into the server's map directory");
  p.option("file", "NAME", "file name for --save (default: <ID>.smap)", "");
  p.option("close", "ID", "close a session (its map is dropped; save or export it first)");
  p.flag("json", "print JSON");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  const bool json = p.flagSet("json");
  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError("sessions", c.status());
  auto printOne = [&](const v1::SessionInfo& s, const char* verb) {
    if (json) {
      std::printf("%s\n", sessionJson(s).c_str());
    } else {
      std::printf("%s session %s\n", verb, s.session_id().c_str());
      printSessionTable({s});
    }
  };
  if (p.has("create")) {
    auto request = sessionRequestFromArgs(p, p.get("create"), p.get("session"));
    if (!request.isOk()) return reportError("sessions", request.status());
    auto s = (*c)->createSession(*request);
    if (!s.isOk()) return reportError("sessions", s.status());
    printOne(*s, "created");
    return kExitOk;
  }
  if (p.has("info")) {
    auto s = (*c)->getSession(p.get("info"));
    if (!s.isOk()) return reportError("sessions", s.status());
    printOne(*s, "");
    return kExitOk;
  }
  if (p.has("save")) {
    auto r = (*c)->saveMap(p.get("save"), p.get("file"));
    if (!r.isOk()) return reportError("sessions", r.status());
    if (json) {
      std::printf("{\"path\": \"%s\", \"bytes\": %llu}\n", jsonEscape(r->path()).c_str(),
                  static_cast<unsigned long long>(r->bytes()));
    } else {
      std::printf("saved session %s to %s on the server (%s)\n", p.get("save").c_str(),
                  r->path().c_str(), formatBytes(r->bytes()).c_str());
    }
    return kExitOk;
  }
  if (p.has("close")) {
    auto s = (*c)->closeSession(p.get("close"));
    if (!s.isOk()) return reportError("sessions", s.status());
    printOne(*s, "closed");
    return kExitOk;
  }
  auto list = (*c)->listSessions();
  if (!list.isOk()) return reportError("sessions", list.status());
  if (json) {
    std::printf("{\"sessions\": [");
    for (std::size_t i = 0; i < list->size(); ++i)
      std::printf("%s%s", i ? ", " : "", sessionJson((*list)[i]).c_str());
    std::printf("]}\n");
  } else {
    printSessionTable(*list);
  }
  return kExitOk;
}

int runStats(const std::vector<std::string>& args) {
  ArgParser p("semmap stats",
              "A semmap-server's counters: calls and latency per RPC, frames, sessions, memory, "
              "queues, health.");
  addServerOptions(p);
  p.flag("json", "print JSON");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError("stats", c.status());
  auto stats = (*c)->getStats();
  if (!stats.isOk()) return reportError("stats", stats.status());
  auto healthy = (*c)->checkHealth("");
  const v1::Stats& s = *stats;
  if (p.flagSet("json")) {
    std::printf(
        "{\"version\": \"%s\", \"serving\": %s, \"uptime_s\": %s, \"sessions\": %u, "
        "\"sessions_created\": %llu, "
        "\"sessions_expired\": %llu, \"frames_received\": %llu, \"frames_fused\": %llu, "
        "\"frames_rejected\": %llu, \"frames_labelled\": %llu, \"memory_bytes\": %llu, "
        "\"worker_threads\": %u, \"worker_queue_depth\": %u, \"rpcs\": [",
        jsonEscape(s.version()).c_str(), healthy.isOk() && *healthy ? "true" : "false",
        jsonNumber(s.uptime_s()).c_str(), s.sessions(),
        static_cast<unsigned long long>(s.sessions_created()),
        static_cast<unsigned long long>(s.sessions_expired()),
        static_cast<unsigned long long>(s.frames_received()),
        static_cast<unsigned long long>(s.frames_fused()),
        static_cast<unsigned long long>(s.frames_rejected()),
        static_cast<unsigned long long>(s.frames_labelled()),
        static_cast<unsigned long long>(s.memory_bytes()), s.worker_threads(),
        s.worker_queue_depth());
    for (int i = 0; i < s.rpcs_size(); ++i) {
      const auto& r = s.rpcs(i);
      std::printf(
          "%s{\"method\": \"%s\", \"calls\": %llu, \"p50_ms\": %s, \"p99_ms\": %s, \"codes\": {",
          i ? ", " : "", jsonEscape(r.method()).c_str(), static_cast<unsigned long long>(r.calls()),
          jsonNumber(histogramQuantile(r.latency(), 0.5)).c_str(),
          jsonNumber(histogramQuantile(r.latency(), 0.99)).c_str());
      bool first = true;
      for (const auto& [code, n] : r.codes()) {
        std::printf("%s\"%s\": %llu", first ? "" : ", ", jsonEscape(code).c_str(),
                    static_cast<unsigned long long>(n));
        first = false;
      }
      std::printf("}}");
    }
    std::printf("]}\n");
    return kExitOk;
  }
  std::printf("semmap-server %s, up %.0f s, %s\n", s.version().c_str(), s.uptime_s(),
              healthy.isOk() ? (*healthy ? "SERVING" : "NOT_SERVING")
                             : healthy.status().toString().c_str());
  std::printf("sessions %u open (%llu created, %llu expired), map memory %s\n", s.sessions(),
              static_cast<unsigned long long>(s.sessions_created()),
              static_cast<unsigned long long>(s.sessions_expired()),
              formatBytes(s.memory_bytes()).c_str());
  std::printf("frames received %llu, fused %llu, rejected %llu, labelled %llu\n",
              static_cast<unsigned long long>(s.frames_received()),
              static_cast<unsigned long long>(s.frames_fused()),
              static_cast<unsigned long long>(s.frames_rejected()),
              static_cast<unsigned long long>(s.frames_labelled()));
  std::printf("workers %u, queued tasks %u\n\n", s.worker_threads(), s.worker_queue_depth());
  std::printf("%-16s %8s %10s %10s  %s\n", "rpc", "calls", "p50 ms <=", "p99 ms <=", "codes");
  for (const auto& r : s.rpcs()) {
    std::string codes;
    for (const auto& [code, n] : r.codes())
      codes += (codes.empty() ? "" : " ") + code + "=" + std::to_string(n);
    std::printf("%-16s %8llu %10.1f %10.1f  %s\n", r.method().c_str(),
                static_cast<unsigned long long>(r.calls()), histogramQuantile(r.latency(), 0.5),
                histogramQuantile(r.latency(), 0.99), codes.c_str());
  }
  if (s.session_stats_size() > 0) {
    std::printf("\n%-24s %8s %11s %6s\n", "session", "frames", "memory", "queue");
    for (const auto& ss : s.session_stats()) {
      std::printf("%-24s %8llu %11s %6u\n", ss.session_id().c_str(),
                  static_cast<unsigned long long>(ss.frames_fused()),
                  formatBytes(ss.memory_bytes()).c_str(), ss.queue_depth());
    }
  }
  return kExitOk;
}

// The standard gRPC health service, for container health checks and load
// balancers: it says whether the server serves, nothing about its sessions,
// and needs no token.
int runHealth(const std::vector<std::string>& args) {
  ArgParser p("semmap health",
              "Exit 0 when a semmap-server reports SERVING on the standard gRPC health service, "
              "1 otherwise.");
  addServerOptions(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError("health", c.status());
  auto healthy = (*c)->checkHealth("");
  if (!healthy.isOk()) return reportError("health", healthy.status());
  std::printf("%s\n", *healthy ? "SERVING" : "NOT_SERVING");
  return *healthy ? kExitOk : 1;
}

const CommandRegistration kHealth({"health",
                                   "whether a semmap-server is serving (gRPC health service)",
                                   &runHealth});
const CommandRegistration kModels({"models",
                                   "list the models a semmap-server has loaded (--reload rescans)",
                                   &runModels});
const CommandRegistration kSessions({"sessions",
                                     "list, create, describe, save or close sessions on a server",
                                     &runSessions});
const CommandRegistration kStats({"stats",
                                  "a semmap-server's counters, latencies, sessions and memory",
                                  &runStats});

}  // namespace
}  // namespace semmap::cli
