// PNG/JPEG header inspection, and the bounded decode behind it.
#include <opencv2/imgcodecs.hpp>

#include "fuzz_target.h"
#include "semmap/camera/image_decode.h"
#include "semmap/camera/image_header.h"
#include "semmap/core/check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace semmap;
  const std::string_view bytes = fuzz::asText(data, size);
  Result<ImageHeader> header = inspectImage(bytes, "fuzz");
  if (!header.isOk()) return 0;
  SEMMAP_CHECK(header->width_px > 0 && header->height_px > 0) << "inspectImage accepted size 0";
  // Decode what the header says, with a pixel budget that keeps one run
  // fast; the decoder must honour the checked header (or fail cleanly).
  ImageExpectation expected;
  expected.format = header->format;
  expected.width_px = header->width_px;
  expected.height_px = header->height_px;
  expected.max_pixels = 1u << 16;
  Result<cv::Mat> image = decodeImage(bytes, expected, cv::IMREAD_UNCHANGED, "fuzz");
  if (image.isOk()) {
    SEMMAP_CHECK(static_cast<std::uint32_t>(image->cols) == header->width_px &&
                 static_cast<std::uint32_t>(image->rows) == header->height_px)
        << "decoded size differs from the checked header";
  }
  return 0;
}
