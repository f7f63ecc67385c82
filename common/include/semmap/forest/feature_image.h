#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "semmap/camera/normals.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"

namespace semmap {

/// One cell of the 5-channel integral image: sums over the pixels above and
/// to the left (exclusive) of its position. Colour sums are 32-bit unsigned
/// integers over 8-bit Lab values and the valid-depth count; they are exact
/// because a box of at most kMaxFeatureImagePixels pixels sums to < 2^32.
/// Depth sums are double (metres; invalid pixels contribute 0): float sums
/// lose centimetres on small boxes (TOOLCHAIN.md).
struct IntegralCell {
  double depth_m = 0.0;     ///< sum of valid depths
  std::uint32_t count = 0;  ///< number of valid-depth pixels
  std::uint32_t l = 0;      ///< sum of L (8-bit Lab units, see FeatureImage)
  std::uint32_t a = 0;
  std::uint32_t b = 0;
};

/// Box sums of one region: pixels [x0, x1) × [y0, y1), already clipped.
struct BoxSums {
  double depth_m = 0.0;
  std::uint32_t count = 0;
  std::uint32_t lab[3] = {0, 0, 0};
};

/// The per-pixel geometry planes of a FeatureImage that the geometric
/// feature kinds read (issue 23): float images, row-major, holding
/// kInvalidProbeValue (features.h) wherever the value is undefined.
enum class GeometryPlane : std::uint8_t {
  kNormalCameraX = 0,  ///< block-smoothed unit normal, camera frame (x, y, z)
  kNormalCameraY = 1,
  kNormalCameraZ = 2,
  kNormalWorldX = 3,  ///< the same normal rotated into the world frame by T_W_C
  kNormalWorldY = 4,
  kNormalWorldZ = 5,
  kHeight = 6,     ///< metres above the floor along the world up axis
  kVariation = 7,  ///< normal variation 1 − |mean normal| of the block (NormalImages)
};
inline constexpr int kNumGeometryPlanes = 8;

/// Bit masks of GeometryImages: which groups of planes to compute.
inline constexpr unsigned kGeometryNormalCamera = 1u;  ///< planes 0–2
inline constexpr unsigned kGeometryNormalWorld = 2u;   ///< planes 3–5 (needs T_W_C)
inline constexpr unsigned kGeometryHeight = 4u;        ///< plane 6 (needs T_W_C)
inline constexpr unsigned kGeometryVariation = 8u;     ///< plane 7
inline constexpr unsigned kGeometryWorldFrame = kGeometryNormalWorld | kGeometryHeight;

/// Where the floor is, for the height-above-floor plane. Values the
/// session or dataset knows are given; what is left unset is estimated on
/// every frame from its dominant plane: the up axis as the mean world
/// normal of the most populated cell of a histogram of the frame's
/// block-smoothed normals over the sphere (the normals face the camera, so
/// a floor or table seen from above gives "up"), and the floor height as
/// the median up-coordinate of the points of the most populated 2 cm
/// height bin among the pixels whose normal lies within
/// `max_plane_angle_deg` of up. In a tabletop view the dominant plane is
/// the table, so heights are then "above the table": consistent within a
/// sequence as long as the same surface dominates. Give both values when
/// they are known (a mapped room, a robot's base frame).
struct FloorOptions {
  static constexpr double kDefaultMaxPlaneAngleDeg = 15.0;

  /// The world's up axis (world frame, normalised on use; non-zero).
  std::optional<Eigen::Vector3d> up_W;
  /// The floor's height: floor points p_W satisfy up_W·p_W = floor_height_m
  /// (metres, world frame). Needs up_W.
  std::optional<double> floor_height_m;
  /// Normals within this angle of up count as the plane (degrees, (0, 90)).
  double max_plane_angle_deg = kDefaultMaxPlaneAngleDeg;

  Status validate() const;
};

/// What FeatureImage::assign computes beyond colour and depth.
struct GeometrySpec {
  unsigned planes = 0;  ///< kGeometry* bits; 0 = no geometry (the thesis's features)
  NormalOptions normals;
  FloorOptions floor;

  Status validate() const;
};

/// The per-frame preprocessing every forest labeller and the trainer share:
/// the colour converted to CIE Lab and the 5-channel integral image
/// (L, a, b, depth with invalid = 0, valid count), plus the depth image.
///
/// Lab is OpenCV's 8-bit encoding of CIE Lab (D65): L·255/100, a + 128,
/// b + 128, each 0..255. Feature values therefore use these units for
/// colour and metres for depth.
///
/// Layout (for SIMD readers): `lab()` is row-major interleaved L,a,b per
/// pixel (3 bytes), `depth()` row-major float metres (0 = invalid), and
/// `integral()` row-major (width+1)×(height+1) cells where cell (x, y) sums
/// pixels [0,x)×[0,y). Immutable after create(); thread safe to read.
class FeatureImage {
 public:
  /// Images up to 4096×4096 keep the 32-bit colour sums exact.
  static constexpr std::int64_t kMaxFeatureImagePixels = std::int64_t{1} << 24;

