#pragma once

#include <string>
#include <string_view>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/result.h"

namespace semmap {

/// Our `camera.txt` (written by TumWriter, read by the TUM and OSD readers as
/// an intrinsics override): `#` comments, then one line
///   `width height fx fy cx cy [k1 k2 p1 p2 k3]`
/// in pixels (distortion in OpenCV's order, all five or none). The size is
/// part of the file because TUM itself fixes intrinsics per sensor, not per
/// file.
Result<PinholeCamera> parseCameraText(std::string_view text,
                                      std::string_view source = "camera.txt");
Result<PinholeCamera> readCameraFile(const std::string& path);
std::string cameraToText(const PinholeCamera& camera);
Status writeCameraFile(const std::string& path, const PinholeCamera& camera);

/// A 3×3 intrinsics matrix file (`camera-intrinsics.txt` of 7-Scenes,
/// 3DMatch, SUN3D): nine numbers, row-major, last row 0 0 1, zero skew.
/// The file carries no image size, so the caller supplies it.
Result<PinholeCamera> readIntrinsicsMatrixFile(const std::string& path, int width_px,
                                               int height_px);
/// The same parser on the file's contents (what the reader calls); `source`
/// stands for the path in messages.
Result<PinholeCamera> parseIntrinsicsMatrix(std::string_view text, int width_px, int height_px,
                                            std::string_view source);

}  // namespace semmap
