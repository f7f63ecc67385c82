#include "semmap/datasets/tum_reader.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iterator>
#include <queue>
#include <tuple>
#include <utility>
#include <vector>

#include "dataset_io.h"
#include "semmap/camera/pose.h"
#include "semmap/core/strings.h"
#include "semmap/datasets/camera_file.h"
#include "semmap/datasets/tum_writer.h"

namespace semmap {
namespace {
namespace fs = std::filesystem;
using namespace internal;

// Slack on the association tolerance so stamps printed with six decimals
// (TUM's own format) compare as the decimal values they stand for.
constexpr double kAssociationSlackS = 1e-9;

struct TumFrame {
  std::string name;
  double timestamp_s = 0.0;
  std::string depth_path;
  std::string color_path;
  std::optional<Eigen::Isometry3d> T_W_C;
  std::string label_path;
  std::string instance_path;
};

class TumSource final : public FolderSource<TumFrame> {
 public:
  TumSource() : FolderSource(kTumDepthUnitsPerM) {}

  std::string format() const override { return "tum"; }
  bool hasPoses() const override { return has_poses_; }

  Result<std::optional<Eigen::Isometry3d>> readPose(std::size_t index) const override {
    SEMMAP_RETURN_IF_ERROR(checkIndex(index));
    return frames_[index].T_W_C;
  }

  Result<RgbdFrame> read(std::size_t index) const override {
    SEMMAP_RETURN_IF_ERROR(checkIndex(index));
    const TumFrame& f = frames_[index];
    RgbdFrame frame;
    frame.name = f.name;
    frame.timestamp_s = f.timestamp_s;
    frame.camera = camera_;
    frame.T_W_C = f.T_W_C;
    SEMMAP_ASSIGN_OR_RETURN(frame.depth_m, readDepthForCamera(f.depth_path, units_per_m_, range_,
                                                              camera_, camera_source_ + " says"));
    SEMMAP_ASSIGN_OR_RETURN(frame.color,
                            readColorForDepth(f.color_path, frame.depth_m, f.depth_path));
    if (!f.label_path.empty()) {
      SEMMAP_ASSIGN_OR_RETURN(frame.labels,
                              readLabelsForDepth(f.label_path, *classes_, frame.depth_m));
    }
    if (!f.instance_path.empty()) {
      SEMMAP_ASSIGN_OR_RETURN(frame.instances,
                              readInstancesForDepth(f.instance_path, frame.depth_m));
    }
    SEMMAP_RETURN_IF_ERROR(frame.validate());
    return frame;
  }

  bool has_poses_ = false;
};

std::vector<double> stampsOf(const std::vector<TumListEntry>& entries) {
  std::vector<double> stamps;
  stamps.reserve(entries.size());
  for (const auto& e : entries) stamps.push_back(e.timestamp_s);
  return stamps;
}

std::string seconds(double s) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g s", s);
  return buffer;
}

}  // namespace

Result<std::vector<TumListEntry>> readTumList(const std::string& path) {
  SEMMAP_ASSIGN_OR_RETURN(std::string text, readTextFile(path));
  return parseTumList(text, path);
}

Result<std::vector<TumListEntry>> parseTumList(std::string_view text, std::string_view source) {
  const std::string path(source);
  std::vector<TumListEntry> entries;
  const auto lines = linesOf(std::string(text));
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto fields = fieldsOf(lines[i]);
    if (fields.empty()) continue;
    const std::string at = path + ":" + std::to_string(i + 1);
    if (fields.size() != 2) {
      return invalidArgumentError(at + ": expected 'timestamp filename', got " +
                                  std::to_string(fields.size()) + " fields");
    }
    SEMMAP_ASSIGN_OR_RETURN(double t, parseDouble(fields[0], at + ": timestamp"));
    if (!std::isfinite(t))
      return invalidArgumentError(at + ": timestamp '" + fields[0] + "' is not finite");
    entries.push_back({t, fields[0], fields[1], static_cast<int>(i + 1)});
  }
  std::stable_sort(
      entries.begin(), entries.end(),
      [](const TumListEntry& a, const TumListEntry& b) { return a.timestamp_s < b.timestamp_s; });
  return entries;
}

