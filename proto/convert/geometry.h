#pragma once

/// @file
/// Wire geometry <-> engine geometry: camera intrinsics, poses (T_A_B as
/// translation + unit quaternion), points. Everything from a client is
/// validated; failures are kInvalidArgument naming `field`.
/// Stateless free functions, thread safe, never throw.

#include <string_view>

#include <Eigen/Geometry>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/result.h"
#include "semmap/v1/types.pb.h"

namespace semmap::convert {

/// `field` prefixes error messages ("frame.intrinsics").
Result<PinholeCamera> cameraFromProto(const v1::CameraIntrinsics& intrinsics,
                                      std::string_view field);
void cameraToProto(const PinholeCamera& camera, v1::CameraIntrinsics* out);

/// Rejects non-finite values and quaternions off unit norm by more than
/// kQuaternionNormTolerance; a missing rotation (all zero) is rejected too.
Result<Eigen::Isometry3d> poseFromProto(const v1::Pose& pose, std::string_view field);
void poseToProto(const Eigen::Isometry3d& T, v1::Pose* out);

Eigen::Vector3d vecFromProto(const v1::Vec3& v);
void vecToProto(const Eigen::Vector3d& v, v1::Vec3* out);
/// kInvalidArgument for non-finite components.
Result<Eigen::Vector3d> finiteVecFromProto(const v1::Vec3& v, std::string_view field);

}  // namespace semmap::convert
