#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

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

  /// The same as create(), rebuilt in place: reuses this image's buffers
  /// when the size is unchanged (no allocation, no page faults; a stream of
  /// frames keeps one FeatureImage per worker). On error the image is left
  /// empty.
  Status assign(const RgbdFrame& frame);
  Status assign(const cv::Mat& color_rgb, const cv::Mat& depth_m);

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

  /// Sums over [x0, x1) × [y0, y1); the box must lie inside the image
  /// (0 ≤ x0 ≤ x1 ≤ width, same for y). Four cell reads per channel.
  BoxSums boxSums(int x0, int y0, int x1, int y1) const;

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<std::uint8_t> lab_;
  std::vector<float> depth_;
  std::vector<IntegralCell> integral_;
};

}  // namespace semmap
