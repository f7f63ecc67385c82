#pragma once

/// @file
/// What a PNG or JPEG says about itself, read without decoding a pixel.
///
/// Decoders allocate the image the header declares before they look at the
/// data, so a 200 KB JPEG that claims 30000x30000 costs gigabytes and seconds
/// inside cv::imdecode. Anything that decodes bytes from a client first asks
/// inspectImage() and compares the size with what it expects and what it
/// allows. inspectImage() also walks the file's structure to its end marker,
/// so a truncated file is refused instead of being decoded into grey rows
/// (libjpeg pads a short JPEG and only warns).
///
/// Cost: O(number of PNG chunks) or one pass over the JPEG bytes, no
/// allocation. Pure functions, thread safe, never throw.

#include <cstdint>
#include <string_view>

#include "semmap/core/result.h"

namespace semmap {

enum class ImageFormat { kPng, kJpeg };

/// The header facts a caller needs to bound and check a decode.
struct ImageHeader {
  ImageFormat format = ImageFormat::kPng;
  std::uint32_t width_px = 0;
  std::uint32_t height_px = 0;
  /// Channels the file stores: PNG 1 (grey), 2 (grey+alpha), 3 (RGB or
  /// palette), 4 (RGBA); JPEG 1, 3 or 4 components.
  int channels = 0;
  /// Bits per sample: PNG 1, 2, 4, 8 or 16; JPEG 8 or 12.
  int bit_depth = 0;

  std::uint64_t pixelCount() const { return static_cast<std::uint64_t>(width_px) * height_px; }
};

/// Which format `bytes` starts with, from the signature alone;
/// kInvalidArgument when neither.
Result<ImageFormat> sniffImageFormat(std::string_view bytes);

/// Parses the header of a PNG or JPEG and checks that the file is complete:
/// a PNG's chunks must be well formed up to IEND with IHDR first and at
/// least one IDAT; a JPEG's segments must be well formed, with exactly one
/// frame header (SOFn) before the first scan and the entropy-coded data
/// ending in an EOI marker. Bytes after the end marker are ignored, as
/// decoders do. `what` prefixes messages ("frame.color: JPEG").
/// kInvalidArgument for anything else: no signature, a zero or
/// out-of-format size, an unknown PNG colour type or bit depth, a JPEG whose
/// height comes from a DNL marker, a truncated file.
Result<ImageHeader> inspectImage(std::string_view bytes, std::string_view what = "image");

}  // namespace semmap
