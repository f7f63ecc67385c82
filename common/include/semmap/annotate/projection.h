#pragma once

#include <optional>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/result.h"

namespace semmap::annotate {

/// Why an operation was not re-applied on an image.
enum class SeedSkip {
  kNone,              ///< applied
  kNoSeedDepth,       ///< the seed pixel on the source image has no depth
  kBehindCamera,      ///< the seed point is behind (or at) the other camera
  kOutsideImage,      ///< it projects outside the other image
  kNoDepthThere,      ///< the other image has no depth where it lands
  kDifferentSurface,  ///< the other image sees a different surface there (occlusion)
  kSeedUnusable,      ///< it lands, but on a pixel the tool cannot start from
};
std::string_view toString(SeedSkip skip);
inline constexpr int kNumSeedSkips = 7;

/// How far the other image's depth may differ from the projected seed's z
/// before the seed counts as landing on a different surface:
/// max(absolute_m, relative · z).
struct SurfaceTolerance {
  float absolute_m = 0.05f;
  float relative = 0.03f;
  float at(double z_m) const { return std::max(absolute_m, relative * static_cast<float>(z_m)); }
  Status validate() const;
};

struct ProjectedSeed {
  SeedSkip skip = SeedSkip::kNone;
  Eigen::Vector2i px{0, 0};  ///< valid when skip == kNone
  double z_m = 0.0;          ///< the point's depth in the other camera
};

/// The seed's world point: the source image's depth at the seed pixel
/// back-projected and moved by T_W_C (the thesis's T_1,0), nullopt without
/// depth there.
std::optional<Eigen::Vector3d> seedPointW(const Eigen::Vector2i& seed_px, const cv::Mat& depth_m,
                                          const PinholeCamera& camera,
                                          const Eigen::Isometry3d& T_W_C);

/// Eq. 4.11: p_2 = T_2w⁻¹ · p_W (p_W = T_1w · p_seed), then the pinhole
/// projection of the other camera, rounded to a pixel. Checks in order:
/// in front of the camera, inside the image, depth at the pixel, and that
/// depth within `tolerance` of p_2's z (else a different surface: the seed
/// is hidden there). `depth_m` is the other image's CV_32FC1 depth.
ProjectedSeed projectSeed(const Eigen::Vector3d& p_W, const PinholeCamera& camera,
                          const Eigen::Isometry3d& T_W_C, const cv::Mat& depth_m,
                          const SurfaceTolerance& tolerance);

/// World points of the box's pixels with depth (every stride_px-th pixel in
/// both directions), for re-applying a rectangle.
std::vector<Eigen::Vector3d> boxPointsW(const cv::Rect& box_px, const cv::Mat& depth_m,
                                        const PinholeCamera& camera, const Eigen::Isometry3d& T_W_C,
                                        int stride_px);

/// The rectangle on another image: the bounding box of the box points that
/// project in front of the camera and inside the image (thesis Fig. 4.2,
/// the hull of the projected pixels), nullopt (with the reason) when fewer
/// than min_points do. Points are not tested for visibility: the box marks
/// where the object may be, hidden or not.
std::optional<cv::Rect> projectBox(const std::vector<Eigen::Vector3d>& points_W,
                                   const PinholeCamera& camera, const Eigen::Isometry3d& T_W_C,
                                   std::size_t min_points, SeedSkip* reason);

}  // namespace semmap::annotate