Result<std::vector<TumPoseEntry>> readTumTrajectory(const std::string& path) {
  SEMMAP_ASSIGN_OR_RETURN(std::string text, readTextFile(path));
  return parseTumTrajectory(text, path);
}

Result<std::vector<TumPoseEntry>> parseTumTrajectory(std::string_view text,
                                                     std::string_view source) {
  const std::string path(source);
  std::vector<TumPoseEntry> poses;
  const auto lines = linesOf(std::string(text));
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto fields = fieldsOf(lines[i]);
    if (fields.empty()) continue;
    const std::string at = path + ":" + std::to_string(i + 1);
    if (fields.size() != 8) {
      return invalidArgumentError(at + ": expected 'timestamp tx ty tz qx qy qz qw', got " +
                                  std::to_string(fields.size()) + " fields");
    }
    double v[8];
    for (int k = 0; k < 8; ++k) {
      SEMMAP_ASSIGN_OR_RETURN(v[k],
                              parseDouble(fields[k], at + ": pose value " + std::to_string(k + 1)));
    }
    if (!std::isfinite(v[0]))
      return invalidArgumentError(at + ": timestamp '" + fields[0] + "' is not finite");
    auto T =
        poseFromTranslationQuaternion(Eigen::Vector3d(v[1], v[2], v[3]), v[4], v[5], v[6], v[7]);
    if (!T.isOk()) return T.status().withContext(at);
    poses.push_back({v[0], *T});
  }
  std::stable_sort(poses.begin(), poses.end(), [](const TumPoseEntry& a, const TumPoseEntry& b) {
    return a.timestamp_s < b.timestamp_s;
  });
  return poses;
}

