// The map questions and files over the wire: `semmap query`, `semmap
// backproject`, `semmap export`, `semmap import`, and the remote branch of
// `semmap label --server` (LabelBatch).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli/forest_cli.h"
#include "cli/remote_cli.h"
#include "cli/remote_label.h"
#include "convert/maps.h"
#include "semmap/core/timer.h"
#include "semmap/eval/truth_list.h"
#include "semmap/map/map_file.h"

namespace semmap::cli {

namespace {

std::string vecText(const v1::Vec3& v) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "(%6.3f, %6.3f, %6.3f)", v.x(), v.y(), v.z());
  return buf;
}

std::string vecJson(const v1::Vec3& v) {
  std::string out = "[";
  out += jsonNumber(v.x());
  out += ", ";
  out += jsonNumber(v.y());
  out += ", ";
  out += jsonNumber(v.z());
  out += "]";
  return out;
}

/// The histogram in class-index order: class_counts, or for a server older
/// than that field, the name-keyed map sorted by name (that answer carries
/// no index; class_index stays 0).
std::vector<v1::ClassCount> histogramByClassIndex(const v1::QueryObjectsResponse& r) {
  std::vector<v1::ClassCount> counts(r.class_counts().begin(), r.class_counts().end());
  if (counts.empty()) {
    for (const auto& [name, n] : r.histogram()) {
      v1::ClassCount c;
      c.set_class_name(name);
      c.set_voxels(n);
      counts.push_back(std::move(c));
    }
    std::sort(counts.begin(), counts.end(), [](const v1::ClassCount& a, const v1::ClassCount& b) {
      return a.class_name() < b.class_name();
    });
  }
  std::stable_sort(counts.begin(), counts.end(),
                   [](const v1::ClassCount& a, const v1::ClassCount& b) {
                     return a.class_index() < b.class_index();
                   });
  return counts;
}

/// "x0,y0,z0,x1,y1,z1" (--box of query and occupancy) into a world box.
Status parseBoxInto(const std::string& text, v1::Box3* box) {
  const std::vector<std::string> parts = split(text, ',');
  if (parts.size() != 6) return invalidArgumentError("--box: '" + text + "' is not 6 numbers");
  double v[6];
  for (int i = 0; i < 6; ++i) {
    SEMMAP_ASSIGN_OR_RETURN(v[i], parseDouble(trim(parts[static_cast<std::size_t>(i)]), "--box"));
  }
  convert::vecToProto(Eigen::Vector3d(v[0], v[1], v[2]), box->mutable_min());
  convert::vecToProto(Eigen::Vector3d(v[3], v[4], v[5]), box->mutable_max());
  return okStatus();
}

/// Every option of `semmap query`, with its default.
ArgParser queryParser() {
  ArgParser p("semmap query",
              "Ask a session's map: where are the objects of a class (best first), which object is "
              "nearest a "
              "point, which class is at a point, or how many voxels of each class are in a box.");
  addServerOptions(p);
  p.option("session", "ID", "the session to ask");
  p.option("class", "NAME",
           "list the objects of this class (\"where is the mug\"); with --nearest: restrict to it");
  p.option("nearest", "X,Y,Z", "the object nearest this world point (metres)");
  p.option("at", "X,Y,Z", "the class distribution of the voxel at this world point");
  p.option("box", "X0,Y0,Z0,X1,Y1,Z1", "occupied voxels per class inside this world box");
  p.option("min-voxels", "N", "ignore objects smaller than N voxels (0 = the server's default)",
           "0");
  p.option("min-belief", "P",
           "a voxel counts for --class when its belief is at least this (0 = the server's default)",
           "0");
  p.option("min-margin", "D",
           "a voxel counts only when its belief beats the runner-up class by this (default off)");
  p.option("core-belief", "P",
           "objects grow from voxels with at least this belief into weaker ones (default off)");
  p.option("halo", "K", "with --core-belief: steps a core grows into weaker voxels (default 1)");
  p.option("min-extent", "M",
           "drop objects whose largest box side is below this, metres (default no bound)");
  p.option("max-extent", "M",
           "drop objects whose largest box side is above this, metres (default no bound)");
  p.option("min-thickness", "M",
           "drop objects thinner than this along their thinnest principal axis (default off)");
  p.option("max", "N", "at most N objects, best first (0 = all)", "10");
  p.option("min-confidence", "P",
           "with a calibrated model: drop objects whose confidence is below this (default 0.5)");
  p.flag("all", "with a calibrated model: every object, ranked by confidence");
  p.option(
      "truth", "CSV",
      "ground-truth objects (class,cx,cy,cz columns, e.g. a synthetic objects.csv): print each "
      "answer beside the nearest true object of its class");
  p.option("truth-data", "DIR",
           "labelled posed frames to derive the true objects of --class from (data without an "
           "object list, e.g. the kitchen): its labelled pixels, clustered in 3D");
  p.option("truth-frames", "SEL", "frames of --truth-data to use", "");
  p.option("truth-labels", "DIR", "label folder of --truth-data (frame-NNNNNN layout)", "");
  p.option("truth-count", "K", "with --truth-data: the K largest clusters are the true objects",
           "2");
  p.flag("json", "print JSON");
  return p;
}

