#include <cstdint>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "semmap/camera/image_decode.h"
#include "semmap/camera/image_header.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

using ::testing::HasSubstr;

// A textured image, so JPEG entropy data is long enough to cut.
cv::Mat testImage(int width, int height) {
  cv::Mat bgr(height, width, CV_8UC3);
  cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(bgr, bgr, cv::Size(3, 3), 0);
  return bgr;
}

std::string encode(const std::string& ext, const cv::Mat& image, std::vector<int> params = {}) {
  std::vector<uchar> buf;
  EXPECT_TRUE(cv::imencode(ext, image, buf, params));
  return {buf.begin(), buf.end()};
}

// Offset of the frame header's height field (SOFn + 2 length + 1 precision).
std::size_t sofSizeOffset(const std::string& jpeg) {
  for (std::size_t i = 2; i + 1 < jpeg.size();) {
    const auto m = static_cast<unsigned char>(jpeg[i + 1]);
    if (m == 0xC0 || m == 0xC1 || m == 0xC2) return i + 5;
    const std::size_t len =
        (static_cast<unsigned char>(jpeg[i + 2]) << 8) | static_cast<unsigned char>(jpeg[i + 3]);
    i += 2 + len;
  }
  ADD_FAILURE() << "no SOF marker";
  return 0;
}

// What a hostile client sends: a small, valid JPEG whose header claims
// width x height.
std::string patchJpegSize(std::string jpeg, std::uint16_t width, std::uint16_t height) {
  const std::size_t at = sofSizeOffset(jpeg);
  jpeg[at] = static_cast<char>(height >> 8);
  jpeg[at + 1] = static_cast<char>(height & 0xFF);
  jpeg[at + 2] = static_cast<char>(width >> 8);
  jpeg[at + 3] = static_cast<char>(width & 0xFF);
  return jpeg;
}

ImageExpectation expect(ImageFormat format, std::uint32_t w, std::uint32_t h) {
  ImageExpectation e;
  e.format = format;
  e.width_px = w;
  e.height_px = h;
  return e;
}

// The header names the format, size, channels and bit depth given.
void expectHeader(const Result<ImageHeader>& h, ImageFormat format, std::uint32_t width_px,
                  std::uint32_t height_px, int channels, int bit_depth) {
  ASSERT_OK(h.status());
  EXPECT_EQ(h->format, format);
  EXPECT_EQ(h->width_px, width_px);
  EXPECT_EQ(h->height_px, height_px);
  EXPECT_EQ(h->channels, channels);
  EXPECT_EQ(h->bit_depth, bit_depth);
}

// `bgr` converted by cv::cvtColor `code` and encoded as `ext` has a header
// of `channels` channels.
void expectConvertedChannels(const std::string& ext, const cv::Mat& bgr, int code, int channels) {
  cv::Mat converted;
  cv::cvtColor(bgr, converted, code);
  auto h = inspectImage(encode(ext, converted));
  ASSERT_OK(h.status());
  EXPECT_EQ(h->channels, channels);
}

TEST(ImageHeaderTest, ReadsPngHeaders) {
  const cv::Mat bgr = testImage(37, 21);
  expectHeader(inspectImage(encode(".png", bgr)), ImageFormat::kPng, 37, 21, 3, 8);

  cv::Mat depth(21, 37, CV_16UC1, cv::Scalar(1234));
  auto d = inspectImage(encode(".png", depth));
  ASSERT_OK(d.status());
  EXPECT_EQ(d->channels, 1);
  EXPECT_EQ(d->bit_depth, 16);

  expectConvertedChannels(".png", bgr, cv::COLOR_BGR2BGRA, 4);
}

TEST(ImageHeaderTest, ReadsJpegHeaders) {
  const cv::Mat bgr = testImage(64, 48);
  for (bool progressive : {false, true}) {
    expectHeader(
        inspectImage(encode(".jpg", bgr, {cv::IMWRITE_JPEG_PROGRESSIVE, progressive ? 1 : 0})),
        ImageFormat::kJpeg, 64, 48, 3, 8);
  }
  expectConvertedChannels(".jpg", bgr, cv::COLOR_BGR2GRAY, 1);
}

