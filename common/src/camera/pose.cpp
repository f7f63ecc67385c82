#include "semmap/camera/pose.h"

#include <cmath>
#include <string>

#include "semmap/camera/input_limits.h"

namespace semmap {

Status checkTranslation(const Eigen::Vector3d& t) {
  if (!t.allFinite()) return invalidArgumentError("pose translation is not finite");
  if (t.cwiseAbs().maxCoeff() > kMaxTranslationM) {
    return invalidArgumentError("pose translation (" + std::to_string(t.x()) + ", " +
                                std::to_string(t.y()) + ", " + std::to_string(t.z()) +
                                ") m is beyond the limit of " + std::to_string(kMaxTranslationM) +
                                " m per axis");
  }
  return okStatus();
}

Result<Eigen::Isometry3d> poseFromTranslationQuaternion(const Eigen::Vector3d& t, double qx,
                                                        double qy, double qz, double qw) {
  SEMMAP_RETURN_IF_ERROR(checkTranslation(t));
  Eigen::Quaterniond q(qw, qx, qy, qz);
  if (!q.coeffs().allFinite()) return invalidArgumentError("pose quaternion is not finite");
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    return invalidArgumentError("pose quaternion is not unit: norm " + std::to_string(norm) +
                                " (tolerance " + std::to_string(kQuaternionNormTolerance) + ")");
  }
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = t;
  return T;
}

Result<Eigen::Isometry3d> poseFromMatrix(const Eigen::Matrix4d& m) {
  if (!m.allFinite()) return invalidArgumentError("pose matrix is not finite");
  if (std::abs(m(3, 0)) > 1e-9 || std::abs(m(3, 1)) > 1e-9 || std::abs(m(3, 2)) > 1e-9 ||
      std::abs(m(3, 3) - 1.0) > 1e-9) {
    return invalidArgumentError("pose matrix last row is not 0 0 0 1");
  }
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (ortho > kRotationOrthonormalityTolerance ||
      std::abs(det - 1.0) > kRotationOrthonormalityTolerance) {
    return invalidArgumentError("pose rotation is not orthonormal (|RᵀR−I| = " +
                                std::to_string(ortho) + ", det = " + std::to_string(det) + ")");
  }
  SEMMAP_RETURN_IF_ERROR(checkTranslation(m.topRightCorner<3, 1>()));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = m.topRightCorner<3, 1>();
  return T;
}

Eigen::Vector4d quaternionXyzw(const Eigen::Isometry3d& T) {
  Eigen::Quaterniond q(T.rotation());
  if (q.w() < 0) q.coeffs() *= -1.0;
  return {q.x(), q.y(), q.z(), q.w()};
}

double rotationDistanceRad(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle();
}

double translationDistanceM(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

}  // namespace semmap
