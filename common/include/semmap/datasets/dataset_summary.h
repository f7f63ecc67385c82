#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/class_table.h"
#include "semmap/datasets/frame_source.h"

namespace semmap {

/// How much of a dataset summarizeDataset() reads.
struct SummaryOptions {
  /// Image statistics (depth, labels, instances) come from at most this many
  /// frames, evenly spaced over the sequence; 0 = every frame. Poses are
  /// always read for every frame (they are cheap).
  static constexpr std::size_t kDefaultMaxSampledFrames = 50;
  std::size_t max_sampled_frames = kDefaultMaxSampledFrames;
  /// Reader threads; 0 = all cores.
  int num_threads = 0;
  Status validate() const;
};

/// What a dataset holds, for `semmap inspect`. Depth statistics are over the
/// sampled frames' valid pixels (metres); pixel counts are over the sampled
/// frames only.
struct DatasetSummary {
  std::string format;
  std::string path;
  std::size_t frames = 0;
  std::size_t dropped_frames = 0;
  std::string dropped_reason;
  std::string first_frame, last_frame;

  PinholeCamera camera;        ///< of the first sampled frame
  bool camera_varies = false;  ///< some sampled frame has other intrinsics

  std::vector<std::size_t> sampled_indices;
  bool sampled() const { return sampled_indices.size() < frames; }

  std::uint64_t pixels = 0;       ///< total pixels of the sampled frames
  std::uint64_t valid_depth = 0;  ///< pixels with valid depth
  double valid_fraction() const { return pixels ? double(valid_depth) / double(pixels) : 0.0; }
  double depth_min_m = 0.0, depth_max_m = 0.0, depth_mean_m = 0.0;
  bool has_color = false;

  bool has_poses = false;
  std::size_t posed_frames = 0;          ///< over all frames
  double trajectory_length_m = 0.0;      ///< sum of distances between consecutive posed frames
  double trajectory_rotation_rad = 0.0;  ///< sum of relative rotation angles

  std::optional<ClassTable> classes;
  std::size_t labelled_frames = 0;          ///< among the sampled frames
  std::vector<std::uint64_t> class_pixels;  ///< per class index
  std::uint64_t ignore_pixels = 0;          ///< labelled frames' kIgnoreLabel pixels

  std::size_t instance_frames = 0;          ///< sampled frames with an instance image
  std::size_t max_instances_per_frame = 0;  ///< distinct ids > 0
  double mean_instances_per_frame = 0.0;
};

/// Reads poses of every frame and images of the sampled ones. Read errors
/// come back as they are (they name the file); a label outside the class
/// table is kInvalidArgument. Uses options.num_threads readers.
Result<DatasetSummary> summarizeDataset(const FrameSource& source,
                                        const SummaryOptions& options = {});

}  // namespace semmap
