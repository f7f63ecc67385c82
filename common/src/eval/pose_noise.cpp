#include "semmap/eval/pose_noise.h"

#include <cmath>
#include <random>
#include <string>

namespace semmap {

Status PoseNoise::validate() const {
  if (!(sigma_m >= 0.0 && sigma_m <= kMaxSigmaM) ||
      !(sigma_deg >= 0.0 && sigma_deg <= kMaxSigmaDeg)) {
    return invalidArgumentError("pose noise " + std::to_string(sigma_m) + " m, " +
                                std::to_string(sigma_deg) +
                                " deg is not in [0, 1] m × [0, 90] deg");
  }
  return okStatus();
}

Eigen::Isometry3d perturbPose(const Eigen::Isometry3d& T_W_C, const PoseNoise& noise,
                              std::size_t frame, std::uint64_t seed) {
  if (noise.none()) return T_W_C;
  // The stream of each (seed, frame) pair is fixed: published eval3d tables
  // were made with this seeding and must stay reproducible.
  std::mt19937_64 rng(seed * 1000003u + frame * 7919u + 17u);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d dt(normal(rng), normal(rng), normal(rng));
  Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
  if (axis.norm() < 1e-9) axis = Eigen::Vector3d::UnitZ();
  const double angle = normal(rng) * noise.sigma_deg * M_PI / 180.0;
  Eigen::Isometry3d T = T_W_C;
  T.translation() += dt * noise.sigma_m;
  T.linear() = (Eigen::AngleAxisd(angle, axis.normalized()) * Eigen::Quaterniond(T_W_C.linear()))
                   .toRotationMatrix();
  return T;
}

}  // namespace semmap
