#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/datasets/frame_source.h"

namespace semmap {

/// One line of a TUM list file (`rgb.txt`, `depth.txt`, `label.txt`,
/// `instance.txt`): `timestamp filename`, the file relative to the sequence.
struct TumListEntry {
  double timestamp_s = 0.0;
  std::string stamp;  ///< the timestamp as written, used as the frame name
  std::string file;
  int line = 0;  ///< 1-based line in the list file, for messages
};

/// One line of `groundtruth.txt`: `timestamp tx ty tz qx qy qz qw`, T_W_C.
struct TumPoseEntry {
  double timestamp_s = 0.0;
  Eigen::Isometry3d T_W_C = Eigen::Isometry3d::Identity();
};

/// Parses a list file; kInvalidArgument naming `path:line` for malformed
/// lines (not two fields, bad number). Entries are sorted by timestamp.
Result<std::vector<TumListEntry>> readTumList(const std::string& path);
/// Parses a trajectory; malformed lines, non-finite values and quaternions
/// off unit norm by more than kQuaternionNormTolerance are errors naming
/// `path:line`. Sorted by timestamp.
Result<std::vector<TumPoseEntry>> readTumTrajectory(const std::string& path);
/// The same parsers on a file's contents already in memory (what the two
/// readers above call); `source` stands for the path in messages.
Result<std::vector<TumListEntry>> parseTumList(std::string_view text, std::string_view source);
Result<std::vector<TumPoseEntry>> parseTumTrajectory(std::string_view text,
                                                     std::string_view source);

/// Timestamp association as in the TUM benchmark's associate.py: for every
/// reference stamp, a candidate with |Δt| ≤ max_difference_s (a 1e-9 s
/// slack absorbs decimal printing). `one_to_one` reproduces associate.py's
/// greedy matching (pairs taken in order of increasing |Δt|, each candidate
/// used once), used for colour; otherwise each reference simply gets its
/// nearest candidate (poses, which TUM records at a higher rate).
/// Both inputs must be sorted ascending. Result[i] indexes `candidates`.
std::vector<std::optional<std::size_t>> associateTimestamps(const std::vector<double>& reference,
                                                            const std::vector<double>& candidates,
                                                            double max_difference_s,
                                                            bool one_to_one);

/// The TUM RGB-D layout (SPEC §1): `rgb.txt` and `depth.txt` required,
/// `groundtruth.txt` optional (when present, depth frames without a pose
/// within tolerance are dropped), depth uint16 at 5000 per metre unless
/// options override, intrinsics from `camera.txt` (camera_file.h) when
/// present, else the TUM default fx = fy = 525, cx = 319.5, cy = 239.5 for
/// 640x480, scaled to the depth images' size. Labels: `label.txt` +
/// `classes.txt` (both required together) and `instance.txt` (from
/// DatasetOptions::labels_dir instead when it is set), associated to
/// depth stamps within the same tolerance; depth frames without an entry
/// simply have no labels / instances. Frame index for selection = position
/// among the associated frames in time order; frame name = the depth stamp.
/// Errors: kNotFound for missing list files, kInvalidArgument naming the
/// files when no depth stamp associates.
Result<std::unique_ptr<FrameSource>> openTumDataset(const std::string& dir,
                                                    const DatasetOptions& options);

}  // namespace semmap
