// `semmap map`: offline map tools. fuse a labelled-by-forest dataset into a
// map file; query it ("where is the mug"); export PLY / objects JSON /
// top-down PNG; render what a camera would see from a pose.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "cli/cli_util.h"
#include "cli/forest_cli.h"
#include "cli/map_options_cli.h"
#include "cli/object_query_cli.h"
#include "convert/maps.h"
#include "semmap/camera/pose.h"
#include "semmap/core/timer.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/forest/forest_io.h"
#include "semmap/map/map_export.h"
#include "semmap/map/map_index.h"
#include "semmap/map/map_query.h"
#include "semmap/map/map_view.h"
#include "semmap/map/semantic_map.h"
#include "semmap/mapper/mapper.h"

namespace semmap::cli {
namespace {

constexpr const char* kCmd = "map";

Result<std::vector<double>> parseNumbers(const std::string& text, std::size_t count,
                                         const std::string& what) {
  std::vector<double> out;
  for (const std::string& part : split(text, ',')) {
    SEMMAP_ASSIGN_OR_RETURN(const double v, parseDouble(std::string(trim(part)), what));
    out.push_back(v);
  }
  if (out.size() != count) {
    return invalidArgumentError(what + ": '" + text + "' needs " + std::to_string(count) +
                                " comma-separated numbers");
  }
  return out;
}

void printObject(std::size_t rank, const MapObject& o) {
  std::printf(
      "#%zu %s centroid (%.3f, %.3f, %.3f) m, box (%.3f, %.3f, %.3f)-(%.3f, %.3f, %.3f), %zu "
      "voxels, "
      "principal extents %.2f x %.2f x %.2f m, mean belief %.2f, max %.2f, mean margin %.2f, score "
      "%.1f, "
      "%llu observations, %s, %u views (spread %.0f deg, range %.2f m), last seen #%llu at %.2f "
      "s\n",
      rank, o.class_name.c_str(), o.centroid_W.x(), o.centroid_W.y(), o.centroid_W.z(),
      o.box_W.min().x(), o.box_W.min().y(), o.box_W.min().z(), o.box_W.max().x(), o.box_W.max().y(),
      o.box_W.max().z(), o.voxel_count, o.principal_extents_m.x(), o.principal_extents_m.y(),
      o.principal_extents_m.z(), o.mean_belief, o.max_belief, o.mean_margin, o.score,
      static_cast<unsigned long long>(o.observations), confidenceText(o).c_str(), o.views,
      static_cast<double>(o.view_spread_deg), static_cast<double>(o.mean_range_m),
      static_cast<unsigned long long>(o.last_seen_sequence), o.last_seen_time_s);
}

int runFuse(const std::vector<std::string>& args) {
  ArgParser p("semmap map fuse",
              "Label every frame of a posed dataset with a forest and fuse it into a map file.");
  p.option("data", "DIR", "posed dataset (TUM or frame-NNNNNN layout)");
  p.option("frames", "SEL", "frames to fuse (default: all)");
  p.option("model", "MODEL", "forest model file");
  p.option("out", "MAP", "map file to write (SemanticMap format)");
  p.option("octomap", "FILE", "also write a ColorOcTree .ot coloured by class, for octovis");
  addMapOptionFlags(p);  // the same flags as stream and sessions --create
  p.option("stride", "S", "label every S-th pixel (bilinear in between)", "1");
  p.option("threads", "N", "labelling threads, 0 = all cores", "0");
  addFloorOptions(p);
  addProgressOptions(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  for (const char* required : {"data", "model", "out"}) {
    if (!p.has(required))
      return reportError(kCmd, invalidArgumentError(std::string("--") + required + " is required"));
  }
  DatasetOptions dopt;
  if (p.has("frames")) {
    auto sel = FrameSelection::parse(p.get("frames"));
    if (!sel.isOk()) return reportError(kCmd, sel.status());
    dopt.frames = *sel;
  }
  auto source = openDataset(p.get("data"), dopt);
  if (!source.isOk()) return reportError(kCmd, source.status());
  if (!(*source)->hasPoses())
    return reportError(kCmd, invalidArgumentError(p.get("data") + ": frames have no poses"));
  auto forest = loadForest(p.get("model"));
  if (!forest.isOk()) return reportError(kCmd, forest.status());
  FastLabellerOptions lo;
  auto threads = p.getInt("threads");
  auto stride = p.getInt("stride");
  if (!threads.isOk()) return reportError(kCmd, threads.status());
  if (!stride.isOk()) return reportError(kCmd, stride.status());
  lo.threads = *threads;
  lo.stride = *stride;
  auto floor = readFloorOptions(p);
  if (!floor.isOk()) return reportError(kCmd, floor.status());
  lo.floor = *floor;
  auto labeller = FastLabeller::create(*forest, lo);
  if (!labeller.isOk()) return reportError(kCmd, labeller.status());
  // Through the wire's MapOptions and its one conversion, so a flag means
  // here what it means for a server session.
  auto wire_options = mapOptionsFromArgs(p);
  if (!wire_options.isOk()) return reportError(kCmd, wire_options.status());
  auto options = convert::mapOptionsFromProto(*wire_options, (*forest)->numClasses());
  if (!options.isOk()) return reportError(kCmd, options.status());
  const MapOptions& mo = *options;
  auto map = SemanticMap::create(mo, (*forest)->classes(), ModelInfo{p.get("model"), "forest"});
  if (!map.isOk()) return reportError(kCmd, map.status());
  Mapper mapper(std::move(*map), std::make_shared<const FastLabeller>(std::move(*labeller)));
  Stopwatch clock;
  ProgressReporter progress("map fuse", (*source)->size(), "frames", progressOptions(p));
  for (std::size_t i = 0; i < (*source)->size(); ++i) {
    auto frame = (*source)->read(i);
    if (!frame.isOk()) return reportError(kCmd, frame.status());
    auto labelling = mapper.label(*frame);
    if (!labelling.isOk()) return reportError(kCmd, labelling.status());
    if (const Status s = mapper.fuse(*frame, *labelling); !s.isOk()) return reportError(kCmd, s);
    progress.update(i + 1);
  }
  progress.finish();
  if (const Status s = mapper.map().save(p.get("out")); !s.isOk()) return reportError(kCmd, s);
  if (p.has("octomap")) {
    if (const Status s = mapper.map().writeOctovisColorTree(p.get("octomap")); !s.isOk())
      return reportError(kCmd, s);
  }
  std::printf(
      "fused %zu frames in %.1f s: %zu occupied voxels, %.0f bytes per occupied voxel -> %s\n",
      (*source)->size(), clock.elapsedS(), mapper.map().counts().occupied_voxels,
      mapper.map().bytesPerOccupiedVoxel(), p.get("out").c_str());
  return kExitOk;
}

int runQuery(const std::vector<std::string>& args) {
  ArgParser p("semmap map query",
              "Where is the mug: objects of a class, best first; or the class distribution at "
              "a point, the nearest object of a class, a class histogram in a box.");
  p.option("map", "MAP", "map file");
  p.option("class", "NAME", "list the objects of this class (best first)");
  p.option("at", "X,Y,Z", "print the class distribution of the voxel at this world point");
  p.option("nearest", "X,Y,Z", "with --class: the object of that class nearest to this point");
  p.option("box", "X0,Y0,Z0,X1,Y1,Z1",
           "print the class histogram of the voxels inside this world box");
  p.option("json", "FILE", "with --class: write the objects as JSON");
  addObjectQueryOptions(p);
  addConfidenceOptions(p, false);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (!p.has("map")) return reportError(kCmd, invalidArgumentError("--map is required"));
  auto calibration = loadCalibrationOption(p, "");
  if (!calibration.isOk()) return reportError(kCmd, calibration.status());
  auto confidence = readConfidenceOptions(p);
  if (!confidence.isOk()) return reportError(kCmd, confidence.status());
  auto map = SemanticMap::load(p.get("map"));
  if (!map.isOk()) return reportError(kCmd, map.status());
  auto qopt = readObjectQueryOptions(p);
  if (!qopt.isOk()) return reportError(kCmd, qopt.status());
  Stopwatch clock;
  const MapIndex index = MapIndex::build(*map);
  std::printf("%zu occupied voxels indexed in %.1f ms\n", index.size(), clock.elapsedMs());
  const ClassTable& classes = map->classTable();
  if (p.has("at")) {
    auto xyz = parseNumbers(p.get("at"), 3, "--at");
    if (!xyz.isOk()) return reportError(kCmd, xyz.status());
    auto dist = classDistributionAt(index, Eigen::Vector3d((*xyz)[0], (*xyz)[1], (*xyz)[2]));
    if (!dist.isOk()) return reportError(kCmd, dist.status());
    for (std::size_t c = 0; c < dist->size(); ++c) {
      std::printf("  %-14s %.4f\n", classes.name(static_cast<ClassId>(c)).c_str(), (*dist)[c]);
    }
  }
  if (p.has("box")) {
    auto b = parseNumbers(p.get("box"), 6, "--box");
    if (!b.isOk()) return reportError(kCmd, b.status());
    auto h = classHistogram(index,
                            Eigen::AlignedBox3d(Eigen::Vector3d((*b)[0], (*b)[1], (*b)[2]),
                                                Eigen::Vector3d((*b)[3], (*b)[4], (*b)[5])),
                            qopt->min_belief);
    if (!h.isOk()) return reportError(kCmd, h.status());
    std::printf("%zu voxels in the box\n", h->total);
    for (std::size_t c = 0; c < h->voxels.size(); ++c) {
      std::printf("  %-14s %8zu voxels, belief mass %.1f\n",
                  classes.name(static_cast<ClassId>(c)).c_str(), h->voxels[c], h->belief_mass[c]);
    }
  }
  if (p.has("class")) {
    auto c = map->classTable().require(p.get("class"), "--class");
    if (!c.isOk()) return reportError(kCmd, c.status());
    if (p.has("nearest")) {
      auto xyz = parseNumbers(p.get("nearest"), 3, "--nearest");
      if (!xyz.isOk()) return reportError(kCmd, xyz.status());
      double distance = 0.0;
      auto o = nearestObject(index, *c, Eigen::Vector3d((*xyz)[0], (*xyz)[1], (*xyz)[2]), *qopt,
                             &distance);
      if (!o.isOk()) return reportError(kCmd, o.status());
      std::printf("nearest %s at %.3f m:\n", p.get("class").c_str(), distance);
      printObject(1, *o);
    } else {
      clock.reset();
      auto objects = findObjects(index, *c, *qopt);
      if (!objects.isOk()) return reportError(kCmd, objects.status());
      const ObjectCalibration* cal = *calibration ? &**calibration : nullptr;
      if (const auto ranked = rankByConfidence(cal, *confidence, &*objects); !ranked.isOk())
        return reportError(kCmd, ranked.status());
      std::printf("%zu %s objects (%.2f ms)%s:\n", objects->size(), p.get("class").c_str(),
                  clock.elapsedMs(),
                  cal == nullptr ? ""
                  : confidence->all
                      ? ", ranked by confidence"
                      : ", ranked by confidence, those below --min-confidence dropped");
      if (cal == nullptr) std::printf("%s\n", kNoCalibrationNote);
      for (std::size_t k = 0; k < objects->size(); ++k) printObject(k + 1, (*objects)[k]);
      if (p.has("json")) {
        if (const Status s = writeObjectsJson(*objects, classes, map->voxelSizeM(), p.get("json"));
            !s.isOk()) {
          return reportError(kCmd, s);
        }
      }
    }
  }
  return kExitOk;
}

int runExport(const std::vector<std::string>& args) {
  ArgParser p("semmap map export",
              "Write the map as a PLY point cloud, NumPy arrays, OctoMap trees, its objects as "
              "JSON, a top-down PNG (the formats of `semmap export`).");
  p.option("map", "MAP", "map file");
  p.option("ply", "FILE",
           "PLY of the occupied voxels (centre, class colour, label, confidence, prob_<class> per "
           "class)");
  p.option("npz", "FILE", "NumPy .npz of the occupied voxels with per-class probabilities");
  p.option("ot", "FILE", "OctoMap ColorOcTree .ot in class colours (octovis, stock OctoMap)");
  p.option("bt", "FILE", "OctoMap binary occupancy .bt");
  p.option("semantic-ot", "FILE",
           "OctoMap .ot of the full semantic tree, SemanticOcTree<4|8|16|32>_v2 by the class "
           "count (read only by the semmap map library)");
  p.flag("ascii", "PLY in ASCII instead of binary little-endian");
  p.option("objects", "FILE", "JSON list of the objects of every non-background class");
  p.option("topdown", "FILE", "top-down PNG coloured by class with the object boxes");
  p.option("max-z", "M",
           "leave voxels above this height out of the top-down picture (e.g. the ceiling)");
  p.option("pixels-per-m", "N", "top-down scale",
           std::to_string(TopDownOptions::kDefaultPixelsPerM));
  addObjectQueryOptions(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (!p.has("map")) return reportError(kCmd, invalidArgumentError("--map is required"));
  auto map = SemanticMap::load(p.get("map"));
  if (!map.isOk()) return reportError(kCmd, map.status());
  auto qopt = readObjectQueryOptions(p);
  if (!qopt.isOk()) return reportError(kCmd, qopt.status());
  const MapIndex index = MapIndex::build(*map);
  if (p.has("ply")) {
    PlyExportOptions po;
    po.encoding = p.flagSet("ascii") ? PlyEncoding::kAscii : PlyEncoding::kBinaryLittleEndian;
    if (const Status s = writePly(index, p.get("ply"), po); !s.isOk()) return reportError(kCmd, s);
  }
  if (p.has("npz")) {
    if (const Status s = writeVoxelArraysNpz(index, p.get("npz")); !s.isOk())
      return reportError(kCmd, s);
  }
  if (p.has("ot")) {
    if (const Status s = map->writeOctovisColorTree(p.get("ot")); !s.isOk())
      return reportError(kCmd, s);
  }
  if (p.has("bt")) {
    if (const Status s = map->writeOccupancyBinaryTree(p.get("bt")); !s.isOk())
      return reportError(kCmd, s);
  }
  if (p.has("semantic-ot")) {
    if (const Status s = map->writeOctomapTree(p.get("semantic-ot")); !s.isOk())
      return reportError(kCmd, s);
  }
  std::vector<MapObject> objects;
  for (int c = 1; c < map->numClasses(); ++c) {
    auto found = findObjects(index, static_cast<ClassId>(c), *qopt);
    if (!found.isOk()) return reportError(kCmd, found.status());
    objects.insert(objects.end(), found->begin(), found->end());
  }
  if (p.has("objects")) {
    if (const Status s =
            writeObjectsJson(objects, map->classTable(), map->voxelSizeM(), p.get("objects"));
        !s.isOk()) {
      return reportError(kCmd, s);
    }
  }
  if (p.has("topdown")) {
    TopDownOptions to;
    auto ppm = p.getDouble("pixels-per-m");
    if (!ppm.isOk()) return reportError(kCmd, ppm.status());
    to.pixels_per_m = *ppm;
    if (p.has("max-z")) {
      auto z = p.getDouble("max-z");
      if (!z.isOk()) return reportError(kCmd, z.status());
      to.max_z_m = *z;
    }
    if (const Status s = writeTopDownPng(index, objects, p.get("topdown"), to); !s.isOk())
      return reportError(kCmd, s);
  }
  std::printf("%zu occupied voxels, %zu objects exported\n", index.size(), objects.size());
  return kExitOk;
}

int runRender(const std::vector<std::string>& args) {
  ArgParser p("semmap map render",
              "Render the labels, confidence and depth the map shows from a camera pose.");
  p.option("map", "MAP", "map file");
  p.option("pose", "TX,TY,TZ,QX,QY,QZ,QW", "camera pose T_W_C (TUM order)");
  p.option("intrinsics", "W,H,FX,FY,CX,CY", "pinhole intrinsics", "640,480,525,525,319.5,239.5");
  p.option("labels", "FILE", "PNG of the rendered labels coloured by class");
  p.option("depth", "FILE", "16-bit PNG of the rendered depth in millimetres");
  p.option("threads", "N", "threads, 0 = all cores", "1");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (!p.has("map") || !p.has("pose"))
    return reportError(kCmd, invalidArgumentError("--map and --pose are required"));
  auto map = SemanticMap::load(p.get("map"));
  if (!map.isOk()) return reportError(kCmd, map.status());
  auto pose_values = parseNumbers(p.get("pose"), 7, "--pose");
  if (!pose_values.isOk()) return reportError(kCmd, pose_values.status());
  const auto& q = *pose_values;
  auto pose =
      poseFromTranslationQuaternion(Eigen::Vector3d(q[0], q[1], q[2]), q[3], q[4], q[5], q[6]);
  if (!pose.isOk()) return reportError(kCmd, pose.status());
  auto k = parseNumbers(p.get("intrinsics"), 6, "--intrinsics");
  if (!k.isOk()) return reportError(kCmd, k.status());
  auto camera = PinholeCamera::create(static_cast<int>((*k)[0]), static_cast<int>((*k)[1]), (*k)[2],
                                      (*k)[3], (*k)[4], (*k)[5]);
  if (!camera.isOk()) return reportError(kCmd, camera.status());
  ViewRenderOptions ro;
  auto threads = p.getInt("threads");
  if (!threads.isOk()) return reportError(kCmd, threads.status());
  ro.threads = *threads;
  const MapIndex index = MapIndex::build(*map);
  Stopwatch clock;
  auto view = renderView(index, *camera, *pose, ro);
  if (!view.isOk()) return reportError(kCmd, view.status());
  const double ms = clock.elapsedMs();
  if (p.has("labels")) {
    cv::Mat rgb = colorizeLabels(view->labels, map->classTable()), bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (const Status s = writeImage(p.get("labels"), bgr); !s.isOk()) return reportError(kCmd, s);
  }
  if (p.has("depth")) {
    if (const Status s = writeImage(p.get("depth"), depthToU16(view->depth_m, 1000.0)); !s.isOk()) {
      return reportError(kCmd, s);
    }
  }
  std::printf("rendered %dx%d in %.2f ms: %zu voxels drawn, %zu pixels covered\n", camera->width(),
              camera->height(), ms, view->voxels_drawn, view->pixels_covered);
  return kExitOk;
}

int runMap(const std::vector<std::string>& args) {
  const char* usage =
      "usage: semmap map <fuse|query|export|render> [options]   (--help after the action for its "
      "options)\n";
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::fputs(usage, args.empty() ? stderr : stdout);
    return args.empty() ? kExitUsage : kExitOk;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "fuse") return runFuse(rest);
  if (args[0] == "query") return runQuery(rest);
  if (args[0] == "export") return runExport(rest);
  if (args[0] == "render") return runRender(rest);
  std::fprintf(stderr, "semmap map: unknown action '%s'\n%s", args[0].c_str(), usage);
  return kExitUsage;
}

static CommandRegistration reg(
    {"map",
     "offline map tools: fuse a dataset, query objects, export PLY/NPZ/OctoMap/JSON/PNG, render",
     &runMap});

}  // namespace
}  // namespace semmap::cli
