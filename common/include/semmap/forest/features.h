#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "semmap/core/status.h"
#include "semmap/forest/feature_image.h"

namespace semmap {

/// The four feature kinds of SPEC §2 (thesis 4.2.1–4.2.5) and the
/// geometric kinds of issue 23. Values are stored in model files: never
/// renumber.
///
/// Geometric kinds are point features on a geometry plane of the
/// FeatureImage: g_c1(q + u/d(q)) − g_c2(q + v/d(q)), where the channel
/// selects the plane (normal: 0–2 = x, y, z; height and curvature: 0) and
/// channel kZeroChannel reads 0 everywhere, so "g(q + u/d(q)) − 0" tests
/// the value itself (the height of a point, not only a difference).
enum class FeatureKind : std::uint8_t {
  kDepthPoint = 0,        ///< d(q + u/d(q)) − d(q + v/d(q))
  kColorPoint = 1,        ///< c1(q + u/d(q)) − c2(q + v/d(q))
  kDepthRegion = 2,       ///< mean depth of box 1 − mean depth of box 2
  kColorRegion = 3,       ///< mean of c1 over box 1 − mean of c2 over box 2
  kNormalPoint = 4,       ///< camera-frame normal components (unitless, [−1, 1])
  kWorldNormalPoint = 5,  ///< world-frame normal components (needs the pose)
  kHeightPoint = 6,       ///< height above the floor (metres; needs the pose)
  kCurvaturePoint = 7,    ///< normal variation of the block ([0, 1])
};
inline constexpr int kNumFeatureKinds = 8;
/// The kinds of model format 2 and older.
inline constexpr int kNumThesisFeatureKinds = 4;
/// The channel value of a geometric kind that reads 0 (see FeatureKind).
inline constexpr std::uint8_t kZeroChannel = 3;
std::string_view toString(FeatureKind kind);
inline bool isColorKind(FeatureKind k) {
  return k == FeatureKind::kColorPoint || k == FeatureKind::kColorRegion;
}
inline bool isRegionKind(FeatureKind k) {
  return k == FeatureKind::kDepthRegion || k == FeatureKind::kColorRegion;
}
inline bool isGeometricKind(FeatureKind k) {
  return static_cast<int>(k) >= kNumThesisFeatureKinds;
}
/// The number of real channels of a geometric kind (3 for the normals, 1
/// otherwise); kZeroChannel is valid in addition.
inline int geometricChannels(FeatureKind k) {
  return k == FeatureKind::kNormalPoint || k == FeatureKind::kWorldNormalPoint ? 3 : 1;
}
/// The geometry plane a geometric kind reads for a real channel.
inline GeometryPlane geometryPlaneOf(FeatureKind k, int channel) {
  switch (k) {
    case FeatureKind::kNormalPoint:
      return static_cast<GeometryPlane>(channel);
    case FeatureKind::kWorldNormalPoint:
      return static_cast<GeometryPlane>(3 + channel);
    case FeatureKind::kHeightPoint:
      return GeometryPlane::kHeight;
    default:
      return GeometryPlane::kVariation;
  }
}

/// Which families the trainer draws candidates from: a bit set (SPEC §3:
/// colour = colour point + colour region, depth = depth point + depth
/// region; issue 23: one geometric kind each). Stored in model files.
enum class FeatureFamilies : std::uint8_t {
  kColor = 1,
  kDepth = 2,
  kColorAndDepth = 3,
  kNormal = 4,       ///< kNormalPoint
  kWorldNormal = 8,  ///< kWorldNormalPoint
  kHeight = 16,      ///< kHeightPoint
  kCurvature = 32,   ///< kCurvaturePoint
};
inline constexpr unsigned kAllFeatureFamilyBits = 63;
inline FeatureFamilies operator|(FeatureFamilies a, FeatureFamilies b) {
  return static_cast<FeatureFamilies>(static_cast<unsigned>(a) | static_cast<unsigned>(b));
}
inline bool hasFamily(FeatureFamilies set, FeatureFamilies family) {
  return (static_cast<unsigned>(set) & static_cast<unsigned>(family)) ==
         static_cast<unsigned>(family);
}
/// "color", "depth", "both" for the thesis's three sets (as before issue
/// 23), else the families' names joined by commas, e.g.
/// "color,depth,normal,curvature".
std::string toString(FeatureFamilies families);
/// "color" ("colour"), "depth", "both" ("color+depth"), or a list of family
/// names separated by ',' or '+': color, depth, both, normal, world-normal,
/// height, curvature (e.g. "both,normal,curvature").
Result<FeatureFamilies> parseFeatureFamilies(std::string_view text);
/// Whether a family needs the frame's pose (world-normal, height).
inline bool needsPose(FeatureFamilies families) {
  return (static_cast<unsigned>(families) & (static_cast<unsigned>(FeatureFamilies::kWorldNormal) |
                                             static_cast<unsigned>(FeatureFamilies::kHeight))) != 0;
}
/// The FeatureImage geometry groups the kinds of these families read.
unsigned geometryPlanesOf(FeatureFamilies families);
/// The geometry groups a feature kind reads (0 for the thesis's kinds).
unsigned geometryPlanesOf(FeatureKind kind);

/// What a probe reads when it falls outside the image, or when a depth
/// probe / depth region has no valid depth (SPEC §2, "a large positive
/// value"). 1000 lies far beyond every real value (depth ≤ 65 m, 8-bit Lab
/// ≤ 255), and float keeps differences such as 1000 − 1.234 m exact to
/// 6e-5, so thresholds between real values and this one stay meaningful.
inline constexpr float kInvalidProbeValue = 1000.0f;

/// One split feature as stored in a node (POD, 20 bytes). Offsets u = (ux,
/// uy), v = (vx, vy) and region extents (w, h) are in pixel·metres when the
/// forest is depth-normalised and plain pixels otherwise. Channels are 0 =
/// L, 1 = a, 2 = b (colour kinds only). Region extents are ignored by the
/// point kinds.
struct Feature {
  FeatureKind kind = FeatureKind::kDepthPoint;
  std::uint8_t channel_u = 0;
  std::uint8_t channel_v = 0;
  std::uint8_t reserved = 0;  ///< always 0 (kept for alignment and file stability)
  std::int16_t ux = 0, uy = 0, vx = 0, vy = 0;
  std::uint16_t wu = 1, hu = 1, wv = 1, hv = 1;

