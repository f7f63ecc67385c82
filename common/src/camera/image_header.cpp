#include "semmap/camera/image_header.h"

#include <array>
#include <cstring>
#include <string>

namespace semmap {
namespace {

constexpr std::array<unsigned char, 8> kPngSignature = {0x89, 'P',  'N',  'G',
                                                        '\r', '\n', 0x1A, '\n'};
// PNG limits chunk lengths and image sides to 2^31 - 1 (PNG spec 5.3, 11.2.2).
constexpr std::uint32_t kPngMaxU31 = 0x7FFFFFFFu;

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}
std::uint16_t be16(const unsigned char* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}

Status bad(std::string_view what, const std::string& message) {
  return invalidArgumentError(std::string(what) + ": " + message);
}

// Channels for a PNG colour type with the bit depths it allows (PNG spec
// 11.2.2, table 11.1); 0 for a combination the format does not have.
int pngChannels(int colour_type, int bit_depth) {
  const bool d8or16 = bit_depth == 8 || bit_depth == 16;
  const bool d1to8 = bit_depth == 1 || bit_depth == 2 || bit_depth == 4 || bit_depth == 8;
  switch (colour_type) {
    case 0:
      return (d1to8 || bit_depth == 16) ? 1 : 0;
    case 2:
      return d8or16 ? 3 : 0;
    case 3:
      return d1to8 ? 3 : 0;
    case 4:
      return d8or16 ? 2 : 0;
    case 6:
      return d8or16 ? 4 : 0;
    default:
      return 0;
  }
}

Result<ImageHeader> inspectPng(std::string_view bytes, std::string_view what) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::size_t n = bytes.size();
  std::size_t at = kPngSignature.size();
  ImageHeader header;
  header.format = ImageFormat::kPng;
  bool seen_ihdr = false;
  bool seen_idat = false;
  while (true) {
    if (n - at < 12) {
      return bad(what, "PNG is truncated at byte " + std::to_string(at) + " of " +
                           std::to_string(n) + " (no IEND chunk)");
    }
    const std::uint32_t length = be32(p + at);
    const unsigned char* type = p + at + 4;
    if (length > kPngMaxU31 || length > n - at - 12) {
      return bad(what, "PNG chunk at byte " + std::to_string(at) + " claims " +
                           std::to_string(length) + " bytes, more than the file holds");
    }
    const unsigned char* data = type + 4;
    const bool is_ihdr = std::memcmp(type, "IHDR", 4) == 0;
    if (!seen_ihdr) {
      if (!is_ihdr || length != 13) return bad(what, "PNG does not start with a 13-byte IHDR");
      header.width_px = be32(data);
      header.height_px = be32(data + 4);
      header.bit_depth = data[8];
      const int colour_type = data[9];
      if (header.width_px == 0 || header.height_px == 0 || header.width_px > kPngMaxU31 ||
          header.height_px > kPngMaxU31) {
        return bad(what, "PNG size " + std::to_string(header.width_px) + "x" +
                             std::to_string(header.height_px) + " is not a valid size");
      }
      header.channels = pngChannels(colour_type, header.bit_depth);
      if (header.channels == 0) {
        return bad(what, "PNG colour type " + std::to_string(colour_type) + " with bit depth " +
                             std::to_string(header.bit_depth) + " is not a PNG format");
      }
      if (data[10] != 0 || data[11] != 0 || data[12] > 1) {
        return bad(what, "PNG compression, filter or interlace method is unknown");
      }
      seen_ihdr = true;
    } else if (is_ihdr) {
      return bad(what, "PNG has a second IHDR chunk");
    } else if (std::memcmp(type, "IDAT", 4) == 0) {
      seen_idat = true;
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      if (!seen_idat) return bad(what, "PNG has no image data (no IDAT chunk)");
      return header;
    }
    at += 12 + static_cast<std::size_t>(length);
  }
}

// JPEG markers (ITU T.81 table B.1).
constexpr unsigned char kSoi = 0xD8;
constexpr unsigned char kEoi = 0xD9;
constexpr unsigned char kSos = 0xDA;
constexpr unsigned char kDnl = 0xDC;
constexpr unsigned char kTem = 0x01;

bool isRst(unsigned char m) {
  return m >= 0xD0 && m <= 0xD7;
}
// SOF0..SOF15 except DHT (C4), JPG (C8) and DAC (CC).
bool isSof(unsigned char m) {
  return m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
}

