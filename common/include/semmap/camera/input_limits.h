#pragma once

/// @file
/// Bounds on values that arrive from outside (clients, dataset and model
/// files). A value beyond them is finite but absurd: garbage rather than a
/// camera or a pose, and often a way to make later arithmetic overflow or
/// allocate. Each bound is enforced where the value enters:
///
///   focal lengths      PinholeCamera::create
///   translations       poseFromTranslationQuaternion, poseFromMatrix,
///                      RgbdFrame::validate (checkTranslation)
///   uint16 depth scale depthFromU16, and the wire conversion before decoding
///   image sides        PinholeCamera::kMaxImageSidePx (pinhole_camera.h)
///   decoded pixels     kDefaultMaxDecodedPixels (image_decode.h)

#include <Eigen/Core>

#include "semmap/core/status.h"

namespace semmap {

/// Focal lengths in pixels: below 1 px one pixel spans more than 45 degrees,
/// above 1e5 px an 8192-pixel image sees less than 5 degrees.
inline constexpr double kMinFocalPx = 1.0;
inline constexpr double kMaxFocalPx = 1e5;

/// Largest translation of a camera pose, per axis (100 km). Beyond it the
/// map's integer voxel keys would overflow downstream.
inline constexpr double kMaxTranslationM = 1e5;

/// uint16 depth scale: 1 unit per metre (metres) to 1e6 (micrometres).
inline constexpr double kMinDepthUnitsPerM = 1.0;
inline constexpr double kMaxDepthUnitsPerM = 1e6;

/// kInvalidArgument unless every component of t is finite and within
/// ±kMaxTranslationM.
Status checkTranslation(const Eigen::Vector3d& t);

}  // namespace semmap
