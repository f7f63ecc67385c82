#include "semmap/forest/feature_image.h"

#include <exception>
#include <string>

#include <opencv2/imgproc.hpp>

namespace semmap {

Result<FeatureImage> FeatureImage::create(const RgbdFrame& frame) {
  return create(frame.color, frame.depth_m);
}

Result<FeatureImage> FeatureImage::create(const cv::Mat& color_rgb, const cv::Mat& depth_m) {
  if (color_rgb.empty() || color_rgb.type() != CV_8UC3) {
    return invalidArgumentError("feature image: colour must be a non-empty CV_8UC3 RGB image");
  }
  if (depth_m.empty() || depth_m.type() != CV_32FC1) {
    return invalidArgumentError(
        "feature image: depth must be a non-empty CV_32FC1 image in metres");
  }
  if (color_rgb.size() != depth_m.size()) {
    return invalidArgumentError("feature image: colour is " + std::to_string(color_rgb.cols) + "x" +
                                std::to_string(color_rgb.rows) + " but depth is " +
                                std::to_string(depth_m.cols) + "x" + std::to_string(depth_m.rows));
  }
  const std::int64_t pixels = static_cast<std::int64_t>(depth_m.cols) * depth_m.rows;
  if (pixels > kMaxFeatureImagePixels) {
    return invalidArgumentError("feature image: " + std::to_string(pixels) +
                                " pixels exceed the limit of " +
                                std::to_string(kMaxFeatureImagePixels));
  }
  FeatureImage img;
  img.width_ = depth_m.cols;
  img.height_ = depth_m.rows;
  const int w = img.width_;
  const int h = img.height_;
  cv::Mat lab;
  try {
    cv::cvtColor(color_rgb, lab, cv::COLOR_RGB2Lab);
  } catch (const std::exception& e) {
    return invalidArgumentError(std::string("feature image: Lab conversion failed: ") + e.what());
  }
  img.lab_.resize(static_cast<std::size_t>(pixels) * 3);
  img.depth_.resize(static_cast<std::size_t>(pixels));
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* lab_row = lab.ptr<std::uint8_t>(y);
    std::copy(lab_row, lab_row + static_cast<std::size_t>(w) * 3,
              img.lab_.data() + static_cast<std::size_t>(y) * w * 3);
    const float* d_row = depth_m.ptr<float>(y);
    float* out = img.depth_.data() + static_cast<std::size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      // Anything not strictly positive and finite counts as invalid, so a
      // stray NaN can never enter the sums.
      const float d = d_row[x];
      out[x] = (d > 0.0f && d < 1e30f) ? d : 0.0f;
    }
  }
  const std::size_t stride = static_cast<std::size_t>(w) + 1;
  img.integral_.assign(stride * (static_cast<std::size_t>(h) + 1), IntegralCell{});
  for (int y = 0; y < h; ++y) {
    IntegralCell row_sum;
    const IntegralCell* above = img.integral_.data() + static_cast<std::size_t>(y) * stride;
    IntegralCell* cur = img.integral_.data() + static_cast<std::size_t>(y + 1) * stride;
    const std::uint8_t* lab_row = img.lab_.data() + static_cast<std::size_t>(y) * w * 3;
    const float* d_row = img.depth_.data() + static_cast<std::size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      const float d = d_row[x];
      row_sum.depth_m += static_cast<double>(d);
      row_sum.count += d > 0.0f ? 1u : 0u;
      row_sum.l += lab_row[3 * x];
      row_sum.a += lab_row[3 * x + 1];
      row_sum.b += lab_row[3 * x + 2];
      IntegralCell& c = cur[x + 1];
      const IntegralCell& up = above[x + 1];
      c.depth_m = up.depth_m + row_sum.depth_m;
      c.count = up.count + row_sum.count;
      c.l = up.l + row_sum.l;
      c.a = up.a + row_sum.a;
      c.b = up.b + row_sum.b;
    }
  }
  return img;
}

BoxSums FeatureImage::boxSums(int x0, int y0, int x1, int y1) const {
  const IntegralCell& p11 = cell(x1, y1);
  const IntegralCell& p01 = cell(x0, y1);
  const IntegralCell& p10 = cell(x1, y0);
  const IntegralCell& p00 = cell(x0, y0);
  BoxSums s;
  s.depth_m = (p11.depth_m - p01.depth_m) - (p10.depth_m - p00.depth_m);
  // Unsigned wrap-around cancels: the true box sum fits in 32 bits.
  s.count = p11.count - p01.count - p10.count + p00.count;
  s.lab[0] = p11.l - p01.l - p10.l + p00.l;
  s.lab[1] = p11.a - p01.a - p10.a + p00.a;
  s.lab[2] = p11.b - p01.b - p10.b + p00.b;
  return s;
}

}  // namespace semmap