TEST(ImageHeaderTest, TruncatedFilesAreRefused) {
  const cv::Mat bgr = testImage(64, 48);
  const std::string jpeg = encode(".jpg", bgr);
  const std::string png = encode(".png", bgr);
  for (double keep : {0.2, 0.6, 0.99}) {
    const auto cut = [&](const std::string& s) {
      return s.substr(0, static_cast<std::size_t>(keep * static_cast<double>(s.size())));
    };
    auto j = inspectImage(cut(jpeg), "frame.color");
    EXPECT_STATUS_CODE(j.status(), StatusCode::kInvalidArgument);
    EXPECT_THAT(j.status().message(), HasSubstr("truncated"));
    EXPECT_STATUS_CODE(inspectImage(cut(png)).status(), StatusCode::kInvalidArgument);
  }
  // The last two bytes are the EOI marker: without them libjpeg would pad
  // and only warn.
  EXPECT_STATUS_CODE(inspectImage(jpeg.substr(0, jpeg.size() - 2)).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(
      decodeImage(jpeg.substr(0, jpeg.size() * 3 / 4), expect(ImageFormat::kJpeg, 64, 48),
                  cv::IMREAD_COLOR, "frame.color")
          .status(),
      StatusCode::kInvalidArgument);
  // Bytes after the end marker are ignored, as decoders do.
  EXPECT_OK(inspectImage(jpeg + std::string(16, '\0')).status());
}

TEST(ImageHeaderTest, GarbageIsRefused) {
  EXPECT_STATUS_CODE(inspectImage("").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(inspectImage("not an image at all").status(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(inspectImage(std::string("\xFF\xD8\xFF", 3)).status(),
                     StatusCode::kInvalidArgument);
  std::string png = encode(".png", testImage(8, 8));
  // IHDR width 0.
  std::string zero = png;
  for (int i = 16; i < 20; ++i) zero[static_cast<std::size_t>(i)] = '\0';
  EXPECT_STATUS_CODE(inspectImage(zero).status(), StatusCode::kInvalidArgument);
  // A chunk length beyond the file.
  std::string longer = png;
  longer[33] = '\x7F';
  EXPECT_STATUS_CODE(inspectImage(longer).status(), StatusCode::kInvalidArgument);
  // Colour type 2 (RGB) with bit depth 4 does not exist.
  std::string depth = png;
  depth[24] = 4;
  EXPECT_STATUS_CODE(inspectImage(depth).status(), StatusCode::kInvalidArgument);
}

TEST(ImageDecodeTest, PatchedHeaderIsRefusedBeforeDecoding) {
  const std::string jpeg = patchJpegSize(encode(".jpg", testImage(64, 48)), 30000, 30000);
  auto header = inspectImage(jpeg);
  ASSERT_OK(header.status());
  EXPECT_EQ(header->width_px, 30000u);
  // Declared 30000x30000 as well: over the per-side limit.
  auto big =
      decodeImage(jpeg, expect(ImageFormat::kJpeg, 30000, 30000), cv::IMREAD_COLOR, "frame.color");
  EXPECT_STATUS_CODE(big.status(), StatusCode::kInvalidArgument);
  EXPECT_THAT(big.status().message(), HasSubstr("over the limit"));
  // Declared as the real 64x48: the header contradicts it.
  auto lie = decodeImage(jpeg, expect(ImageFormat::kJpeg, 64, 48), cv::IMREAD_COLOR, "frame.color");
  EXPECT_STATUS_CODE(lie.status(), StatusCode::kInvalidArgument);
  EXPECT_THAT(lie.status().message(), HasSubstr("header says 30000x30000"));
  // Within the per-side limit but over the pixel budget.
  const std::string wide = patchJpegSize(encode(".jpg", testImage(64, 48)), 8000, 8000);
  EXPECT_STATUS_CODE(
      decodeImage(wide, expect(ImageFormat::kJpeg, 8000, 8000), cv::IMREAD_COLOR, "c").status(),
      StatusCode::kInvalidArgument);
}

TEST(ImageDecodeTest, DecodesWhatTheHeaderPromises) {
  const cv::Mat bgr = testImage(40, 30);
  auto png =
      decodeImage(encode(".png", bgr), expect(ImageFormat::kPng, 40, 30), cv::IMREAD_COLOR, "c");
  ASSERT_OK(png.status());
  EXPECT_EQ(cv::norm(*png, bgr, cv::NORM_INF), 0.0);
  auto jpeg =
      decodeImage(encode(".jpg", bgr), expect(ImageFormat::kJpeg, 40, 30), cv::IMREAD_COLOR, "c");
  ASSERT_OK(jpeg.status());
  EXPECT_EQ(jpeg->size(), bgr.size());
}

TEST(ImageDecodeTest, FormatChannelsAndDepthMustMatch) {
  const cv::Mat bgr = testImage(40, 30);
  // A PNG sent as JPEG.
  auto wrong = decodeImage(encode(".png", bgr), expect(ImageFormat::kJpeg, 40, 30),
                           cv::IMREAD_COLOR, "frame.color");
  EXPECT_STATUS_CODE(wrong.status(), StatusCode::kInvalidArgument);
  EXPECT_THAT(wrong.status().message(), HasSubstr("declared JPEG but the data is a PNG"));
  // 8-bit colour where 16-bit depth is expected.
  ImageExpectation depth = expect(ImageFormat::kPng, 40, 30);
  depth.channels = 1;
  depth.bit_depth = 16;
  EXPECT_STATUS_CODE(
      decodeImage(encode(".png", bgr), depth, cv::IMREAD_ANYDEPTH, "frame.depth").status(),
      StatusCode::kInvalidArgument);
  cv::Mat grey8(30, 40, CV_8UC1, cv::Scalar(7));
  EXPECT_STATUS_CODE(
      decodeImage(encode(".png", grey8), depth, cv::IMREAD_ANYDEPTH, "frame.depth").status(),
      StatusCode::kInvalidArgument);
  cv::Mat grey16(30, 40, CV_16UC1, cv::Scalar(700));
  EXPECT_OK(
      decodeImage(encode(".png", grey16), depth, cv::IMREAD_ANYDEPTH, "frame.depth").status());
}

}  // namespace
}  // namespace semmap
