#include "semmap/synth/trajectory.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "random.h"

namespace semmap::synth {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
// Keeps the camera this far from walls, floor and ceiling.
constexpr double kRoomMarginM = 0.05;

// Smooth wobble in [−1, 1]: three sinusoids with random phase and
// frequencies of 0.3–3 Hz at 30 fps, so the shake does not depend on N.
struct Wobble {
  double freq[3];
  double phase[3];
  double eval(double frame) const {
    static constexpr double kAmp[3] = {0.5, 0.3, 0.2};
    double s = 0.0;
    for (int k = 0; k < 3; ++k)
      s += kAmp[k] * std::sin(2.0 * std::numbers::pi * freq[k] * frame + phase[k]);
    return s;
  }
};

Wobble makeWobble(internal::Rng& rng) {
  Wobble w;
  static constexpr double kLo[3] = {0.01, 0.03, 0.06};
  static constexpr double kHi[3] = {0.03, 0.06, 0.1};
  for (int k = 0; k < 3; ++k) {
    w.freq[k] = rng.uniform(kLo[k], kHi[k]);
    w.phase[k] = rng.uniform(0.0, 2.0 * std::numbers::pi);
  }
  return w;
}

Status positive(double v, const char* field) {
  if (!std::isfinite(v) || v <= 0.0) {
    return invalidArgumentError(std::string("TrajectoryOptions.") + field +
                                " must be positive and finite, got " + std::to_string(v));
  }
  return okStatus();
}

}  // namespace

std::string_view trajectoryName(TrajectoryKind kind) {
  switch (kind) {
    case TrajectoryKind::kOrbit:
      return "orbit";
    case TrajectoryKind::kApproach:
      return "approach";
    case TrajectoryKind::kHandheld:
      return "handheld";
  }
  return "unknown";
}

Result<TrajectoryKind> parseTrajectoryKind(std::string_view name) {
  for (TrajectoryKind k :
       {TrajectoryKind::kOrbit, TrajectoryKind::kApproach, TrajectoryKind::kHandheld}) {
    if (trajectoryName(k) == name) return k;
  }
  return invalidArgumentError("unknown trajectory '" + std::string(name) +
                              "' (expected orbit, approach or handheld)");
}

Status TrajectoryOptions::validate() const {
  if (num_frames <= 0 || num_frames > 1000000) {
    return invalidArgumentError("TrajectoryOptions.num_frames must be in 1..1000000, got " +
                                std::to_string(num_frames));
  }
  if (target_W && !target_W->allFinite()) {
    return invalidArgumentError("TrajectoryOptions.target_W is not finite");
  }
  SEMMAP_RETURN_IF_ERROR(positive(radius_m, "radius_m"));
  if (!std::isfinite(height_above_target_m)) {
    return invalidArgumentError("TrajectoryOptions.height_above_target_m is not finite");
  }
  if (!std::isfinite(start_angle_deg) || !std::isfinite(arc_deg)) {
    return invalidArgumentError("TrajectoryOptions angles must be finite");
  }
  SEMMAP_RETURN_IF_ERROR(positive(start_radius_m, "start_radius_m"));
  SEMMAP_RETURN_IF_ERROR(positive(end_radius_m, "end_radius_m"));
  if (!std::isfinite(jitter_position_m) || jitter_position_m < 0.0 ||
      !std::isfinite(jitter_rotation_deg) || jitter_rotation_deg < 0.0 ||
      jitter_rotation_deg > 30.0) {
    return invalidArgumentError("TrajectoryOptions jitter must be ≥ 0 (rotation ≤ 30°)");
  }
  return okStatus();
}

Result<Eigen::Isometry3d> lookAt(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W) {
  if (!eye_W.allFinite() || !target_W.allFinite())
    return invalidArgumentError("lookAt: non-finite point");
  const Eigen::Vector3d delta = target_W - eye_W;
  if (delta.norm() < 1e-9) return invalidArgumentError("lookAt: eye and target coincide");
  const Eigen::Vector3d forward = delta.normalized();
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ());
  if (right.norm() < 1e-6) return invalidArgumentError("lookAt: view direction is vertical");
  const Eigen::Vector3d x = right.normalized();
  const Eigen::Vector3d y = forward.cross(x);  // image down
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = forward;
  T.translation() = eye_W;
  return T;
}