/// One session, one kind of question; --min-voxels and --max in range.
Status checkQueryArgs(const ArgParser& p) {
  if (!p.has("session")) return invalidArgumentError("--session: a session id is required");
  const int kinds = (p.has("nearest") ? 1 : 0) + (p.has("at") ? 1 : 0) + (p.has("box") ? 1 : 0);
  if (kinds > 1 || (kinds == 0 && !p.has("class"))) {
    return invalidArgumentError("give one of --class, --nearest, --at or --box");
  }
  const auto min_voxels = p.getInt("min-voxels");
  if (!min_voxels.isOk() || *min_voxels < 0)
    return invalidArgumentError("--min-voxels: must be ≥ 0");
  const auto max_results = p.getInt("max");
  if (!max_results.isOk() || *max_results < 0) return invalidArgumentError("--max: must be ≥ 0");
  return okStatus();
}

/// --truth (a CSV of objects) and --truth-data (clusters of labelled,
/// posed frames), both printed beside the answers.
Result<std::vector<ListedTruthObject>> readQueryTruth(const ArgParser& p) {
  std::vector<ListedTruthObject> truth;
  if (p.has("truth")) {
    SEMMAP_ASSIGN_OR_RETURN(truth, readTruthObjectsCsv(p.get("truth")));
  }
  if (!p.has("truth-data")) return truth;
  if (!p.has("class")) return invalidArgumentError("--truth-data needs --class");
  const auto count = p.getInt("truth-count");
  if (!count.isOk() || *count < 1) return invalidArgumentError("--truth-count: must be ≥ 1");
  DatasetOptions options;
  if (!p.get("truth-frames").empty()) {
    SEMMAP_ASSIGN_OR_RETURN(options.frames, FrameSelection::parse(p.get("truth-frames")));
  }
  options.labels_dir = p.get("truth-labels");
  std::vector<std::unique_ptr<FrameSource>> sources;
  SEMMAP_ASSIGN_OR_RETURN(auto source, openDataset(p.get("truth-data"), options));
  sources.push_back(std::move(source));
  LabelTruthOptions label_truth;
  label_truth.count = *count;
  SEMMAP_ASSIGN_OR_RETURN(const std::vector<ListedTruthObject> clusters,
                          truthObjectsFromLabels(sources, p.get("class"), label_truth));
  truth.insert(truth.end(), clusters.begin(), clusters.end());
  return truth;
}

/// --class without a point: the object query's limits. Range checks are
/// the server's (ObjectQueryOptions::validate), so the client and the
/// library cannot disagree; only the parse is local. An option not given
/// leaves its field unset: the server's default.
Status setByClassQuery(const ArgParser& p, v1::ObjectsByClass* q) {
  q->set_class_name(p.get("class"));
  q->set_min_voxels(static_cast<std::uint32_t>(*p.getInt("min-voxels")));
  q->set_max_results(static_cast<std::uint32_t>(*p.getInt("max")));
  auto given = [&](const char* name, auto&& set) -> Status {
    if (!p.has(name)) return okStatus();
    SEMMAP_ASSIGN_OR_RETURN(const double v, p.getDouble(name));
    set(v);
    return okStatus();
  };
  SEMMAP_RETURN_IF_ERROR(
      given("min-belief", [&](double v) { q->set_min_belief(static_cast<float>(v)); }));
  SEMMAP_RETURN_IF_ERROR(
      given("min-margin", [&](double v) { q->set_min_margin(static_cast<float>(v)); }));
  SEMMAP_RETURN_IF_ERROR(
      given("core-belief", [&](double v) { q->set_core_belief(static_cast<float>(v)); }));
  SEMMAP_RETURN_IF_ERROR(given("min-extent", [&](double v) { q->set_min_extent_m(v); }));
  SEMMAP_RETURN_IF_ERROR(given("max-extent", [&](double v) { q->set_max_extent_m(v); }));
  SEMMAP_RETURN_IF_ERROR(given("min-thickness", [&](double v) { q->set_min_thickness_m(v); }));
  SEMMAP_RETURN_IF_ERROR(given("min-confidence", [&](double v) { q->set_min_confidence(v); }));
  q->set_all(p.flagSet("all"));
  if (p.has("halo")) {
    const auto halo = p.getInt("halo");
    if (!halo.isOk() || *halo < 0)
      return invalidArgumentError("--halo: '" + p.get("halo") + "' is not a whole number ≥ 0");
    q->set_halo_voxels(static_cast<std::uint32_t>(*halo));
  }
  return okStatus();
}

/// The one question the options ask (checkQueryArgs passed).
Result<v1::QueryObjectsRequest> queryRequest(const ArgParser& p) {
  v1::QueryObjectsRequest request;
  request.set_session_id(p.get("session"));
  if (p.has("nearest")) {
    SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d point, parseVec3(p.get("nearest"), "--nearest"));
    auto* q = request.mutable_nearest();
    q->set_class_name(p.get("class"));
    convert::vecToProto(point, q->mutable_point_w());
  } else if (p.has("at")) {
    SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d point, parseVec3(p.get("at"), "--at"));
    convert::vecToProto(point, request.mutable_class_at_point()->mutable_point_w());
  } else if (p.has("box")) {
    SEMMAP_RETURN_IF_ERROR(
        parseBoxInto(p.get("box"), request.mutable_histogram()->mutable_box_w()));
  } else {
    SEMMAP_RETURN_IF_ERROR(setByClassQuery(p, request.mutable_by_class()));
  }
  return request;
}

