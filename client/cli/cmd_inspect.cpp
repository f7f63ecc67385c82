// `semmap inspect DIR`: what a dataset holds (layout, frames, resolution,
// intrinsics, depth validity and range, poses, labels, instances). A
// regular file is a model and goes to the model inspector.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>
#include <system_error>
#include <vector>

#include "cli/cli_util.h"
#include "cli/inspect_model.h"
#include "semmap/core/json.h"
#include "semmap/datasets/dataset_summary.h"
#include "semmap/datasets/frame_source.h"

namespace semmap::cli {
namespace {

// Appends every part. Building strings by appending (never
// `"literal" + std::string`) also sidesteps GCC 12's false -Wrestrict.
template <typename... Parts>
void cat(std::string& out, const Parts&... parts) {
  (out.append(parts), ...);
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  cat(out, jsonEscape(s), "\"");
  return out;
}

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

std::string count(std::uint64_t v) {
  return std::to_string(v);
}
const char* boolText(bool b) {
  return b ? "true" : "false";
}

double percent(std::uint64_t part, std::uint64_t whole) {
  return whole ? 100.0 * double(part) / double(whole) : 0.0;
}

void printJson(const DatasetSummary& s, const std::string& scheme) {
  const auto& k = s.camera.intrinsics();
  std::string out = "{\n";
  cat(out, "  \"path\": ", quoted(s.path), ",\n");
  cat(out, "  \"format\": ", quoted(s.format), ",\n");
  if (s.format == "osd") cat(out, "  \"scheme\": ", quoted(scheme), ",\n");
  cat(out, "  \"frames\": ", count(s.frames), ",\n");
  cat(out, "  \"first_frame\": ", quoted(s.first_frame), ",\n");
  cat(out, "  \"last_frame\": ", quoted(s.last_frame), ",\n");
  cat(out, "  \"dropped_frames\": ", count(s.dropped_frames), ",\n");
  cat(out, "  \"dropped_reason\": ", quoted(s.dropped_reason), ",\n");
  cat(out, "  \"width\": ", count(static_cast<std::uint64_t>(k.width_px)), ",\n");
  cat(out, "  \"height\": ", count(static_cast<std::uint64_t>(k.height_px)), ",\n");
  cat(out, "  \"intrinsics\": {\"fx\": ", num(k.fx), ", \"fy\": ", num(k.fy),
      ", \"cx\": ", num(k.cx), ", \"cy\": ", num(k.cy), ", \"distortion\": [");
  for (std::size_t i = 0; i < k.distortion.size(); ++i)
    cat(out, i ? ", " : "", num(k.distortion[i]));
  cat(out, "], \"varies\": ", boolText(s.camera_varies), "},\n");
  cat(out, "  \"sampled_frames\": ", count(s.sampled_indices.size()), ",\n");
  cat(out, "  \"has_color\": ", boolText(s.has_color), ",\n");
  cat(out, "  \"depth\": {\"valid_fraction\": ", num(s.valid_fraction()),
      ", \"min_m\": ", num(s.depth_min_m), ", \"max_m\": ", num(s.depth_max_m),
      ", \"mean_m\": ", num(s.depth_mean_m), "},\n");
  cat(out, "  \"poses\": {\"present\": ", boolText(s.has_poses),
      ", \"posed_frames\": ", count(s.posed_frames),
      ", \"trajectory_length_m\": ", num(s.trajectory_length_m),
      ", \"trajectory_rotation_deg\": ", num(s.trajectory_rotation_rad * 180.0 / std::numbers::pi),
      "},\n");
  cat(out, "  \"labels\": ");
  if (!s.classes) {
    cat(out, "null,\n");
  } else {
    cat(out, "{\"labelled_frames\": ", count(s.labelled_frames),
        ", \"ignore_value\": ", count(static_cast<std::uint64_t>(s.classes->fileIgnoreValue())),
        ", \"ignore_pixels\": ", count(s.ignore_pixels), ", \"classes\": [");
    for (int c = 0; c < s.classes->size(); ++c) {
      const auto& info = s.classes->classes()[c];
      cat(out, c ? ", " : "", "{\"index\": ", count(static_cast<std::uint64_t>(c)),
          ", \"name\": ", quoted(info.name), ", \"rgb\": [", count(info.rgb[0]), ", ",
          count(info.rgb[1]), ", ", count(info.rgb[2]), "], \"pixels\": ", count(s.class_pixels[c]),
          "}");
    }
    cat(out, "]},\n");
  }
  cat(out, "  \"instances\": {\"frames\": ", count(s.instance_frames),
      ", \"max_per_frame\": ", count(s.max_instances_per_frame),
      ", \"mean_per_frame\": ", num(s.mean_instances_per_frame), "}\n}\n");
  std::fputs(out.c_str(), stdout);
}

void printText(const DatasetSummary& s, const std::string& scheme) {
  const auto& k = s.camera.intrinsics();
  std::printf("dataset     %s\n", s.path.c_str());
  std::printf("format      %s", s.format.c_str());
  if (s.format == "osd") std::printf(" (scheme %s)", scheme.c_str());
  std::printf("\n");
  std::printf("frames      %zu (%s .. %s)\n", s.frames, s.first_frame.c_str(),
              s.last_frame.c_str());
  if (s.dropped_frames > 0)
    std::printf("dropped     %zu: %s\n", s.dropped_frames, s.dropped_reason.c_str());
  std::printf("resolution  %dx%d\n", k.width_px, k.height_px);
  std::printf("intrinsics  fx %.6g  fy %.6g  cx %.6g  cy %.6g", k.fx, k.fy, k.cx, k.cy);
  if (s.camera.hasDistortion()) {
    std::printf("  k1 %.4g k2 %.4g p1 %.4g p2 %.4g k3 %.4g", k.distortion[0], k.distortion[1],
                k.distortion[2], k.distortion[3], k.distortion[4]);
  } else {
    std::printf("  (no distortion)");
  }
  std::printf("%s\n", s.camera_varies ? "  [varies between frames]" : "");
  if (s.sampled()) {
    std::printf("images      statistics sampled over %zu of %zu frames (--sample 0 reads all)\n",
                s.sampled_indices.size(), s.frames);
  } else {
    std::printf("images      statistics over all %zu frames\n", s.frames);
  }
  if (s.valid_depth > 0) {
    std::printf("depth       %.1f %% valid, %.3f .. %.3f m, mean %.3f m\n",
                100.0 * s.valid_fraction(), s.depth_min_m, s.depth_max_m, s.depth_mean_m);
  } else {
    std::printf("depth       no valid pixels\n");
  }
  std::printf("colour      %s\n", s.has_color ? "yes" : "no");
  if (s.has_poses) {
    std::printf("poses       %zu of %zu frames; trajectory %.3f m, %.1f deg of rotation\n",
                s.posed_frames, s.frames, s.trajectory_length_m,
                s.trajectory_rotation_rad * 180.0 / std::numbers::pi);
  } else {
    std::printf("poses       none\n");
  }
  if (!s.classes) {
    std::printf("labels      none\n");
  } else {
    std::uint64_t total = s.ignore_pixels;
    for (auto p : s.class_pixels) total += p;
    std::printf("labels      %d classes; %zu of %zu sampled frames labelled\n", s.classes->size(),
                s.labelled_frames, s.sampled_indices.size());
    std::printf("  %-5s %-16s %12s %8s\n", "index", "class", "pixels", "share");
    for (int c = 0; c < s.classes->size(); ++c) {
      std::printf(
          "  %-5d %-16s %12llu %7.2f%%\n", c, s.classes->name(static_cast<ClassId>(c)).c_str(),
          static_cast<unsigned long long>(s.class_pixels[c]), percent(s.class_pixels[c], total));
    }
    std::printf("  %-5d %-16s %12llu %7.2f%%\n", s.classes->fileIgnoreValue(),
                s.classes->ignoreName().c_str(), static_cast<unsigned long long>(s.ignore_pixels),
                percent(s.ignore_pixels, total));
  }
  if (s.instance_frames > 0) {
    std::printf("instances   %zu sampled frames; up to %zu per frame, mean %.2f\n",
                s.instance_frames, s.max_instances_per_frame, s.mean_instances_per_frame);
  } else {
    std::printf("instances   none\n");
  }
}

int runInspect(const std::vector<std::string>& args) {
  ArgParser p("semmap inspect",
              "Print what a dataset folder holds: layout, frames, resolution, intrinsics, depth "
              "range and validity, poses, labels and their class histogram, instances.");
  p.positional("DIR", "dataset folder (TUM, frame-NNNNNN or OSD-style layout)");
  p.option("frames", "SEL", "frames to use: ranges 0:249, indices, name patterns learn*", "");
  p.option("scheme", "S", "OSD class scheme: shape or object", "shape");
  p.option("labels", "DIR",
           "labels folder for the frame-NNNNNN layout (default: DIR-labels when it exists)", "");
  p.option("sample", "N", "image statistics from at most N evenly spaced frames (0 = all)",
           std::to_string(SummaryOptions::kDefaultMaxSampledFrames));
  p.option("threads", "N", "reader threads (0 = all cores)", "0");
  p.option("depth-units", "U",
           "depth units per metre (0 = the layout's default: TUM 5000, others 1000)", "0");
  p.option("min-depth", "M", "valid depth from M metres",
           std::to_string(DepthRange::kDefaultMinDepthM));
  p.option("max-depth", "M", "valid depth up to M metres",
           std::to_string(DepthRange::kDefaultMaxDepthM));
  p.option("max-time-diff", "S", "TUM association tolerance in seconds", "0.02");
  p.flag("json", "print JSON instead of text");
  if (int code = parseOrExit(p, args); code >= 0) return code;
  if (p.positionals().empty()) {
    std::fprintf(stderr, "semmap inspect: missing DIR\n\n%s", p.helpText().c_str());
    return kExitUsage;
  }
  const std::string path = p.positionals().front();
  const bool json = p.flagSet("json");

  std::error_code ec;
  if (std::filesystem::is_regular_file(path, ec)) {
    // A regular file is a forest model (classes, trees, training parameters).
    return inspectModelFile(path, json);
  }

  DatasetOptions options;
  auto usage = [](const Status& status) {
    std::fprintf(stderr, "semmap inspect: %s\n", status.message().c_str());
    return kExitUsage;
  };
  auto frames = FrameSelection::parse(p.get("frames"));
  if (!frames.isOk()) return usage(frames.status().withContext("--frames"));
  options.frames = *frames;
  options.scheme = p.get("scheme");
  options.labels_dir = p.get("labels");
  auto units = p.getDouble("depth-units");
  auto min_depth = p.getDouble("min-depth");
  auto max_depth = p.getDouble("max-depth");
  auto max_dt = p.getDouble("max-time-diff");
  auto sample = p.getInt("sample");
  auto threads = p.getInt("threads");
  for (const Status& s : {units.status(), min_depth.status(), max_depth.status(), max_dt.status(),
                          sample.status(), threads.status()}) {
    if (!s.isOk()) return usage(s);
  }
  options.depth_units_per_m = *units;
  options.depth_range.min_depth_m = static_cast<float>(*min_depth);
  options.depth_range.max_depth_m = static_cast<float>(*max_depth);
  options.max_time_difference_s = *max_dt;
  if (Status s = options.validate(); !s.isOk()) return usage(s);
  if (*sample < 0) return usage(invalidArgumentError("--sample must be >= 0"));
  SummaryOptions summary_options;
  summary_options.max_sampled_frames = static_cast<std::size_t>(*sample);
  summary_options.num_threads = *threads;
  if (Status s = summary_options.validate(); !s.isOk()) return usage(s);

  auto source = openDataset(path, options);
  if (!source.isOk()) return reportError("inspect", source.status());
  auto summary = summarizeDataset(**source, summary_options);
  if (!summary.isOk()) return reportError("inspect", summary.status());
  if (json) {
    printJson(*summary, options.scheme);
  } else {
    printText(*summary, options.scheme);
  }
  return kExitOk;
}

CommandRegistration reg({"inspect",
                         "print what a dataset holds (frames, resolution, depth, poses, labels)",
                         &runInspect});

}  // namespace
}  // namespace semmap::cli
