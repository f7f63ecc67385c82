#include "semmap/forest/feature_image.h"

#include <algorithm>
#include <exception>
#include <string>

#include <opencv2/imgproc.hpp>

namespace semmap {

Result<FeatureImage> FeatureImage::create(const RgbdFrame& frame) {
  return create(frame.color, frame.depth_m);
}

Result<FeatureImage> FeatureImage::create(const cv::Mat& color_rgb, const cv::Mat& depth_m) {
  FeatureImage img;
  SEMMAP_RETURN_IF_ERROR(img.assign(color_rgb, depth_m));
  return img;
}

Status FeatureImage::assign(const RgbdFrame& frame) {
  return assign(frame.color, frame.depth_m);
}

Status FeatureImage::assign(const cv::Mat& color_rgb, const cv::Mat& depth_m) {
  width_ = 0;
  height_ = 0;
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
  const int w = depth_m.cols;
  const int h = depth_m.rows;
  // resize() keeps the allocation when the size is unchanged, and the Lab
  // conversion writes straight into lab_ (a Mat header over it of the
  // right size and type is not reallocated by cvtColor).
  lab_.resize(static_cast<std::size_t>(pixels) * 3);
  depth_.resize(static_cast<std::size_t>(pixels));
  cv::Mat lab(h, w, CV_8UC3, lab_.data());
  try {
    cv::cvtColor(color_rgb, lab, cv::COLOR_RGB2Lab);
  } catch (const std::exception& e) {
    return invalidArgumentError(std::string("feature image: Lab conversion failed: ") + e.what());
  }
  if (lab.data != lab_.data()) {
    return internalError("feature image: the Lab conversion did not write in place");
  }
  for (int y = 0; y < h; ++y) {
    const float* d_row = depth_m.ptr<float>(y);
    float* out = depth_.data() + static_cast<std::size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      // Anything not strictly positive and finite counts as invalid, so a
      // stray NaN can never enter the sums.
      const float d = d_row[x];
      out[x] = (d > 0.0f && d < 1e30f) ? d : 0.0f;
    }
  }
  const std::size_t stride = static_cast<std::size_t>(w) + 1;
  // Every cell is written below except row 0 and column 0, the zero border.
  integral_.resize(stride * (static_cast<std::size_t>(h) + 1));
  std::fill(integral_.begin(), integral_.begin() + static_cast<std::ptrdiff_t>(stride),
            IntegralCell{});
  for (int y = 0; y < h; ++y) {
    IntegralCell row_sum;
    const IntegralCell* above = integral_.data() + static_cast<std::size_t>(y) * stride;
    IntegralCell* cur = integral_.data() + static_cast<std::size_t>(y + 1) * stride;
    cur[0] = IntegralCell{};
    const std::uint8_t* lab_row = lab_.data() + static_cast<std::size_t>(y) * w * 3;
    const float* d_row = depth_.data() + static_cast<std::size_t>(y) * w;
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
  width_ = w;
  height_ = h;
  return okStatus();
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