/// The nearest true object of the answer's class, for --truth.
std::pair<const ListedTruthObject*, double> nearestTruthOf(
    const std::vector<ListedTruthObject>& truth, const v1::MapObject& o) {
  return nearestListedTruth(truth, o.class_name(), convert::vecFromProto(o.centroid_w()));
}

/// One answer in JSON, with the proto's field names (MapObject), as every
/// --json output uses.
std::string objectJson(const v1::MapObject& o, bool with_distance,
                       const std::vector<ListedTruthObject>& truth) {
  std::string out =
      "{\"class_index\": " + std::to_string(o.class_index()) + ", \"class_name\": \"" +
      jsonEscape(o.class_name()) + "\", \"centroid_W\": " + vecJson(o.centroid_w()) +
      ", \"box_W\": {\"min\": " + vecJson(o.box_w().min()) +
      ", \"max\": " + vecJson(o.box_w().max()) +
      "}, \"voxel_count\": " + std::to_string(o.voxel_count()) +
      ", \"mean_belief\": " + jsonNumber(o.mean_belief(), 4) +
      (o.has_confidence() ? ", \"confidence\": " + jsonNumber(o.confidence(), 4) : "") +
      ", \"views\": " + std::to_string(o.views()) +
      ", \"view_spread_deg\": " + jsonNumber(o.view_spread_deg(), 1) +
      ", \"last_seen_sequence\": " + std::to_string(o.last_seen_sequence()) +
      ", \"last_seen_time_s\": " + jsonNumber(o.last_seen_time_s(), 3);
  if (with_distance) out += ", \"distance_m\": " + jsonNumber(o.distance_m(), 4);
  if (!truth.empty()) {
    const auto [t, d] = nearestTruthOf(truth, o);
    out += t ? ", \"truth\": {\"id\": \"" + jsonEscape(t->id) +
                   "\", \"distance_m\": " + jsonNumber(d, 4) + "}"
             : std::string(", \"truth\": null");
  }
  return out + "}";
}

/// The whole answer in JSON: the objects, then what the question's kind
/// adds (calibration, the voxel's beliefs, the box's histogram).
std::string queryJson(const std::string& session, const v1::QueryObjectsRequest& request,
                      const v1::QueryObjectsResponse& r,
                      const std::vector<ListedTruthObject>& truth) {
  std::string out = "{\"session\": \"" + jsonEscape(session) + "\", \"objects\": [";
  for (int i = 0; i < r.objects_size(); ++i)
    out += std::string(i ? ", " : "") + objectJson(r.objects(i), request.has_nearest(), truth);
  out += "]";
  if (request.has_by_class())
    out += std::string(", \"calibrated\": ") + (r.calibrated() ? "true" : "false");
  if (request.has_class_at_point()) {
    out += ", \"known\": " + std::string(r.known() ? "true" : "false") + ", \"beliefs\": [";
    for (int i = 0; i < r.beliefs_size(); ++i) {
      out += std::string(i ? ", " : "") +
             "{\"class_index\": " + std::to_string(r.beliefs(i).class_index()) +
             ", \"class_name\": \"" + jsonEscape(r.beliefs(i).class_name()) +
             "\", \"belief\": " + jsonNumber(r.beliefs(i).belief(), 4) + "}";
    }
    out += "]";
  }
  if (request.has_histogram()) {
    const auto counts = histogramByClassIndex(r);
    out += ", \"histogram\": {";
    for (std::size_t i = 0; i < counts.size(); ++i) {
      out += std::string(i ? ", " : "") + "\"" + jsonEscape(counts[i].class_name()) +
             "\": " + std::to_string(counts[i].voxels());
    }
    out += "}, \"class_counts\": [";
    for (std::size_t i = 0; i < counts.size(); ++i) {
      out += std::string(i ? ", " : "") +
             "{\"class_index\": " + std::to_string(counts[i].class_index()) +
             ", \"class_name\": \"" + jsonEscape(counts[i].class_name()) +
             "\", \"voxels\": " + std::to_string(counts[i].voxels()) + "}";
    }
    out += "]";
  }
  return out + "}";
}

/// --at: the voxel's class distribution.
void printClassAtPoint(const std::string& at, const v1::QueryObjectsResponse& r) {
  if (!r.known()) {
    std::printf("the voxel at %s is not mapped\n", at.c_str());
    return;
  }
  std::printf("voxel at %s:\n", at.c_str());
  for (const auto& b : r.beliefs())
    std::printf("  %-12s %6.3f\n", b.class_name().c_str(), b.belief());
}

/// --box: occupied voxels per class.
void printHistogram(const v1::QueryObjectsResponse& r) {
  std::printf("occupied voxels per class in the box:\n");
  for (const v1::ClassCount& c : histogramByClassIndex(r)) {
    const std::string index = r.class_counts().empty() ? "" : std::to_string(c.class_index());
    std::printf("  %3s %-12s %llu\n", index.c_str(), c.class_name().c_str(),
                static_cast<unsigned long long>(c.voxels()));
  }
}

