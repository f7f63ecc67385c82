#include "semmap/camera/image_decode.h"

#include <exception>
#include <string>

#include <opencv2/imgcodecs.hpp>

namespace semmap {
namespace {

const char* formatName(ImageFormat format) {
  return format == ImageFormat::kPng ? "PNG" : "JPEG";
}

std::string sizeText(std::uint64_t w, std::uint64_t h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

}  // namespace

Result<cv::Mat> decodeImage(std::string_view bytes, const ImageExpectation& expected, int cv_flags,
                            std::string_view what_view) {
  const std::string what(what_view);
  const std::string name = formatName(expected.format);
  if (bytes.empty()) return invalidArgumentError(what + ": " + name + " data is empty");
  SEMMAP_ASSIGN_OR_RETURN(const ImageHeader header, inspectImage(bytes, what));
  if (header.format != expected.format) {
    return invalidArgumentError(what + ": declared " + name + " but the data is a " +
                                formatName(header.format));
  }
  const auto max_side = static_cast<std::uint32_t>(PinholeCamera::kMaxImageSidePx);
  if (header.width_px > max_side || header.height_px > max_side ||
      header.pixelCount() > expected.max_pixels) {
    return invalidArgumentError(
        what + ": " + name + " header says " + sizeText(header.width_px, header.height_px) +
        ", over the limit of " + std::to_string(max_side) + " pixels per side and " +
        std::to_string(expected.max_pixels) + " pixels");
  }
  if (header.width_px != expected.width_px || header.height_px != expected.height_px) {
    return invalidArgumentError(
        what + ": declared " + sizeText(expected.width_px, expected.height_px) + " but the " +
        name + " header says " + sizeText(header.width_px, header.height_px));
  }
  if (expected.channels != 0 && header.channels != expected.channels) {
    return invalidArgumentError(what + ": " + name + " has " + std::to_string(header.channels) +
                                " channel(s), expected " + std::to_string(expected.channels));
  }
  if (expected.bit_depth != 0 && header.bit_depth != expected.bit_depth) {
    return invalidArgumentError(what + ": " + name + " has " + std::to_string(header.bit_depth) +
                                "-bit samples, expected " + std::to_string(expected.bit_depth));
  }
  cv::Mat decoded;
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                         const_cast<char*>(bytes.data()));
    decoded = cv::imdecode(buffer, cv_flags);
  } catch (const std::exception&) {
    decoded.release();
  }
  if (decoded.empty()) {
    return invalidArgumentError(what + ": " + name + " data (" + std::to_string(bytes.size()) +
                                " bytes) could not be decoded");
  }
  // EXIF orientation can swap the sides of a JPEG during decoding.
  if (static_cast<std::uint32_t>(decoded.cols) != expected.width_px ||
      static_cast<std::uint32_t>(decoded.rows) != expected.height_px) {
    return invalidArgumentError(what + ": declared " +
                                sizeText(expected.width_px, expected.height_px) +
                                " but the data decodes to " + sizeText(decoded.cols, decoded.rows));
  }
  return decoded;
}

}  // namespace semmap