Result<std::vector<Eigen::Isometry3d>> makeTrajectory(const Scene& scene,
                                                      const TrajectoryOptions& options,
                                                      std::uint64_t seed) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  const Eigen::Vector3d target =
      options.target_W.value_or(Eigen::Vector3d(0.0, 0.0, scene.table.top_z_m));
  const int n = options.num_frames;
  const bool full_circle = std::abs(options.arc_deg) >= 360.0;
  const double step_deg =
      full_circle ? options.arc_deg / n : (n > 1 ? options.arc_deg / (n - 1) : 0.0);
  internal::Rng rng(internal::hashCombine(seed, 0x7472616A65637479ull));  // "trajecty"
  Wobble wobble[7];
  for (auto& w : wobble) w = makeWobble(rng);

  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(n);
  for (int i = 0; i < n; ++i) {
    const double f = n > 1 ? static_cast<double>(i) / (n - 1) : 0.0;
    double bearing_deg = options.start_angle_deg + step_deg * i;
    double radius = options.radius_m;
    double height = options.height_above_target_m;
    Eigen::Vector3d look = target;
    if (options.kind == TrajectoryKind::kApproach) {
      bearing_deg = options.start_angle_deg;
      radius = options.start_radius_m + f * (options.end_radius_m - options.start_radius_m);
      height = options.height_above_target_m * (1.0 - 0.5 * f);
    }
    if (options.kind == TrajectoryKind::kHandheld) {
      const double j = options.jitter_position_m;
      radius += j * wobble[0].eval(i);
      height += j * wobble[1].eval(i);
      look += j * Eigen::Vector3d(wobble[2].eval(i), wobble[3].eval(i), 0.5 * wobble[4].eval(i));
    }
    const double b = bearing_deg * kDegToRad;
    const Eigen::Vector3d eye =
        target + Eigen::Vector3d(radius * std::cos(b), radius * std::sin(b), height);
    SEMMAP_ASSIGN_OR_RETURN(Eigen::Isometry3d T_W_C, lookAt(eye, look));
    if (options.kind == TrajectoryKind::kHandheld && options.jitter_rotation_deg > 0.0) {
      const double a = options.jitter_rotation_deg * kDegToRad;
      // Roll about the optical axis and tilt about the image x axis, in the
      // camera frame (C → C').
      const Eigen::Matrix3d R_C_Cp =
          (Eigen::AngleAxisd(a * wobble[5].eval(i), Eigen::Vector3d::UnitZ()) *
           Eigen::AngleAxisd(a * wobble[6].eval(i), Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
      T_W_C.linear() = T_W_C.linear() * R_C_Cp;
    }
    const Eigen::Vector2d& room = scene.room.half_extent_m;
    if (std::abs(eye.x()) > room.x() - kRoomMarginM ||
        std::abs(eye.y()) > room.y() - kRoomMarginM || eye.z() < kRoomMarginM ||
        eye.z() > scene.room.height_m - kRoomMarginM) {
      char buf[200];
      std::snprintf(
          buf, sizeof(buf),
          "trajectory frame %d at (%.2f, %.2f, %.2f) m leaves the %.2f x %.2f x %.2f m room; "
          "use a smaller radius or height",
          i, eye.x(), eye.y(), eye.z(), 2 * room.x(), 2 * room.y(), scene.room.height_m);
      return invalidArgumentError(buf);
    }
    const Eigen::Vector2d& top = scene.table.top_half_extent_m;
    if (std::abs(eye.x()) < top.x() && std::abs(eye.y()) < top.y() &&
        eye.z() < scene.table.top_z_m) {
      return invalidArgumentError("trajectory frame " + std::to_string(i) +
                                  " is under the table top");
    }
    poses.push_back(T_W_C);
  }
  return poses;
}

}  // namespace semmap::synth
