#pragma once

/// @file
/// The floor of a posed, labelled sequence (issue 23): the world's up axis
/// and floor height that the height feature family needs, from the pixels
/// a dataset labels as floor. A robot knows its floor from its base frame;
/// a handheld sequence such as 7-Scenes does not, and the per-frame
/// estimate (FloorOptions) follows whichever plane dominates each view.
/// Fit once on a training split, the result is given to `semmap train`,
/// `eval3d` and a session (`--up`, `--floor-height`).

#include <cstddef>

#include <Eigen/Core>

#include "semmap/core/class_table.h"
#include "semmap/core/result.h"
#include "semmap/datasets/frame_source.h"

namespace semmap {

/// Options of fitFloor().
struct FloorFitOptions {
  /// Every n-th pixel in x and y (1..64): the plane needs the points'
  /// spread, not every one of them.
  int pixel_step = 4;
  /// After the first least-squares fit, points farther from the plane than
  /// this are dropped and the plane is fitted again (metres, > 0): labels
  /// bleed onto chair legs and walls at the floor's edge.
  double inlier_distance_m = 0.05;

  Status validate() const;
};

struct FloorFit {
  Eigen::Vector3d up_W = Eigen::Vector3d::UnitZ();  ///< unit, from the floor towards the cameras
  double floor_height_m = 0.0;                      ///< up_W·p_W of the floor's points
  std::size_t points = 0;                           ///< inliers of the final fit
  std::size_t frames = 0;                           ///< frames that had floor pixels
  double rms_m = 0.0;                               ///< inliers' RMS distance from the plane
};

/// Fits the plane through the world points (T_W_C · backProject) of every
/// pixel of `source`'s frames labelled `floor_class` with valid depth: the
/// normal of least variance, oriented so that the cameras are above it,
/// refitted once on the inliers. kInvalidArgument when the source has no
/// poses or labels, kFailedPrecondition when fewer than 100 floor points
/// are seen; read errors pass through. Reads the frames one at a time.
Result<FloorFit> fitFloor(const FrameSource& source, ClassId floor_class,
                          const FloorFitOptions& options = {});

}  // namespace semmap
