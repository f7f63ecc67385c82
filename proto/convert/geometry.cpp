#include "convert/geometry.h"

#include <cmath>

#include "convert/internal.h"
#include "semmap/camera/pose.h"

namespace semmap::convert {

using internal::checkDeclaredSize;
using internal::num;
using internal::str;

Result<PinholeCamera> cameraFromProto(const v1::CameraIntrinsics& k, std::string_view field) {
  SEMMAP_RETURN_IF_ERROR(checkDeclaredSize(k.width(), k.height(), field));
  if (k.distortion_size() != 0 && k.distortion_size() != 5) {
    return invalidArgumentError(str(field) +
                                ".distortion: expected 0 or 5 values (k1 k2 p1 p2 k3), got " +
                                std::to_string(k.distortion_size()));
  }
  PinholeCamera::Intrinsics in;
  in.width_px = static_cast<int>(k.width());
  in.height_px = static_cast<int>(k.height());
  in.fx = k.fx();
  in.fy = k.fy();
  in.cx = k.cx();
  in.cy = k.cy();
  for (int i = 0; i < k.distortion_size(); ++i)
    in.distortion[static_cast<std::size_t>(i)] = k.distortion(i);
  Result<PinholeCamera> camera = PinholeCamera::create(in);
  if (!camera.isOk()) return camera.status().withContext(field);
  return camera;
}

void cameraToProto(const PinholeCamera& camera, v1::CameraIntrinsics* out) {
  const auto& k = camera.intrinsics();
  out->set_width(static_cast<std::uint32_t>(k.width_px));
  out->set_height(static_cast<std::uint32_t>(k.height_px));
  out->set_fx(k.fx);
  out->set_fy(k.fy);
  out->set_cx(k.cx);
  out->set_cy(k.cy);
  out->clear_distortion();
  if (camera.hasDistortion()) {
    for (double d : k.distortion) out->add_distortion(d);
  }
}

Result<Eigen::Isometry3d> poseFromProto(const v1::Pose& pose, std::string_view field) {
  if (!pose.has_rotation()) return invalidArgumentError(str(field) + ".rotation: missing");
  const auto& q = pose.rotation();
  SEMMAP_ASSIGN_OR_RETURN(const Eigen::Vector3d t,
                          finiteVecFromProto(pose.translation(), str(field) + ".translation"));
  const double values[4] = {q.x(), q.y(), q.z(), q.w()};
  for (double v : values) {
    if (!std::isfinite(v)) return invalidArgumentError(str(field) + ".rotation: not finite");
  }
  const double norm = std::sqrt(q.x() * q.x() + q.y() * q.y() + q.z() * q.z() + q.w() * q.w());
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    return invalidArgumentError(str(field) + ".rotation: quaternion norm " + num(norm) +
                                " is not 1 (tolerance " + num(kQuaternionNormTolerance) + ")");
  }
  Result<Eigen::Isometry3d> T = poseFromTranslationQuaternion(t, q.x(), q.y(), q.z(), q.w());
  if (!T.isOk()) return T.status().withContext(field);
  return T;
}

void poseToProto(const Eigen::Isometry3d& T, v1::Pose* out) {
  vecToProto(T.translation(), out->mutable_translation());
  const Eigen::Vector4d q = quaternionXyzw(T);
  auto* r = out->mutable_rotation();
  r->set_x(q[0]);
  r->set_y(q[1]);
  r->set_z(q[2]);
  r->set_w(q[3]);
}

Eigen::Vector3d vecFromProto(const v1::Vec3& v) {
  return {v.x(), v.y(), v.z()};
}

void vecToProto(const Eigen::Vector3d& v, v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

Result<Eigen::Vector3d> finiteVecFromProto(const v1::Vec3& v, std::string_view field) {
  const Eigen::Vector3d p = vecFromProto(v);
  if (!p.allFinite()) {
    return invalidArgumentError(str(field) + ": (" + num(p.x()) + ", " + num(p.y()) + ", " +
                                num(p.z()) + ") is not finite");
  }
  return p;
}
}  // namespace semmap::convert
