#pragma once

// Pose noise for evaluation (SPEC §6, thesis Table 5.6): the pose a robot
// believes it had, as the true pose perturbed by per-frame Gaussian noise.
// Deterministic in (seed, frame), so every map variant and every run sees
// the same perturbed trajectory. Units: metres and degrees. Thread safe
// (pure functions).

#include <cstddef>
#include <cstdint>

#include <Eigen/Geometry>

#include "semmap/core/result.h"

namespace semmap {

/// Per-frame i.i.d. noise: each translation axis N(0, sigma_m²); the
/// rotation turns about a uniformly random axis by an angle N(0, sigma_deg²).
struct PoseNoise {
  static constexpr double kMaxSigmaM = 1.0;
  static constexpr double kMaxSigmaDeg = 90.0;

  double sigma_m = 0.0;    ///< per-axis translation σ, metres, in [0, kMaxSigmaM]
  double sigma_deg = 0.0;  ///< rotation σ, degrees, in [0, kMaxSigmaDeg]

  bool none() const { return sigma_m == 0.0 && sigma_deg == 0.0; }
  Status validate() const;
};

/// The true pose T_W_C perturbed for frame `frame` of a run seeded `seed`;
/// T_W_C itself when the noise is none(). The rotation noise is applied in
/// the world frame (left-multiplied), the translation noise is added to the
/// camera centre.
Eigen::Isometry3d perturbPose(const Eigen::Isometry3d& T_W_C, const PoseNoise& noise,
                              std::size_t frame, std::uint64_t seed);

}  // namespace semmap