std::vector<std::optional<std::size_t>> associateTimestamps(const std::vector<double>& reference,
                                                            const std::vector<double>& candidates,
                                                            double max_difference_s,
                                                            bool one_to_one) {
  std::vector<std::optional<std::size_t>> match(reference.size());
  const double limit = max_difference_s + kAssociationSlackS;
  if (!one_to_one) {
    for (std::size_t i = 0; i < reference.size(); ++i) {
      const auto it = std::lower_bound(candidates.begin(), candidates.end(), reference[i]);
      std::optional<std::size_t> best;
      double best_dt = limit;
      for (auto c : {it, it == candidates.begin() ? candidates.end() : std::prev(it)}) {
        if (c == candidates.end()) continue;
        const double dt = std::abs(*c - reference[i]);
        if (dt <= best_dt) {
          if (best && dt == best_dt) continue;  // keep the earlier of two equidistant stamps
          best_dt = dt;
          best = static_cast<std::size_t>(c - candidates.begin());
        }
      }
      match[i] = best;
    }
    return match;
  }
  // associate.py's greedy matching (all pairs within the window, smallest
  // |Δt| first, ties by reference then candidate index, each side used once)
  // without listing the pairs, which for a list of repeated stamps are n²
  // (a 1 MB file of one stamp asked for tens of gigabytes). Each reference
  // keeps one entry in a heap: its nearest unused candidate; when that
  // candidate is taken first, the entry is renewed with the next nearest,
  // whose |Δt| is no smaller, so entries leave the heap in the order of the
  // sorted pair list. Used candidates are skipped in both directions with
  // path-compressed links.
  const std::size_t n = candidates.size();
  std::vector<std::size_t> right_link(n + 1), left_link(n + 1);
  for (std::size_t j = 0; j <= n; ++j) right_link[j] = left_link[j] = j;
  // The root of j's chain of links, compressing the path on the way.
  auto root = [](std::vector<std::size_t>& link, std::size_t j) {
    std::size_t r = j;
    while (link[r] != r) r = link[r];
    while (link[j] != r) j = std::exchange(link[j], r);
    return r;
  };
  // Smallest unused index ≥ j, n if none.
  auto nextUnusedRight = [&](std::size_t j) { return root(right_link, j); };
  // Largest unused index < p, as that index + 1; 0 if none.
  auto nextUnusedLeft = [&](std::size_t p) { return root(left_link, p); };
  using Pair = std::tuple<double, std::size_t, std::size_t>;  // |Δt|, reference, candidate
  std::priority_queue<Pair, std::vector<Pair>, std::greater<>> heap;
  auto pushNearestUnused = [&](std::size_t i) {
    const double r = reference[i];
    const auto split = static_cast<std::size_t>(
        std::lower_bound(candidates.begin(), candidates.end(), r) - candidates.begin());
    const std::size_t right = nextUnusedRight(split);
    const std::size_t left_plus_one = nextUnusedLeft(split);
    const double dt_right = right < n ? candidates[right] - r : limit + 1.0;
    const double dt_left = left_plus_one > 0 ? r - candidates[left_plus_one - 1] : limit + 1.0;
    // On a tie the smaller index, as the sorted pair list orders them: the
    // left candidate, and among repeated stamps the first one unused.
    if (dt_left <= dt_right && dt_left <= limit) {
      const double value = candidates[left_plus_one - 1];
      const auto first_equal = static_cast<std::size_t>(
          std::lower_bound(candidates.begin(), candidates.end(), value) - candidates.begin());
      heap.emplace(dt_left, i, nextUnusedRight(first_equal));
    } else if (dt_right <= limit) {
      heap.emplace(dt_right, i, right);
    }
  };
  for (std::size_t i = 0; i < reference.size(); ++i) pushNearestUnused(i);
  while (!heap.empty()) {
    const auto [dt, i, j] = heap.top();
    heap.pop();
    if (nextUnusedRight(j) != j) {  // taken by a closer pair since
      pushNearestUnused(i);
      continue;
    }
    match[i] = j;
    right_link[j] = j + 1;
    left_link[j + 1] = j;
  }
  return match;
}