/// The objects' table: a header, then one row per object with its distance
/// (--nearest) or the nearest true object (--truth).
void printObjectTable(const ArgParser& p, const v1::QueryObjectsRequest& request,
                      const v1::QueryObjectsResponse& r,
                      const std::vector<ListedTruthObject>& truth) {
  if (r.objects_size() == 0) {
    std::printf("no %s found in session %s\n", p.has("class") ? p.get("class").c_str() : "object",
                p.get("session").c_str());
  } else {
    if (request.has_by_class()) {
      std::printf("%s\n", r.calibrated()
                              ? "ranked by calibrated confidence"
                              : "no object calibration for this model: ranked by belief mass, "
                                "none dropped (semmap calibrate makes one)");
    }
    std::printf("%-3s %-10s %-26s %-54s %8s %7s %5s %5s %-16s %s\n", "#", "class", "centroid (m)",
                "box min .. max (m)", "voxels", "belief", "conf", "views", "last seen (seq, s)",
                request.has_nearest() ? "distance" : (truth.empty() ? "" : "true object  error"));
  }
  for (int i = 0; i < r.objects_size(); ++i) {
    const auto& o = r.objects(i);
    std::string extra;
    char buf[160];
    if (request.has_nearest()) {
      std::snprintf(buf, sizeof(buf), "%.3f m", o.distance_m());
      extra = buf;
    } else if (!truth.empty()) {
      const auto [t, d] = nearestTruthOf(truth, o);
      if (t) {
        std::snprintf(buf, sizeof(buf), "%-4s at (%6.3f, %6.3f, %6.3f)  %.1f cm", t->id.c_str(),
                      t->centroid_W.x(), t->centroid_W.y(), t->centroid_W.z(), 100.0 * d);
        extra = buf;
      } else {
        extra = "(no true object of this class)";
      }
    }
    const std::string box = vecText(o.box_w().min()) + " .. " + vecText(o.box_w().max());
    char conf[16] = "-";
    if (o.has_confidence()) std::snprintf(conf, sizeof(conf), "%.2f", o.confidence());
    char seen[32];
    std::snprintf(seen, sizeof(seen), "%llu, %.2f",
                  static_cast<unsigned long long>(o.last_seen_sequence()), o.last_seen_time_s());
    std::printf("%-3d %-10s %-26s %-54s %8llu %7.2f %5s %5u %-16s %s\n", i + 1,
                o.class_name().c_str(), vecText(o.centroid_w()).c_str(), box.c_str(),
                static_cast<unsigned long long>(o.voxel_count()), o.mean_belief(), conf, o.views(),
                seen, extra.c_str());
  }
}

/// The true objects of --class, listed after the answers.
void printTruthOfClass(const std::vector<ListedTruthObject>& truth, const std::string& class_name) {
  std::size_t n = 0;
  for (const auto& t : truth) n += equalsIgnoreCase(t.class_name, class_name) ? 1 : 0;
  std::printf("ground truth: %zu %s object%s\n", n, class_name.c_str(), n == 1 ? "" : "s");
  for (const auto& t : truth) {
    if (!equalsIgnoreCase(t.class_name, class_name)) continue;
    std::printf("    %-10s %-4s (%6.3f, %6.3f, %6.3f)\n", t.class_name.c_str(), t.id.c_str(),
                t.centroid_W.x(), t.centroid_W.y(), t.centroid_W.z());
  }
}

/// `semmap query` once its options parsed: check, read the truth, ask,
/// print.
Status queryObjects(const ArgParser& p) {
  SEMMAP_RETURN_IF_ERROR(checkQueryArgs(p));
  SEMMAP_ASSIGN_OR_RETURN(const std::vector<ListedTruthObject> truth, readQueryTruth(p));
  SEMMAP_ASSIGN_OR_RETURN(const v1::QueryObjectsRequest request, queryRequest(p));
  SEMMAP_ASSIGN_OR_RETURN(const auto c, connectFromArgs(p));
  SEMMAP_ASSIGN_OR_RETURN(const v1::QueryObjectsResponse r, c->queryObjects(request));
  if (p.flagSet("json")) {
    std::printf("%s\n", queryJson(p.get("session"), request, r, truth).c_str());
  } else if (request.has_class_at_point()) {
    printClassAtPoint(p.get("at"), r);
  } else if (request.has_histogram()) {
    printHistogram(r);
  } else {
    printObjectTable(p, request, r, truth);
    if (!truth.empty() && p.has("class") && !request.has_nearest())
      printTruthOfClass(truth, p.get("class"));
  }
  return okStatus();
}

int runQuery(const std::vector<std::string>& args) {
  ArgParser p = queryParser();
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (const Status s = queryObjects(p); !s.isOk()) return reportError("query", s);
  return kExitOk;
}

const char* cellStateName(v1::CellState state) {
  switch (state) {
    case v1::CELL_FREE:
      return "free";
    case v1::CELL_OCCUPIED:
      return "occupied";
    default:
      return "unknown";
  }
}

