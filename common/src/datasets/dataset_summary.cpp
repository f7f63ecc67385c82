#include "semmap/datasets/dataset_summary.h"

#include <algorithm>
#include <limits>
#include <set>

#include "semmap/camera/pose.h"
#include "semmap/core/parallel.h"

namespace semmap {
namespace {

// Per-frame statistics, merged in index order so the result does not
// depend on thread scheduling.
struct FrameStats {
  Status status;
  PinholeCamera camera;
  bool has_color = false;
  std::uint64_t pixels = 0, valid = 0;
  double depth_sum = 0.0;
  double depth_min = std::numeric_limits<double>::infinity();
  double depth_max = 0.0;
  bool labelled = false;
  std::vector<std::uint64_t> class_pixels;
  std::uint64_t ignore = 0;
  bool has_instances = false;
  std::size_t instances = 0;
};

FrameStats statsOf(const FrameSource& source, std::size_t index, int num_classes) {
  FrameStats s;
  auto frame = source.read(index);
  if (!frame.isOk()) {
    s.status = frame.status();
    return s;
  }
  s.camera = frame->camera;
  s.has_color = !frame->color.empty();
  const cv::Mat& d = frame->depth_m;
  s.pixels = static_cast<std::uint64_t>(d.total());
  for (int r = 0; r < d.rows; ++r) {
    const float* row = d.ptr<float>(r);
    for (int c = 0; c < d.cols; ++c) {
      if (!isValidDepth(row[c])) continue;
      ++s.valid;
      s.depth_sum += row[c];
      s.depth_min = std::min<double>(s.depth_min, row[c]);
      s.depth_max = std::max<double>(s.depth_max, row[c]);
    }
  }
  if (frame->hasLabels()) {
    s.labelled = true;
    s.class_pixels.assign(static_cast<std::size_t>(num_classes), 0);
    for (int r = 0; r < frame->labels.rows; ++r) {
      const auto* row = frame->labels.ptr<std::uint16_t>(r);
      for (int c = 0; c < frame->labels.cols; ++c) {
        if (row[c] == kIgnoreLabel) {
          ++s.ignore;
        } else if (row[c] < num_classes) {
          ++s.class_pixels[row[c]];
        } else {
          s.status = invalidArgumentError("frame " + frame->name + ": label " +
                                          std::to_string(row[c]) + " is outside the class table (" +
                                          std::to_string(num_classes) + " classes)");
          return s;
        }
      }
    }
  }
  if (!frame->instances.empty()) {
    s.has_instances = true;
    std::set<std::uint16_t> ids;
    for (int r = 0; r < frame->instances.rows; ++r) {
      const auto* row = frame->instances.ptr<std::uint16_t>(r);
      for (int c = 0; c < frame->instances.cols; ++c) {
        if (row[c] != 0) ids.insert(row[c]);
      }
    }
    s.instances = ids.size();
  }
  return s;
}

}  // namespace

Status SummaryOptions::validate() const {
  if (num_threads < 0) return invalidArgumentError("summary threads must be >= 0 (0 = all cores)");
  return okStatus();
}

Result<DatasetSummary> summarizeDataset(const FrameSource& source, const SummaryOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  DatasetSummary summary;
  summary.format = source.format();
  summary.path = source.path();
  summary.frames = source.size();
  summary.dropped_frames = source.droppedFrames();
  summary.dropped_reason = source.droppedReason();
  summary.has_poses = source.hasPoses();
  summary.classes = source.classTable();
  if (summary.frames == 0) return summary;
  summary.first_frame = source.frameName(0);
  summary.last_frame = source.frameName(summary.frames - 1);

  const std::size_t n = summary.frames;
  const std::size_t k =
      options.max_sampled_frames == 0 ? n : std::min(n, options.max_sampled_frames);
  for (std::size_t i = 0; i < k; ++i) {
    summary.sampled_indices.push_back(k == 1 ? 0 : i * (n - 1) / (k - 1));
  }
  const int num_classes = summary.classes ? summary.classes->size() : 0;
  const int threads = resolveThreadCount(options.num_threads);
  std::vector<FrameStats> stats(k);
  parallelFor(0, k, threads, [&](std::size_t i, int) {
    stats[i] = statsOf(source, summary.sampled_indices[i], num_classes);
  });

  summary.class_pixels.assign(static_cast<std::size_t>(num_classes), 0);
  double depth_sum = 0.0;
  double depth_min = std::numeric_limits<double>::infinity();
  std::size_t instance_sum = 0;
  for (std::size_t i = 0; i < k; ++i) {
    const FrameStats& s = stats[i];
    SEMMAP_RETURN_IF_ERROR(s.status);
    if (i == 0) {
      summary.camera = s.camera;
    } else if (!(s.camera == summary.camera)) {
      summary.camera_varies = true;
    }
    summary.has_color |= s.has_color;
    summary.pixels += s.pixels;
    summary.valid_depth += s.valid;
    depth_sum += s.depth_sum;
    depth_min = std::min(depth_min, s.depth_min);
    summary.depth_max_m = std::max(summary.depth_max_m, s.depth_max);
    if (s.labelled) {
      ++summary.labelled_frames;
      for (int c = 0; c < num_classes; ++c) summary.class_pixels[c] += s.class_pixels[c];
      summary.ignore_pixels += s.ignore;
    }
    if (s.has_instances) {
      ++summary.instance_frames;
      instance_sum += s.instances;
      summary.max_instances_per_frame = std::max(summary.max_instances_per_frame, s.instances);
    }
  }
  if (summary.valid_depth > 0) {
    summary.depth_min_m = depth_min;
    summary.depth_mean_m = depth_sum / static_cast<double>(summary.valid_depth);
  }
  if (summary.instance_frames > 0) {
    summary.mean_instances_per_frame = static_cast<double>(instance_sum) / summary.instance_frames;
  }

  if (summary.has_poses) {
    std::optional<Eigen::Isometry3d> previous;
    for (std::size_t i = 0; i < n; ++i) {
      SEMMAP_ASSIGN_OR_RETURN(std::optional<Eigen::Isometry3d> pose, source.readPose(i));
      if (!pose) continue;
      ++summary.posed_frames;
      if (previous) {
        summary.trajectory_length_m += translationDistanceM(*previous, *pose);
        summary.trajectory_rotation_rad += rotationDistanceRad(*previous, *pose);
      }
      previous = pose;
    }
  }
  return summary;
}

}  // namespace semmap
