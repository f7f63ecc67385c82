#pragma once

#include <cstddef>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "semmap/camera/class_probability_image.h"
#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/result.h"
#include "semmap/map/map_index.h"

namespace semmap {

/// Options of backProject().
struct BackProjectionOptions {
  /// Also fill BackProjection::distributions with each pixel's fused class
  /// distribution (C floats a pixel; costs C·4 bytes a pixel).
  bool with_distributions = false;
  /// Row-parallel threads; 0 = all cores. The result does not depend on it.
  int threads = 1;

  Status validate() const;
};

/// The map seen through a real view (SPEC §5, thesis 4.4.1). Images have the
/// depth image's size.
struct BackProjection {
  /// CV_16UC1 argmax class of the pixel's voxel; kIgnoreLabel where depth is
  /// invalid or the voxel is unknown / not occupied.
  cv::Mat labels;
  /// CV_32FC1 fused probability of that class; 0 where labels is ignore.
  cv::Mat confidence;
  /// Only with with_distributions: the fused distributions, valid where a
  /// voxel was found; its prior is empty (the map's beliefs carry Bel0 only).
  ClassProbabilityImage distributions;
  std::size_t pixels_with_depth = 0;  ///< finite depth > 0
  std::size_t pixels_found = 0;       ///< of those, landed in an indexed voxel
  /// pixels_found / pixels_with_depth (0 when no pixel has depth).
  double coverage() const {
    return pixels_with_depth == 0
               ? 0.0
               : static_cast<double>(pixels_found) / static_cast<double>(pixels_with_depth);
  }
};

/// Each pixel with valid depth (finite, > 0; CV_32FC1 metres, along the
/// optical axis, 0 = invalid) is back-projected through `camera` (distortion
/// included) and T_W_C, its voxel looked up in the index, and the voxel's
/// belief becomes the pixel's fused value. Pixels whose voxel is unknown or
/// empty get kIgnoreLabel. kInvalidArgument when depth is not CV_32FC1 of
/// the camera's size, the pose is not finite, or options do not validate.
Result<BackProjection> backProject(const MapIndex& index, const PinholeCamera& camera,
                                   const Eigen::Isometry3d& T_W_C, const cv::Mat& depth_m,
                                   const BackProjectionOptions& options = {});

/// Options of renderView().
struct ViewRenderOptions {
  /// Voxels whose centre lies outside [min_depth_m, max_depth_m] in front
  /// of the camera are not drawn.
  float min_depth_m = 0.05f;
  float max_depth_m = 10.0f;
  /// 1: each voxel is drawn as its own cube, which tiles the surface
  /// without holes (a ray that hits an observed surface passes through the
  /// occupied voxel holding the hit point).
  float cube_scale = 1.0f;  ///< in [0.5, 2]
  /// A surfel is clipped to its cube grown by this fraction of the cube's
  /// half-edge, so neighbouring surfels overlap a little and rounding
  /// leaves no cracks between them.
  float surfel_tolerance = 0.1f;  ///< in [0, 1]
  /// Threads over horizontal bands of the image; 0 = all cores. The result
  /// does not depend on it.
  int threads = 1;

  Status validate() const;
};

/// "What would I see from here": the map rendered from a pose and
/// intrinsics alone.
struct RenderedView {
  cv::Mat labels;      ///< CV_16UC1 argmax class of the visible voxel; kIgnoreLabel = nothing
  cv::Mat confidence;  ///< CV_32FC1 its fused probability; 0 = nothing
  /// CV_32FC1 camera z of the visible surface (see renderView); 0 = nothing.
  cv::Mat depth_m;
  std::size_t voxels_drawn = 0;  ///< voxels that passed culling and were rasterised
  std::size_t pixels_covered = 0;
};

/// Projects every occupied voxel of the index inside the view frustum into
/// a z-buffer of exact per-pixel depth. Each voxel is drawn as its surfel
/// (MapIndex::surfels(): the plane through its mean point with the fitted
/// normal, clipped to the surfel's box inside the cube grown by
/// surfel_tolerance): it covers the pixels whose ray meets that clipped
/// plane, at the depth where it meets it, nearest wins (ties: the first
/// drawn). A voxel without a normal is drawn as its cube, at the midpoint of
/// the ray's chord through it. So silhouettes stop at the surfels' rims
/// instead of spilling a splat over the background, and a surface seen at a
/// grazing angle gets its plane's depth rather than a cube's. Whole blocks
/// are culled against the frustum and drawn front to back; blocks and
/// voxels whose screen box is already covered by nearer surfaces are
/// skipped. The pinhole model only: distortion is ignored (the rendered
/// image is the undistorted view). kInvalidArgument for a non-finite pose
/// or bad options.
Result<RenderedView> renderView(const MapIndex& index, const PinholeCamera& camera,
                                const Eigen::Isometry3d& T_W_C,
                                const ViewRenderOptions& options = {});

/// Colours a label image with the class table (RGB, CV_8UC3; ignore = black),
/// for pictures of back-projections and renders.
cv::Mat colorizeLabels(const cv::Mat& labels, const ClassTable& classes);

}  // namespace semmap