const char* rayOutcomeName(v1::RayOutcome outcome) {
  switch (outcome) {
    case v1::RAY_OCCUPIED:
      return "occupied";
    case v1::RAY_UNKNOWN:
      return "unknown";
    case v1::RAY_MAX_RANGE:
      return "max_range";
    default:
      return "left_map";
  }
}

// What "unknown" means in each mode, printed beside every answer so a human
// reading it makes the same distinction a planner must.
const char* unknownMeaning(v1::FreeSpaceMode mode) {
  switch (mode) {
    case v1::FREE_SPACE_FULL_RAY_CAST:
      return "unknown = never crossed by a ray";
    case v1::FREE_SPACE_CLEAR_SEEN_SURFACE:
      return "unknown = never seen as surface, observed free or not";
    default:
      return "no free space: unknown = not seen as surface";
  }
}

int runOccupancy(const std::vector<std::string>& args) {
  ArgParser p("semmap occupancy",
              "Ask a session's map what a planner needs: the state of a point (free / occupied / "
              "unknown), the cells of a box by state, or where a ray first meets an occupied "
              "cell. Every answer says the map's free-space mode: only a full_ray_cast map tells "
              "free from unknown.");
  addServerOptions(p);
  p.option("session", "ID", "the session to ask");
  p.option("point", "X,Y,Z", "the state of the cell at this world point (metres)");
  p.option("box", "X0,Y0,Z0,X1,Y1,Z1", "cells by state whose centres lie in this world box");
  p.option("ray-from", "X,Y,Z", "cast a ray from this world point ...");
  p.option("ray-dir", "X,Y,Z", "... along this direction (any length)");
  p.option("max-range", "M", "the ray's range, metres (0 = the server's default, 10)", "0");
  p.flag("through-unknown",
         "let the ray pass unknown cells (needed to find surfaces in a map without "
         "full_ray_cast)");
  p.flag("json", "print JSON");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  const char* cmd = "occupancy";
  if (!p.has("session"))
    return reportError(cmd, invalidArgumentError("--session: a session id is required"));
  const int kinds = (p.has("point") ? 1 : 0) + (p.has("box") ? 1 : 0) + (p.has("ray-from") ? 1 : 0);
  if (kinds != 1)
    return reportError(cmd, invalidArgumentError("give one of --point, --box or --ray-from"));
  if (p.has("ray-from") != p.has("ray-dir"))
    return reportError(cmd, invalidArgumentError("--ray-from and --ray-dir go together"));

  v1::QueryOccupancyRequest request;
  request.set_session_id(p.get("session"));
  if (p.has("point")) {
    auto point = parseVec3(p.get("point"), "--point");
    if (!point.isOk()) return reportError(cmd, point.status());
    convert::vecToProto(*point, request.mutable_point()->mutable_point_w());
  } else if (p.has("box")) {
    if (const Status s = parseBoxInto(p.get("box"), request.mutable_box()->mutable_box_w());
        !s.isOk())
      return reportError(cmd, s);
  } else {
    auto from = parseVec3(p.get("ray-from"), "--ray-from");
    if (!from.isOk()) return reportError(cmd, from.status());
    auto dir = parseVec3(p.get("ray-dir"), "--ray-dir");
    if (!dir.isOk()) return reportError(cmd, dir.status());
    auto range = p.getDouble("max-range");
    if (!range.isOk()) return reportError(cmd, range.status());
    auto* ray = request.mutable_ray();
    convert::vecToProto(*from, ray->mutable_origin_w());
    convert::vecToProto(*dir, ray->mutable_direction_w());
    ray->set_max_range_m(*range);  // range checks are the server's
    ray->set_ignore_unknown(p.flagSet("through-unknown"));
  }

  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError(cmd, c.status());
  auto response = (*c)->queryOccupancy(request);
  if (!response.isOk()) return reportError(cmd, response.status());
  const v1::QueryOccupancyResponse& r = *response;
  // The engine's names for the modes, as the options spell them.
  const std::string mode(toString(convert::freeSpaceModeFromProto(r.free_space_mode())));

  if (p.flagSet("json")) {
    std::string out = "{\"session\": \"" + jsonEscape(p.get("session")) +
                      "\", \"free_space_mode\": \"" + mode +
                      "\", \"voxel_size_m\": " + jsonNumber(r.voxel_size_m());
    if (r.has_point()) {
      const auto& a = r.point();
      out += ", \"state\": \"" + std::string(cellStateName(a.state())) +
             "\", \"occupancy_probability\": " + jsonNumber(a.occupancy_probability(), 4) +
             ", \"center\": " + vecJson(a.center_w()) + ", \"size_m\": " + jsonNumber(a.size_m());
      if (a.has_class()) {
        out += ", \"class\": \"" + jsonEscape(a.class_name()) +
               "\", \"class_belief\": " + jsonNumber(a.class_belief(), 4);
      }
    } else if (r.has_box()) {
      const auto& a = r.box();
      out += ", \"total\": " + std::to_string(a.total()) +
             ", \"occupied\": " + std::to_string(a.occupied()) +
             ", \"free\": " + std::to_string(a.free()) +
             ", \"unknown\": " + std::to_string(a.unknown());
    } else if (r.has_ray()) {
      const auto& a = r.ray();
      out += ", \"outcome\": \"" + std::string(rayOutcomeName(a.outcome())) +
             "\", \"distance_m\": " + jsonNumber(a.distance_m(), 4) +
             ", \"end\": " + vecJson(a.end_w()) + ", \"cell\": " + vecJson(a.cell_center_w()) +
             ", \"cells_traversed\": " + std::to_string(a.cells_traversed());
    }
    std::printf("%s}\n", out.c_str());
    return kExitOk;
  }
  if (r.has_point()) {
    const auto& a = r.point();
    std::printf("%s: %s (occupancy %.3f), cell %s, %.3f m", p.get("point").c_str(),
                cellStateName(a.state()), a.occupancy_probability(), vecText(a.center_w()).c_str(),
                a.size_m());
    if (a.has_class()) std::printf(", %s %.2f", a.class_name().c_str(), a.class_belief());
    std::printf("\n");
  } else if (r.has_box()) {
    const auto& a = r.box();
    std::printf("cells in the box: %llu occupied, %llu free, %llu unknown (%llu, %.3g m3 each)\n",
                static_cast<unsigned long long>(a.occupied()),
                static_cast<unsigned long long>(a.free()),
                static_cast<unsigned long long>(a.unknown()),
                static_cast<unsigned long long>(a.total()), a.cell_volume_m3());
  } else if (r.has_ray()) {
    const auto& a = r.ray();
    std::printf("ray: %s at %.3f m (%s), %u cells\n", rayOutcomeName(a.outcome()), a.distance_m(),
                vecText(a.end_w()).c_str(), a.cells_traversed());
  }
  std::printf("free-space mode %s: %s\n", mode.c_str(), unknownMeaning(r.free_space_mode()));
  return kExitOk;
}

