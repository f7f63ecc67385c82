#pragma once

#include <Eigen/Geometry>

#include "semmap/core/result.h"

namespace semmap {

/// Rigid transforms are Eigen::Isometry3d named T_A_B: they map points in
/// frame B into frame A (T_W_C: camera into world/map). Translations in
/// metres.

/// Tolerance on |‖q‖ − 1| for quaternions that arrive from files or clients.
/// Within it the quaternion is normalised; beyond it it is rejected, since a
/// grossly non-unit quaternion means a wrong field order or garbage.
inline constexpr double kQuaternionNormTolerance = 1e-3;
/// Tolerance on ‖RᵀR − I‖∞ and |det R − 1| for 4×4 pose matrices from files.
inline constexpr double kRotationOrthonormalityTolerance = 1e-3;

/// T from translation t and unit quaternion (qx, qy, qz, qw), the TUM order.
/// kInvalidArgument for non-finite values or a norm outside the tolerance.
Result<Eigen::Isometry3d> poseFromTranslationQuaternion(const Eigen::Vector3d& t, double qx,
                                                        double qy, double qz, double qw);

/// T from a homogeneous 4×4 matrix; the rotation is re-orthonormalised when
/// within tolerance, else kInvalidArgument. The last row must be 0 0 0 1.
Result<Eigen::Isometry3d> poseFromMatrix(const Eigen::Matrix4d& m);

/// The quaternion of T's rotation, in (x, y, z, w) with w ≥ 0.
Eigen::Vector4d quaternionXyzw(const Eigen::Isometry3d& T);

/// Angle of the relative rotation between two poses (radians) and the
/// distance between their origins (metres).
double rotationDistanceRad(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
double translationDistanceM(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace semmap