  friend bool operator==(const Feature&, const Feature&) = default;
};
static_assert(sizeof(Feature) == 20);

/// Feature-space parameters of a forest (stored in the model; the trainer
/// draws features within them, labellers need only `depth_normalized`).
struct FeatureParams {
  static constexpr int kMaxOffsetLimit = 30000;  ///< int16 storage
  static constexpr int kMaxRegionLimit = 30000;

  bool depth_normalized = true;  ///< false: offsets/extents in plain pixels (ablation)
  FeatureFamilies families = FeatureFamilies::kColorAndDepth;
  /// Offsets are drawn uniformly from [−max_offset, max_offset] per axis.
  /// Thesis Table 5.9 compares 30, 70 and 120 px·m; see docs/forest.md.
  int max_offset = 70;
  /// Region extents are drawn uniformly from [1, max_region] per axis.
  int max_region = 20;
  /// How the geometry planes are computed (stored in the model from format
  /// 3, so a labeller computes the normals the forest was trained on;
  /// unused by the thesis's kinds).
  NormalOptions normals;

  Status validate() const;
  friend bool operator==(const FeatureParams&, const FeatureParams&) = default;
};

/// The factor offsets and extents are multiplied with at a query pixel of
/// depth `depth_m` (> 0): 1/d when normalised, 1 otherwise. Computed in
/// float as 1.0f / depth_m; fast labellers must do the same to match.
inline float featureScale(float depth_m, bool depth_normalized) {
  return depth_normalized ? 1.0f / depth_m : 1.0f;
}

namespace internal {
/// Probe coordinate: q + round(offset · scale), rounding half up in float.
inline int probeCoord(int q, std::int16_t offset, float scale) {
  return q + static_cast<int>(std::floor(static_cast<float>(offset) * scale + 0.5f));
}
/// Region extent in pixels: round(extent · scale), at least 1.
inline int regionExtent(std::uint16_t extent, float scale) {
  return std::max(1, static_cast<int>(std::floor(static_cast<float>(extent) * scale + 0.5f)));
}
inline float pointDepth(const FeatureImage& img, int x, int y) {
  if (x < 0 || y < 0 || x >= img.width() || y >= img.height()) return kInvalidProbeValue;
  const float d = img.depthAt(x, y);
  return d > 0.0f ? d : kInvalidProbeValue;
}
inline float pointColor(const FeatureImage& img, int x, int y, int channel) {
  if (x < 0 || y < 0 || x >= img.width() || y >= img.height()) return kInvalidProbeValue;
  return static_cast<float>(img.labAt(x, y, channel));
}
/// A geometric probe: 0 for kZeroChannel, else the plane's value (which is
/// kInvalidProbeValue where undefined), kInvalidProbeValue outside the
/// image or when the image lacks the plane.
inline float pointGeometry(const FeatureImage& img, FeatureKind kind, int x, int y, int channel) {
  if (channel == kZeroChannel) return 0.0f;
  if (x < 0 || y < 0 || x >= img.width() || y >= img.height()) return kInvalidProbeValue;
  const float* plane = img.geometry(geometryPlaneOf(kind, channel));
  if (plane == nullptr) return kInvalidProbeValue;
  return plane[static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width()) +
               static_cast<std::size_t>(x)];
}
/// Box of w×h pixels centred on (px, py): [px − w/2, px − w/2 + w), clipped
/// to the image. Colour: channel mean over the clipped box; depth: mean over
/// its valid pixels. kInvalidProbeValue when the clipped box is empty or
/// (depth) has no valid pixel. Means are computed in double, then rounded
/// to float.
inline float regionMean(const FeatureImage& img, int px, int py, int w, int h, bool depth,
                        int channel) {
  const int x0 = std::max(0, px - w / 2);
  const int y0 = std::max(0, py - h / 2);
  const int x1 = std::min(img.width(), px - w / 2 + w);
  const int y1 = std::min(img.height(), py - h / 2 + h);
  if (x0 >= x1 || y0 >= y1) return kInvalidProbeValue;
  const BoxSums s = img.boxSums(x0, y0, x1, y1);
  if (depth) {
    if (s.count == 0) return kInvalidProbeValue;
    return static_cast<float>(s.depth_m / static_cast<double>(s.count));
  }
  const double area = static_cast<double>(x1 - x0) * static_cast<double>(y1 - y0);
  return static_cast<float>(static_cast<double>(s.lab[channel]) / area);
}
}  // namespace internal