int runBackproject(const std::vector<std::string>& args) {
  ArgParser p("semmap backproject",
              "Render a session's map into the views of a posed dataset: with each frame's depth "
              "(every pixel "
              "looks up its voxel, thesis 4.4.1) or, with --render, from the pose alone "
              "(z-buffered voxels).");
  addServerOptions(p);
  addDatasetOptions(p);
  p.option("session", "ID", "the session whose map is rendered");
  p.option("out", "DIR",
           "output folder (created): NAME-map-label.png, NAME-map-overlay.png, classes.txt");
  p.flag("render",
         "ignore the frames' depth and render the map (writes NAME-map-depth.png, millimetres)");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  const char* cmd = "backproject";
  if (!p.has("session"))
    return reportError(cmd, invalidArgumentError("--session: a session id is required"));
  if (!p.has("out"))
    return reportError(cmd, invalidArgumentError("--out: an output folder is required"));
  auto sources = openDatasets(p);
  if (!sources.isOk()) return reportError(cmd, sources.status());
  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError(cmd, c.status());
  auto session = (*c)->getSession(p.get("session"));
  if (!session.isOk()) return reportError(cmd, session.status());
  auto classes = convert::classTableFromProto(session->classes());
  if (!classes.isOk()) return reportError(cmd, classes.status());
  const std::string dir = p.get("out");
  if (const Status s = ensureDirectory(dir); !s.isOk()) return reportError(cmd, s);
  if (const Status s = classes->writeFile(dir + "/classes.txt"); !s.isOk())
    return reportError(cmd, s);
  const bool render = p.flagSet("render");
  Stopwatch clock;
  std::size_t frames = 0;
  std::uint64_t pixels = 0, with_belief = 0;
  for (const auto& source : *sources) {
    for (std::size_t i = 0; i < source->size(); ++i) {
      auto frame = source->read(i);
      if (!frame.isOk()) return reportError(cmd, frame.status());
      if (!frame->T_W_C) return reportError(cmd, invalidArgumentError(frame->name + ": no pose"));
      v1::BackProjectRequest request;
      request.set_session_id(p.get("session"));
      convert::cameraToProto(frame->camera, request.mutable_intrinsics());
      convert::poseToProto(*frame->T_W_C, request.mutable_t_w_c());
      if (!render) {
        const Status s = convert::depthToProto(frame->depth_m, v1::DepthImage::RAW_U16, 1000.0,
                                               request.mutable_depth());
        if (!s.isOk()) return reportError(cmd, s);
      }
      request.set_labelling(v1::LABELLING_ARGMAX);
      auto response = (*c)->backProject(request);
      if (!response.isOk()) return reportError(cmd, response.status().withContext(frame->name));
      auto decoded = convert::labellingFromProto(response->labelling());
      if (!decoded.isOk()) return reportError(cmd, decoded.status());
      const std::string base = dir + "/" + frame->name;
      if (const Status s =
              writeImage(base + "-map-label.png", labelsToFile(decoded->labels, *classes));
          !s.isOk()) {
        return reportError(cmd, s);
      }
      cv::Mat overlay(frame->height(), frame->width(), CV_8UC3);
      for (int y = 0; y < overlay.rows; ++y) {
        for (int x = 0; x < overlay.cols; ++x) {
          const cv::Vec3b rgb = frame->color.at<cv::Vec3b>(y, x);
          const std::uint16_t l = decoded->labels.at<std::uint16_t>(y, x);
          cv::Vec3b& bgr = overlay.at<cv::Vec3b>(y, x);
          if (l == kIgnoreLabel || l >= classes->size()) {
            for (int k = 0; k < 3; ++k) bgr[k] = static_cast<std::uint8_t>(rgb[2 - k] / 3);
          } else {
            const auto col = classes->color(l);
            for (int k = 0; k < 3; ++k)
              bgr[k] = static_cast<std::uint8_t>((rgb[2 - k] + 2 * col[2 - k]) / 3);
          }
        }
      }
      if (const Status s = writeImage(base + "-map-overlay.png", overlay); !s.isOk())
        return reportError(cmd, s);
      if (render && !response->rendered_depth_f32().empty()) {
        const std::string& bytes = response->rendered_depth_f32();
        if (bytes.size() !=
            static_cast<std::size_t>(frame->width()) * frame->height() * sizeof(float)) {
          return reportError(cmd, dataLossError("rendered depth of " + frame->name + " has " +
                                                std::to_string(bytes.size()) + " bytes"));
        }
        cv::Mat depth_f(frame->height(), frame->width(), CV_32FC1, const_cast<char*>(bytes.data()));
        cv::Mat depth_mm;
        depth_f.convertTo(depth_mm, CV_16UC1, 1000.0);
        if (const Status s = writeImage(base + "-map-depth.png", depth_mm); !s.isOk())
          return reportError(cmd, s);
      }
      pixels += static_cast<std::uint64_t>(frame->width()) * frame->height();
      with_belief += response->pixels_with_belief();
      ++frames;
    }
  }
  std::printf(
      "back-projected session %s into %zu views in %.1f s: %.1f %% of pixels have a belief; wrote "
      "%s\n",
      p.get("session").c_str(), frames, clock.elapsedS(),
      pixels ? 100.0 * static_cast<double>(with_belief) / static_cast<double>(pixels) : 0.0,
      dir.c_str());
  return kExitOk;
}

