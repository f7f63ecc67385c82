// `semmap floor`: the world's up axis and floor height of a posed,
// labelled sequence (issue 23), fitted to its floor-labelled pixels, and
// printed as the --up/--floor-height flags that train, eval3d and a
// session take. Fit it on the training split only.
#include <cstdio>
#include <string>

#include "cli/cli_util.h"
#include "cli/forest_cli.h"
#include "semmap/eval/floor_fit.h"

namespace semmap::cli {
namespace {

int runFloor(const std::vector<std::string>& args) {
  ArgParser p("semmap floor",
              "Fit the floor plane of a posed, labelled sequence to its floor pixels and print "
              "the --up X,Y,Z --floor-height M flags for the height feature family.");
  addDatasetOptions(p);
  p.option("class", "NAME", "the floor's class name", "floor");
  p.option("pixel-step", "N", "every N-th pixel in x and y", "4");
  p.option("inlier-distance", "M", "refit without points farther from the plane (metres)", "0.05");
  p.flag("json", "print JSON");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  const char* cmd = "floor";
  auto sources = openDatasets(p);
  if (!sources.isOk()) return reportError(cmd, sources.status());
  if (sources->size() != 1)
    return reportError(cmd, invalidArgumentError("--data: give exactly one sequence"));
  const FrameSource& source = *sources->front();
  if (!source.classTable())
    return reportError(
        cmd, invalidArgumentError("--data " + source.path() + ": no labels (give --labels)"));
  auto floor_class = source.classTable()->require(p.get("class"), "--class");
  if (!floor_class.isOk()) return reportError(cmd, floor_class.status());
  FloorFitOptions o;
  auto step = p.getInt("pixel-step");
  if (!step.isOk()) return reportError(cmd, step.status());
  o.pixel_step = *step;
  auto inlier = p.getDouble("inlier-distance");
  if (!inlier.isOk()) return reportError(cmd, inlier.status());
  o.inlier_distance_m = *inlier;
  auto fit = fitFloor(source, *floor_class, o);
  if (!fit.isOk()) return reportError(cmd, fit.status());
  const Eigen::Vector3d& up = fit->up_W;
  if (p.flagSet("json")) {
    std::printf(
        "{\"up_w\": [%.6f, %.6f, %.6f], \"floor_height_m\": %.4f, \"points\": %zu, "
        "\"frames\": %zu, \"rms_m\": %.4f}\n",
        up.x(), up.y(), up.z(), fit->floor_height_m, fit->points, fit->frames, fit->rms_m);
    return kExitOk;
  }
  std::printf("floor of %s: %zu points from %zu of %zu frames, RMS %.1f mm from the plane\n",
              source.path().c_str(), fit->points, fit->frames, source.size(), 1000.0 * fit->rms_m);
  std::printf("--up %.6f,%.6f,%.6f --floor-height %.4f\n", up.x(), up.y(), up.z(),
              fit->floor_height_m);
  return kExitOk;
}

const CommandRegistration kRegistration{
    {"floor", "fit the floor plane of a labelled sequence (--up/--floor-height)", runFloor}};

}  // namespace
}  // namespace semmap::cli
