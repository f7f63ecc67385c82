#pragma once

/// @file
/// Bounded decoding of PNG/JPEG bytes that come from outside (clients,
/// files): the header is read and checked first (image_header.h), so a
/// decode never allocates more than the caller allows and never runs on a
/// truncated file.
///
/// Thread safe; never throws (OpenCV exceptions become kInvalidArgument).

#include <cstdint>
#include <string_view>

#include <opencv2/core.hpp>

#include "semmap/camera/image_header.h"
#include "semmap/camera/pinhole_camera.h"
#include "semmap/core/result.h"

namespace semmap {

/// Most pixels one decoded image may have: 4096x4096. Together with
/// PinholeCamera::kMaxImageSidePx per side it bounds a colour decode to
/// 48 MiB (50 ms to 0.5 s), whatever a small file claims.
inline constexpr std::uint64_t kDefaultMaxDecodedPixels = 4096ull * 4096ull;

/// What decodeImage() must find before it decodes.
struct ImageExpectation {
  ImageFormat format = ImageFormat::kPng;
  std::uint32_t width_px = 0;  ///< the size the sender declared
  std::uint32_t height_px = 0;
  std::uint64_t max_pixels = kDefaultMaxDecodedPixels;
  /// 0 = any; else the channels the file must store (16-bit depth: 1).
  int channels = 0;
  /// 0 = any; else the bits per sample the file must store (16-bit depth: 16).
  int bit_depth = 0;
};

/// inspectImage(), then kInvalidArgument unless the format, size, channels
/// and bit depth are what `expected` says and the pixel count is within
/// `expected.max_pixels` and both sides within kMaxImageSidePx; only then
/// cv::imdecode with `cv_flags` (as cv::imread), and a final check that the
/// decoded image has the declared size. `what` prefixes messages.
Result<cv::Mat> decodeImage(std::string_view bytes, const ImageExpectation& expected, int cv_flags,
                            std::string_view what);

}  // namespace semmap