Result<std::unique_ptr<FrameSource>> openTumDataset(const std::string& dir,
                                                    const DatasetOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  const fs::path root(dir);
  if (!isDirectory(root)) return notFoundError("TUM sequence " + dir + " is not a directory");
  const std::string rgb_txt = (root / "rgb.txt").string();
  const std::string depth_txt = (root / "depth.txt").string();
  const std::string gt_txt = (root / "groundtruth.txt").string();
  SEMMAP_ASSIGN_OR_RETURN(auto rgb, readTumList(rgb_txt));
  SEMMAP_ASSIGN_OR_RETURN(auto depth, readTumList(depth_txt));
  if (depth.empty()) return invalidArgumentError(depth_txt + " lists no depth images");
  if (rgb.empty()) return invalidArgumentError(rgb_txt + " lists no colour images");

  auto source = std::make_unique<TumSource>();
  source->dir_ = dir;
  source->range_ = options.depth_range;
  if (options.depth_units_per_m > 0.0) source->units_per_m_ = options.depth_units_per_m;

  const double tol = options.max_time_difference_s;
  const auto depth_stamps = stampsOf(depth);
  const auto color_match = associateTimestamps(depth_stamps, stampsOf(rgb), tol, true);

  std::vector<TumPoseEntry> poses;
  std::vector<std::optional<std::size_t>> pose_match(depth.size());
  if (isFile(gt_txt)) {
    SEMMAP_ASSIGN_OR_RETURN(poses, readTumTrajectory(gt_txt));
    if (!poses.empty()) {
      std::vector<double> pose_stamps;
      for (const auto& p : poses) pose_stamps.push_back(p.timestamp_s);
      pose_match = associateTimestamps(depth_stamps, pose_stamps, tol, false);
      source->has_poses_ = true;
    }
  }

  // Labels and instances come from labels_dir instead of the sequence when
  // it is given (an annotation written beside the data, `semmap annotate`);
  // their list files' paths are relative to that folder.
  fs::path label_root = root;
  if (!options.labels_dir.empty()) {
    label_root = options.labels_dir;
    if (!isDirectory(label_root))
      return notFoundError("labels folder " + options.labels_dir + " is not a directory");
    if (!isFile(label_root / "label.txt"))
      return notFoundError("labels folder " + options.labels_dir + " has no label.txt");
  }
  auto optionalList = [&](const std::string& name, std::vector<std::optional<std::size_t>>& match,
                          std::vector<TumListEntry>& list) -> Status {
    const std::string path = (label_root / name).string();
    if (!isFile(path)) return okStatus();
    SEMMAP_ASSIGN_OR_RETURN(list, readTumList(path));
    match = associateTimestamps(depth_stamps, stampsOf(list), tol, true);
    return okStatus();
  };
  std::vector<TumListEntry> labels, instances;
  std::vector<std::optional<std::size_t>> label_match(depth.size()), instance_match(depth.size());
  SEMMAP_RETURN_IF_ERROR(optionalList("label.txt", label_match, labels));
  SEMMAP_RETURN_IF_ERROR(optionalList("instance.txt", instance_match, instances));
  if (!labels.empty()) {
    const std::string classes_txt = (label_root / "classes.txt").string();
    if (!isFile(classes_txt)) {
      return notFoundError((label_root / "label.txt").string() + " lists label images but " +
                           classes_txt + " (the class table) is missing");
    }
    SEMMAP_ASSIGN_OR_RETURN(ClassTable table, ClassTable::readFile(classes_txt));
    source->classes_ = std::move(table);
  }

  std::size_t no_color = 0, no_pose = 0, kept = 0;
  for (std::size_t i = 0; i < depth.size(); ++i) {
    if (!color_match[i]) {
      ++no_color;
      continue;
    }
    if (source->has_poses_ && !pose_match[i]) {
      ++no_pose;
      continue;
    }
    TumFrame f;
    f.name = depth[i].stamp;
    f.timestamp_s = depth[i].timestamp_s;
    f.depth_path = (root / depth[i].file).string();
    f.color_path = (root / rgb[*color_match[i]].file).string();
    if (pose_match[i]) f.T_W_C = poses[*pose_match[i]].T_W_C;
    if (label_match[i]) f.label_path = (label_root / labels[*label_match[i]].file).string();
    if (instance_match[i])
      f.instance_path = (label_root / instances[*instance_match[i]].file).string();
    const std::size_t index = kept++;
    if (options.frames.matches(index, f.name)) source->frames_.push_back(std::move(f));
  }
  if (kept == 0) {
    return invalidArgumentError("no depth stamp in " + depth_txt + " associates within " +
                                seconds(tol) + " with a colour stamp in " + rgb_txt +
                                (source->has_poses_ ? " and a pose in " + gt_txt : std::string()) +
                                " (" + std::to_string(no_color) + " without colour, " +
                                std::to_string(no_pose) + " without pose)");
  }
  source->dropped_ = no_color + no_pose;
  if (source->dropped_ > 0) {
    source->dropped_reason_ = std::to_string(no_color) +
                              " depth stamp(s) without a colour stamp and " +
                              std::to_string(no_pose) + " without a pose within " + seconds(tol);
  }
  if (source->frames_.empty()) {
    return invalidArgumentError(dir + ": frame selection '" + options.frames.text() +
                                "' selects none of the " + std::to_string(kept) + " frames");
  }

  // TUM's default intrinsics are for 640x480 and scale with the image.
  SEMMAP_ASSIGN_OR_RETURN(const PinholeCamera tum_default, kinectDefaultCamera());
  SEMMAP_RETURN_IF_ERROR(source->readCamera(root, tum_default, "the TUM default intrinsics"));
  return std::unique_ptr<FrameSource>(std::move(source));
}

}  // namespace semmap