/// The feature value at query pixel (x, y) (inside the image, valid depth)
/// with `scale` from featureScale(). Exactly SPEC §2: the two probes are
/// evaluated independently, each reading kInvalidProbeValue when invalid,
/// and the result is probe u minus probe v. The reference for every
/// labeller; thread safe.
inline float evaluateFeature(const FeatureImage& img, const Feature& f, int x, int y, float scale) {
  const int pux = internal::probeCoord(x, f.ux, scale);
  const int puy = internal::probeCoord(y, f.uy, scale);
  const int pvx = internal::probeCoord(x, f.vx, scale);
  const int pvy = internal::probeCoord(y, f.vy, scale);
  switch (f.kind) {
    case FeatureKind::kDepthPoint:
      return internal::pointDepth(img, pux, puy) - internal::pointDepth(img, pvx, pvy);
    case FeatureKind::kColorPoint:
      return internal::pointColor(img, pux, puy, f.channel_u) -
             internal::pointColor(img, pvx, pvy, f.channel_v);
    case FeatureKind::kDepthRegion:
      return internal::regionMean(img, pux, puy, internal::regionExtent(f.wu, scale),
                                  internal::regionExtent(f.hu, scale), true, 0) -
             internal::regionMean(img, pvx, pvy, internal::regionExtent(f.wv, scale),
                                  internal::regionExtent(f.hv, scale), true, 0);
    case FeatureKind::kColorRegion:
      return internal::regionMean(img, pux, puy, internal::regionExtent(f.wu, scale),
                                  internal::regionExtent(f.hu, scale), false, f.channel_u) -
             internal::regionMean(img, pvx, pvy, internal::regionExtent(f.wv, scale),
                                  internal::regionExtent(f.hv, scale), false, f.channel_v);
    case FeatureKind::kNormalPoint:
    case FeatureKind::kWorldNormalPoint:
    case FeatureKind::kHeightPoint:
    case FeatureKind::kCurvaturePoint:
      return internal::pointGeometry(img, f.kind, pux, puy, f.channel_u) -
             internal::pointGeometry(img, f.kind, pvx, pvy, f.channel_v);
  }
  return 0.0f;
}

}  // namespace semmap