  FeatureImage() = default;

  /// From a frame's colour (CV_8UC3 RGB) and depth_m (CV_32FC1, 0 invalid).
  /// kInvalidArgument when either is missing, of the wrong type or size, or
  /// larger than kMaxFeatureImagePixels.
  static Result<FeatureImage> create(const RgbdFrame& frame);
  static Result<FeatureImage> create(const cv::Mat& color_rgb, const cv::Mat& depth_m);
  /// With the geometry planes of `geometry` computed too (once per frame,
  /// integral images; cost independent of the block size). kInvalidArgument
  /// also when a plane is requested and the frame's camera does not match
  /// its depth image, or a world-frame plane is requested and the frame has
  /// no pose T_W_C.
  /// The geometry runs on `threads` threads (the caller's is one of them;
  /// the planes do not depend on the count).
  static Result<FeatureImage> create(const RgbdFrame& frame, const GeometrySpec& geometry,
                                     int threads = 1);

  /// The same as create(), rebuilt in place: reuses this image's buffers
  /// when the size is unchanged (no allocation, no page faults; a stream of
  /// frames keeps one FeatureImage per worker). On error the image is left
  /// empty.
  /// The integral image is built on `threads` threads (the caller's is one
  /// of them; the sums do not depend on the count).
  Status assign(const RgbdFrame& frame, int threads = 1);
  Status assign(const cv::Mat& color_rgb, const cv::Mat& depth_m, int threads = 1);
  /// With the geometry too; its working buffers (the normals' integral
  /// image) are reused as well, and it runs on `threads` threads.
  Status assign(const RgbdFrame& frame, const GeometrySpec& geometry, int threads = 1);

  int width() const { return width_; }
  int height() const { return height_; }
  bool empty() const { return width_ == 0; }

  const std::uint8_t* lab() const { return lab_.data(); }
  const float* depth() const { return depth_.data(); }
  const IntegralCell* integral() const { return integral_.data(); }

  /// Lab channel c (0 = L, 1 = a, 2 = b) at an in-image pixel.
  std::uint8_t labAt(int x, int y, int c) const {
    return lab_[(static_cast<std::size_t>(y) * width_ + x) * 3 + c];
  }
  float depthAt(int x, int y) const { return depth_[static_cast<std::size_t>(y) * width_ + x]; }
  const IntegralCell& cell(int x, int y) const {
    return integral_[static_cast<std::size_t>(y) * (width_ + 1) + x];
  }

  /// The kGeometry* groups this image holds.
  unsigned geometryPlanes() const { return geometry_planes_; }
  bool hasGeometry(unsigned planes) const { return (geometry_planes_ & planes) == planes; }
  /// Row-major width×height floats of `plane`, nullptr when not computed.
  const float* geometry(GeometryPlane plane) const {
    return hasGeometry(groupOf(plane)) ? planes_[static_cast<std::size_t>(plane)].data() : nullptr;
  }
  /// The kGeometry* group a plane belongs to.
  static constexpr unsigned groupOf(GeometryPlane plane) {
    const auto p = static_cast<int>(plane);
    return p < 3    ? kGeometryNormalCamera
           : p < 6  ? kGeometryNormalWorld
           : p == 6 ? kGeometryHeight
                    : kGeometryVariation;
  }
  /// The up axis (unit, world frame) and floor height the height plane was
  /// computed with: given, or estimated on this frame. Meaningful only when
  /// hasGeometry(kGeometryHeight).
  const Eigen::Vector3d& upAxisW() const { return up_W_; }
  double floorHeightM() const { return floor_height_m_; }

  /// Sums over [x0, x1) × [y0, y1); the box must lie inside the image
  /// (0 ≤ x0 ≤ x1 ≤ width, same for y). Four cell reads per channel.
  BoxSums boxSums(int x0, int y0, int x1, int y1) const;

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<std::uint8_t> lab_;
  std::vector<float> depth_;
  std::vector<IntegralCell> integral_;
  unsigned geometry_planes_ = 0;
  std::array<std::vector<float>, kNumGeometryPlanes> planes_;
  Eigen::Vector3d up_W_ = Eigen::Vector3d::UnitZ();
  double floor_height_m_ = 0.0;

  // Working buffers of the geometry, kept for the next frame.
  NormalScratch normal_scratch_;
  std::vector<std::int16_t> normal_bins_;           // dominantNormal's histogram cells
  std::vector<std::pair<float, int>> floor_votes_;  // up-facing heights and their bins
  std::vector<float> floor_bin_;

  Status computeGeometry(const RgbdFrame& frame, const GeometrySpec& geometry, int threads);
};

}  // namespace semmap