Result<ImageHeader> inspectJpeg(std::string_view bytes, std::string_view what) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::size_t n = bytes.size();
  std::size_t at = 2;  // after SOI
  ImageHeader header;
  header.format = ImageFormat::kJpeg;
  bool seen_sof = false;
  bool seen_sos = false;
  auto truncated = [&](std::size_t where) {
    return bad(what, "JPEG is truncated at byte " + std::to_string(where) + " of " +
                         std::to_string(n) + " (no EOI marker)");
  };
  while (true) {
    if (at >= n) return truncated(at);
    if (p[at] != 0xFF) {
      return bad(what, "JPEG has no marker at byte " + std::to_string(at) + " where one must be");
    }
    while (at < n && p[at] == 0xFF) ++at;  // fill bytes before a marker are allowed
    if (at >= n) return truncated(at);
    const unsigned char marker = p[at++];
    if (marker == kEoi) {
      if (!seen_sof || !seen_sos) return bad(what, "JPEG ends before its first scan");
      return header;
    }
    if (marker == kSoi) return bad(what, "JPEG has a second SOI marker");
    if (marker == 0x00) return bad(what, "JPEG has a stuffed zero outside a scan");
    if (isRst(marker) || marker == kTem) continue;  // standalone markers
    if (n - at < 2) return truncated(at);
    const std::uint16_t length = be16(p + at);
    if (length < 2 || length > n - at) {
      if (length >= 2) return truncated(n);
      return bad(what, "JPEG segment at byte " + std::to_string(at) + " has length " +
                           std::to_string(length));
    }
    const unsigned char* seg = p + at + 2;
    const std::size_t seg_len = length - 2u;
    if (isSof(marker)) {
      if (seen_sof) return bad(what, "JPEG has more than one frame header");
      if (seg_len < 6) return bad(what, "JPEG frame header is too short");
      header.bit_depth = seg[0];
      header.height_px = be16(seg + 1);
      header.width_px = be16(seg + 3);
      header.channels = seg[5];
      if (header.height_px == 0) {
        return bad(what, "JPEG takes its height from a DNL marker, which is not supported");
      }
      if (header.width_px == 0) return bad(what, "JPEG width is 0");
      if (header.bit_depth != 8 && header.bit_depth != 12) {
        return bad(what, "JPEG sample precision " + std::to_string(header.bit_depth) +
                             " is not 8 or 12 bits");
      }
      if (header.channels != 1 && header.channels != 3 && header.channels != 4) {
        return bad(what, "JPEG has " + std::to_string(header.channels) +
                             " components (1, 3 or 4 are supported)");
      }
      if (seg_len < 6 + 3u * static_cast<std::size_t>(header.channels)) {
        return bad(what, "JPEG frame header is shorter than its component list");
      }
      seen_sof = true;
    } else if (marker == kDnl) {
      return bad(what, "JPEG takes its height from a DNL marker, which is not supported");
    }
    at += length;
    if (marker != kSos) continue;
    if (!seen_sof) return bad(what, "JPEG scan comes before the frame header");
    seen_sos = true;
    // Entropy-coded data: 0xFF is followed by a stuffed 0x00, a restart
    // marker, more fill, or the next marker (which ends the scan).
    while (true) {
      while (at < n && p[at] != 0xFF) ++at;
      if (at + 1 >= n) return truncated(n);
      const unsigned char next = p[at + 1];
      if (next == 0x00 || isRst(next)) {
        at += 2;
      } else if (next == 0xFF) {
        ++at;
      } else {
        break;  // a marker: back to the segment loop, `at` on its 0xFF
      }
    }
  }
}

}  // namespace

Result<ImageFormat> sniffImageFormat(std::string_view bytes) {
  if (bytes.size() >= kPngSignature.size() &&
      std::memcmp(bytes.data(), kPngSignature.data(), kPngSignature.size()) == 0) {
    return ImageFormat::kPng;
  }
  if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xFF &&
      static_cast<unsigned char>(bytes[1]) == kSoi &&
      static_cast<unsigned char>(bytes[2]) == 0xFF) {
    return ImageFormat::kJpeg;
  }
  return invalidArgumentError("neither a PNG nor a JPEG signature");
}

Result<ImageHeader> inspectImage(std::string_view bytes, std::string_view what) {
  Result<ImageFormat> format = sniffImageFormat(bytes);
  if (!format.isOk()) {
    return bad(what, "data (" + std::to_string(bytes.size()) +
                         " bytes) has neither a PNG nor a JPEG signature");
  }
  return *format == ImageFormat::kPng ? inspectPng(bytes, what) : inspectJpeg(bytes, what);
}

}  // namespace semmap
