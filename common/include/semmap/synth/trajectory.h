#pragma once

#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/result.h"
#include "semmap/synth/scene.h"

namespace semmap::synth {

enum class TrajectoryKind : std::uint8_t {
  /// Circle of radius_m around the target at height_above_target_m,
  /// sweeping arc_deg from start_angle_deg, always looking at the target.
  kOrbit,
  /// Straight line along the start_angle_deg bearing from start_radius_m to
  /// end_radius_m, descending from height_above_target_m to half of it,
  /// looking at the target (a robot driving up to the table).
  kApproach,
  /// The orbit with smooth hand-held wobble: radius, height and look-at
  /// point drift by up to jitter_position_m and the camera rolls/tilts by up
  /// to jitter_rotation_deg, as sums of three random sinusoids per axis.
  kHandheld,
};
std::string_view trajectoryName(TrajectoryKind kind);
Result<TrajectoryKind> parseTrajectoryKind(std::string_view name);

struct TrajectoryOptions {
  TrajectoryKind kind = TrajectoryKind::kOrbit;
  int num_frames = 100;
  /// Look-at point; nullopt = centre of the table top.
  std::optional<Eigen::Vector3d> target_W;
  double radius_m = 1.3;
  double height_above_target_m = 0.55;
  double start_angle_deg = 0.0;  ///< bearing from the target, from +x towards +y
  double arc_deg = 360.0;
  double start_radius_m = 2.0;       ///< kApproach
  double end_radius_m = 0.75;        ///< kApproach
  double jitter_position_m = 0.04;   ///< kHandheld
  double jitter_rotation_deg = 2.5;  ///< kHandheld

  Status validate() const;
};

/// Camera poses T_W_C (camera → world; camera x right, y down, z forward,
/// world z up) for `scene`. An orbit of N frames over 360° does not repeat
/// its first pose. `seed` only affects kHandheld. kInvalidArgument for bad
/// options or when a camera position falls outside the room.
Result<std::vector<Eigen::Isometry3d>> makeTrajectory(const Scene& scene,
                                                      const TrajectoryOptions& options,
                                                      std::uint64_t seed);

/// T_W_C of a camera at eye_W looking at target_W with world z up (the
/// image's up is the world's up). kInvalidArgument when eye and target
/// coincide or the view is vertical.
Result<Eigen::Isometry3d> lookAt(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W);

}  // namespace semmap::synth