int runExport(const std::vector<std::string>& args) {
  ArgParser p(
      "semmap export",
      "Download a session's map: smap (lossless, importable with `semmap import`), ot "
      "(OctoMap ColorOcTree of the occupied voxels in class colours: octovis and stock "
      "OctoMap open it), bt (OctoMap binary occupancy .bt), semantic-ot (the full "
      "SemanticOcTree<4|8|16|32>_v2 with per-class beliefs: only programs linking the semmap map "
      "library read it, stock OctoMap refuses the type), ply (voxel cloud with class "
      "colour, label, confidence and prob_<class> per class), npz (NumPy arrays with "
      "per-class probabilities, see docs/map.md), json (objects) or png (top-down "
      "picture).");
  addServerOptions(p);
  p.option("session", "ID", "the session to export");
  p.option("format", "FMT", mapFileFormatList(), "smap");
  p.option("out", "FILE", "file to write");
  p.option("chunk-kib", "N", "chunk size the server streams in (KiB; 0 = its default)", "0");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  const char* cmd = "export";
  if (!p.has("session"))
    return reportError(cmd, invalidArgumentError("--session: a session id is required"));
  if (!p.has("out"))
    return reportError(cmd, invalidArgumentError("--out: an output file is required"));
  auto chunk = p.getInt("chunk-kib");
  if (!chunk.isOk() || *chunk < 0)
    return reportError(cmd, invalidArgumentError("--chunk-kib: must be ≥ 0"));
  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError(cmd, c.status());
  Stopwatch clock;
  auto bytes =
      (*c)->exportMap(p.get("session"), p.get("format"), static_cast<std::size_t>(*chunk) * 1024);
  if (!bytes.isOk()) return reportError(cmd, bytes.status());
  std::ofstream f(p.get("out"), std::ios::binary | std::ios::trunc);
  f.write(bytes->data(), static_cast<std::streamsize>(bytes->size()));
  f.close();
  if (!f) return reportError(cmd, internalError("cannot write " + p.get("out")));
  std::printf("exported session %s as %s: %s to %s in %.2f s\n", p.get("session").c_str(),
              p.get("format").c_str(), formatBytes(bytes->size()).c_str(), p.get("out").c_str(),
              clock.elapsedS());
  return kExitOk;
}

