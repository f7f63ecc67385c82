// `semmap synth`: writes a synthetic posed, labelled RGB-D tabletop
// sequence in the TUM layout with labels, plus the ground-truth object list.
#include <cstdio>
#include <string>
#include <vector>

#include "cli/cli_util.h"
#include "semmap/core/timer.h"
#include "semmap/synth/sequence.h"

namespace semmap::cli {
namespace {

Result<bool> parseOnOff(const std::string& text, const std::string& option) {
  if (text == "on" || text == "true" || text == "1") return true;
  if (text == "off" || text == "false" || text == "0") return false;
  return invalidArgumentError("--" + option + ": expected on or off, got '" + text + "'");
}

Result<synth::SequenceOptions> optionsFromArgs(const ArgParser& p, std::uint64_t& seed) {
  synth::SequenceOptions o;
  if (p.get("scene") != "tabletop") {
    return invalidArgumentError("--scene: only 'tabletop' exists, got '" + p.get("scene") + "'");
  }
  SEMMAP_ASSIGN_OR_RETURN(const long long seed_value, parseInt(p.get("seed"), "--seed"));
  if (seed_value < 0) return invalidArgumentError("--seed must be ≥ 0, got " + p.get("seed"));
  seed = static_cast<std::uint64_t>(seed_value);
  SEMMAP_ASSIGN_OR_RETURN(o.trajectory.num_frames, p.getInt("frames"));
  SEMMAP_ASSIGN_OR_RETURN(o.trajectory.kind, synth::parseTrajectoryKind(p.get("trajectory")));
  SEMMAP_ASSIGN_OR_RETURN(o.width_px, p.getInt("width"));
  SEMMAP_ASSIGN_OR_RETURN(o.height_px, p.getInt("height"));
  SEMMAP_ASSIGN_OR_RETURN(o.scene.num_objects, p.getInt("objects"));
  SEMMAP_ASSIGN_OR_RETURN(o.trajectory.radius_m, p.getDouble("radius"));
  SEMMAP_ASSIGN_OR_RETURN(o.render.num_threads, p.getInt("threads"));
  SEMMAP_ASSIGN_OR_RETURN(const bool noise, parseOnOff(p.get("noise"), "noise"));
  if (!noise) o.noise = synth::SensorNoise::exact();
  SEMMAP_ASSIGN_OR_RETURN(o.scene.textured, parseOnOff(p.get("textures"), "textures"));
  for (const std::string& text : p.getAll("move-object")) {
    SEMMAP_ASSIGN_OR_RETURN(synth::ObjectMove move, synth::parseObjectMove(text));
    o.moves.push_back(move);
  }
  SEMMAP_RETURN_IF_ERROR(o.validate());
  return o;
}

int runSynth(const std::vector<std::string>& args) {
  ArgParser p("semmap synth",
              "Write a synthetic posed RGB-D tabletop sequence with exact ground truth: TUM layout "
              "with label/ and instance/ images, classes.txt, camera.txt, objects.json and "
              "objects.csv. The same seed gives byte-identical output.");
  p.option("out", "DIR", "output directory (created; must be empty unless --overwrite)");
  p.option("frames", "N", "number of frames", "100");
  p.option("seed", "S", "scene, trajectory and noise seed", "1");
  p.option("scene", "NAME", "scene family (tabletop)", "tabletop");
  p.option("trajectory", "KIND", "orbit, approach or handheld", "orbit");
  p.option("width", "W", "image width (Kinect intrinsics scaled)", "640");
  p.option("height", "H", "image height", "480");
  p.option("objects", "K", "objects on the table (every class appears when K >= 4)", "6");
  p.option("radius", "M", "orbit radius around the table centre, metres", "1.3");
  p.option("noise", "on|off",
           "Kinect-like depth noise, quantisation and dropout; off = exact depth", "on");
  p.option("textures", "on|off", "procedural textures (off: uniform colours)", "on");
  p.option("move-object", "ID:DX,DY,DZ",
           "translate object ID (metres) before rendering; repeatable");
  p.option("threads", "N", "render threads, 0 = all cores", "0");
  p.flag("overwrite", "write into a non-empty directory");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (!p.has("out"))
    return reportError("synth", invalidArgumentError("--out: an output directory is required"));

  std::uint64_t seed = 0;
  auto options = optionsFromArgs(p, seed);
  if (!options.isOk()) {
    reportError("synth", options.status());
    return kExitUsage;
  }
  Stopwatch clock;
  auto sequence = synth::makeSequence(*options, seed);
  if (!sequence.isOk()) return reportError("synth", sequence.status());
  auto summary = synth::writeSequence(*sequence, p.get("out"), p.flagSet("overwrite"));
  if (!summary.isOk()) return reportError("synth", summary.status());
  const double total_s = clock.elapsedS();

  std::printf("wrote %zu frames %dx%d (%s trajectory, seed %llu, noise %s) to %s\n",
              summary->frames, options->width_px, options->height_px,
              std::string(synth::trajectoryName(options->trajectory.kind)).c_str(),
              static_cast<unsigned long long>(seed), p.get("noise").c_str(), p.get("out").c_str());
  std::printf("objects:\n");
  for (const auto& g : sequence->groundTruth()) {
    std::printf(
        "  %2d %-6s centroid (%.3f, %.3f, %.3f) m  box (%.3f, %.3f, %.3f)-(%.3f, %.3f, %.3f)\n",
        g.instance_id, g.class_name.c_str(), g.centroid_W.x(), g.centroid_W.y(), g.centroid_W.z(),
        g.box_W.min().x(), g.box_W.min().y(), g.box_W.min().z(), g.box_W.max().x(),
        g.box_W.max().y(), g.box_W.max().z());
  }
  std::printf("valid depth %.1f%% of pixels\n", 100.0 * summary->valid_depth_fraction);
  std::printf("time %.2f s (render %.2f s, encode+write %.2f s), %.1f ms per frame\n", total_s,
              summary->render_s, summary->write_s,
              summary->frames ? 1000.0 * total_s / summary->frames : 0.0);
  return kExitOk;
}

CommandRegistration reg({"synth",
                         "write a synthetic labelled RGB-D tabletop sequence with ground truth",
                         &runSynth});

}  // namespace
}  // namespace semmap::cli
