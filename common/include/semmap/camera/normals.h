#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/result.h"

namespace semmap {

/// Options of blockSmoothedNormals(): the one surface-normal implementation
/// of the project, shared by the annotation tool's plane extraction and the
/// forest's geometric features (issue 23).
struct NormalOptions {
  /// The thesis smooths normals over blocks of 25 pixels (4.1.1, tool 2).
  static constexpr int kDefaultBlockPx = 25;

  /// Side of the square window (pixels, odd, 1..255) over which the raw
  /// normals are averaged. 1 = no smoothing.
  int block_px = kDefaultBlockPx;
  /// Half-distance of the central differences that give the raw normal
  /// (pixels, 1..16): a larger step averages out Kinect depth quantisation.
  int step_px = 2;
  /// A raw normal is dropped when any of its four neighbours differs from
  /// the centre depth by more than this fraction of it (a depth edge, where
  /// the "surface" spans two objects).
  float max_relative_jump = 0.05f;

  Status validate() const;
  friend bool operator==(const NormalOptions&, const NormalOptions&) = default;
};

/// Camera-frame points of a depth image: CV_32FC3 p_C = backProject(u, v,
/// d) (distortion included), (0, 0, 0) where depth is invalid. `depth_m` is
/// CV_32FC1 metres, 0 = invalid, of the camera's size; kInvalidArgument
/// otherwise.
Result<cv::Mat> pointImage(const cv::Mat& depth_m, const PinholeCamera& camera);

/// Per-pixel surface normals in the camera frame, smoothed over a block:
/// the raw normal of a pixel is the cross product of the central
/// differences of its back-projected neighbours step_px away (unit length,
/// dropped at depth edges and where a neighbour has no depth); the result
/// is the normalised mean of the raw normals in the block_px × block_px
/// window around the pixel (an integral image, so the cost does not depend
/// on the block). CV_32FC3, unit length and facing the camera (n·p_C < 0),
/// (0, 0, 0) where the pixel has no depth or its window holds no raw normal.
/// Pure function; thread safe.
Result<cv::Mat> blockSmoothedNormals(const cv::Mat& depth_m, const PinholeCamera& camera,
                                     const NormalOptions& options = {});

/// blockSmoothedNormals() and, from the same integral image, the normal
/// variation of each window: 1 − |Σ n| / count over its raw unit normals,
/// in [0, 1]. 0 on a plane; it grows with the curvature of the surface
/// inside the window (a cylinder whose radius is comparable to the window's
/// metric size reads far above a flat box face) and at creases. CV_32FC1;
/// −1 wherever the normal is (0, 0, 0).
struct NormalImages {
  cv::Mat normals_C;  ///< CV_32FC3 unit normals, camera frame
  cv::Mat variation;  ///< CV_32FC1 in [0, 1], −1 where there is no normal
};
Result<NormalImages> blockSmoothedNormalsAndVariation(const cv::Mat& depth_m,
                                                      const PinholeCamera& camera,
                                                      const NormalOptions& options = {});

/// The rays of an undistorted camera's pixels tabled once: rx[u] =
/// (u − cx)/fx, ry[v] = (v − cy)/fy, so p_C = d·(rx[u], ry[v], 1) gives
/// backProject()'s doubles without its per-pixel work. Meaningless for a
/// camera with distortion.
void fillRays(const PinholeCamera& camera, std::vector<double>& rx, std::vector<double>& ry);

/// Buffers normalPlanes() reuses from call to call (they only grow): the
/// forest computes normals on every frame, and the double integral image
/// alone is (w+1)(h+1)·32 bytes (≈ 10 MB at 640×480).
struct NormalScratch {
  std::vector<double> sums;       ///< the integral image of the raw normals
  std::vector<cv::Vec3f> points;  ///< camera-frame points (cameras with distortion)
  std::vector<double> ray_x;      ///< (u − cx)/fx per column (no distortion)
  std::vector<double> ray_y;      ///< (v − cy)/fy per row
};

/// Where normalPlanes() writes: row-major width×height float planes
/// (stride = width). Each group is optional (nullptr = not wanted); every
/// pixel of a wanted plane is written, with `invalid` where
/// blockSmoothedNormalsAndVariation() gives the zero normal.
struct NormalPlanes {
  float* camera[3] = {nullptr, nullptr, nullptr};  ///< the normal's x, y, z (camera frame)
  float* world[3] = {nullptr, nullptr, nullptr};   ///< R_W_C · normal (float)
  Eigen::Matrix3f R_W_C = Eigen::Matrix3f::Identity();
  float* variation = nullptr;  ///< normal variation
  float invalid = 0.0f;
};

/// blockSmoothedNormalsAndVariation() into planes, bit for bit the same
/// values, on `threads` threads (the caller's is one of them; the result
/// does not depend on the count) and without allocating once `scratch`
/// has held an image of this size.
Status normalPlanes(const cv::Mat& depth_m, const PinholeCamera& camera,
                    const NormalOptions& options, int threads, NormalScratch& scratch,
                    const NormalPlanes& out);

}  // namespace semmap