int runImport(const std::vector<std::string>& args) {
  ArgParser p("semmap import", "Upload a saved map file (smap) as a new session.");
  addServerOptions(p);
  p.option("file", "FILE", "the .smap file (from semmap export or SaveMap)");
  p.option("session", "ID", "session id to request (default: the server assigns one)", "");
  p.option(
      "model", "NAME",
      "model that labels further frames streamed into the session (must have the map's classes)",
      "");
  addFloorOptions(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  const char* cmd = "import";
  auto floor = readFloorOptions(p);
  if (!floor.isOk()) return reportError(cmd, floor.status());
  v1::FloorSpec floor_spec;
  convert::floorToProto(*floor, &floor_spec);
  if (!p.has("file"))
    return reportError(cmd, invalidArgumentError("--file: a map file is required"));
  std::ifstream f(p.get("file"), std::ios::binary);
  if (!f) return reportError(cmd, notFoundError("--file: cannot read " + p.get("file")));
  std::ostringstream buffer;
  buffer << f.rdbuf();
  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError(cmd, c.status());
  auto info = (*c)->importMap(buffer.str(), p.get("session"), p.get("model"), 1u << 20, floor_spec);
  if (!info.isOk()) return reportError(cmd, info.status().withContext(p.get("file")));
  std::printf("imported %s as session %s: %llu voxels, %s, model %s\n", p.get("file").c_str(),
              info->session_id().c_str(), static_cast<unsigned long long>(info->voxels()),
              formatBytes(info->memory_bytes()).c_str(),
              info->model().empty() ? "(none)" : info->model().c_str());
  return kExitOk;
}

const CommandRegistration kQuery({"query",
                                  "ask a session's map where objects are (\"where is the mug\")",
                                  &runQuery});
const CommandRegistration kOccupancy({"occupancy",
                                      "ask a session's map a planner's questions: free / occupied "
                                      "/ unknown at a point, in a box, along a ray",
                                      &runOccupancy});
const CommandRegistration kBackproject({"backproject",
                                        "render a session's map into the views of a posed dataset",
                                        &runBackproject});
const CommandRegistration kExport(
    {"export", "download a session's map (smap, ot, bt, semantic-ot, ply, npz, json, png)",
     &runExport});
const CommandRegistration kImport({"import", "upload a saved map file as a new session",
                                   &runImport});

}  // namespace

int runRemoteLabel(const ArgParser& p, const std::string& out_dir, LabelOutputWriter write) {
  const char* cmd = "label";
  if (!p.has("model"))
    return reportError(cmd, invalidArgumentError("--model: the server's model name is required"));
  auto batch = p.getInt("batch");
  if (!batch.isOk() || *batch < 1)
    return reportError(cmd, invalidArgumentError("--batch: must be ≥ 1"));
  auto sources = openDatasets(p);
  if (!sources.isOk()) return reportError(cmd, sources.status());
  auto c = connectFromArgs(p);
  if (!c.isOk()) return reportError(cmd, c.status());
  const std::string model = p.get("model");
  ClassTable classes;
  {
    auto models = (*c)->listModels();
    if (!models.isOk()) return reportError(cmd, models.status());
    bool found = false;
    for (const auto& m : *models) {
      if (m.name() != model) continue;
      auto table = convert::classTableFromProto(m.classes());
      if (!table.isOk()) return reportError(cmd, table.status());
      classes = std::move(*table);
      found = true;
    }
    if (!found)
      return reportError(cmd, notFoundError("--model: the server has no model '" + model + "'"));
  }
  if (const Status s = ensureDirectory(out_dir); !s.isOk()) return reportError(cmd, s);
  if (const Status s = classes.writeFile(out_dir + "/classes.txt"); !s.isOk())
    return reportError(cmd, s);

  Stopwatch clock;
  std::size_t frames = 0;
  double server_ms = 0;
  auto flush = [&](std::vector<RgbdFrame>& pending) -> Status {
    if (pending.empty()) return okStatus();
    v1::LabelBatchRequest request;
    request.set_model(model);
    // Full float: the files are the offline command's, bit for bit.
    request.set_labelling(v1::LABELLING_FLOAT);
    for (const RgbdFrame& frame : pending) {
      SEMMAP_RETURN_IF_ERROR(convert::frameToProto(
          frame, v1::ColorImage::RAW_RGB8, v1::DepthImage::RAW_F32, 1.0, request.add_frames()));
    }
    SEMMAP_ASSIGN_OR_RETURN(const std::vector<v1::LabelResult> results, (*c)->labelBatch(request));
    if (results.size() != pending.size()) {
      return dataLossError("LabelBatch returned " + std::to_string(results.size()) +
                           " results for " + std::to_string(pending.size()) + " frames");
    }
    for (const v1::LabelResult& r : results) {
      const RgbdFrame& frame = pending[r.index()];
      if (r.code() != 0) {
        return Status(convert::codeFromProto(r.code()), r.message()).withContext(frame.name);
      }
      SEMMAP_ASSIGN_OR_RETURN(const ClassProbabilityImage out,
                              convert::labellingFromProto(r.labelling()));
      server_ms += r.timings().total_ms();
      SEMMAP_RETURN_IF_ERROR(write(out_dir, frame, out, classes));
      ++frames;
    }
    pending.clear();
    return okStatus();
  };
  std::vector<RgbdFrame> pending;
  for (const auto& source : *sources) {
    for (std::size_t i = 0; i < source->size(); ++i) {
      auto frame = source->read(i);
      if (!frame.isOk()) return reportError(cmd, frame.status());
      pending.push_back(std::move(*frame));
      if (static_cast<int>(pending.size()) >= *batch) {
        if (const Status s = flush(pending); !s.isOk()) return reportError(cmd, s);
      }
    }
  }
  if (const Status s = flush(pending); !s.isOk()) return reportError(cmd, s);
  std::printf(
      "labelled %zu frames on %s with model %s into %s in %.1f s (server %.1f ms per frame)\n",
      frames, p.get("server").c_str(), model.c_str(), out_dir.c_str(), clock.elapsedS(),
      frames ? server_ms / static_cast<double>(frames) : 0.0);
  return kExitOk;
}

}  // namespace semmap::cli
