#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "forest_test_util.h"
#include "semmap/forest/feature_image.h"
#include "semmap/forest/features.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

using testing::randomFrame;

// Brute force, written from SPEC §2 without the integral image.
struct Reference {
  cv::Mat lab;    // CV_8UC3
  cv::Mat depth;  // CV_32F
  int w, h;

  explicit Reference(const RgbdFrame& f) : depth(f.depth_m), w(f.width()), h(f.height()) {
    cv::cvtColor(f.color, lab, cv::COLOR_RGB2Lab);
  }
  bool inside(int x, int y) const { return x >= 0 && y >= 0 && x < w && y < h; }
  static int round(double v) { return static_cast<int>(std::floor(v + 0.5)); }

  float probe(const Feature& f, bool first, int qx, int qy, float scale) const {
    const int ox = first ? f.ux : f.vx;
    const int oy = first ? f.uy : f.vy;
    const int px = qx + static_cast<int>(std::floor(static_cast<float>(ox) * scale + 0.5f));
    const int py = qy + static_cast<int>(std::floor(static_cast<float>(oy) * scale + 0.5f));
    const int channel = first ? f.channel_u : f.channel_v;
    switch (f.kind) {
      case FeatureKind::kDepthPoint:
        if (!inside(px, py) || !(depth.at<float>(py, px) > 0.0f)) return kInvalidProbeValue;
        return depth.at<float>(py, px);
      case FeatureKind::kColorPoint:
        if (!inside(px, py)) return kInvalidProbeValue;
        return lab.at<cv::Vec3b>(py, px)[channel];
      default:
        break;
    }
    const int ew = std::max(
        1, static_cast<int>(std::floor(static_cast<float>(first ? f.wu : f.wv) * scale + 0.5f)));
    const int eh = std::max(
        1, static_cast<int>(std::floor(static_cast<float>(first ? f.hu : f.hv) * scale + 0.5f)));
    double sum = 0.0;
    long n = 0;
    long valid = 0;
    for (int y = py - eh / 2; y < py - eh / 2 + eh; ++y) {
      for (int x = px - ew / 2; x < px - ew / 2 + ew; ++x) {
        if (!inside(x, y)) continue;
        ++n;
        if (f.kind == FeatureKind::kDepthRegion) {
          const float d = depth.at<float>(y, x);
          if (d > 0.0f) {
            sum += d;
            ++valid;
          }
        } else {
          sum += lab.at<cv::Vec3b>(y, x)[channel];
        }
      }
    }
    if (n == 0) return kInvalidProbeValue;
    if (f.kind == FeatureKind::kDepthRegion)
      return valid == 0 ? kInvalidProbeValue : static_cast<float>(sum / valid);
    return static_cast<float>(sum / n);
  }
  float value(const Feature& f, int x, int y, float scale) const {
    return probe(f, true, x, y, scale) - probe(f, false, x, y, scale);
  }
};

Feature randomFeature(std::mt19937_64& rng, int max_offset, int max_region) {
  Feature f;
  f.kind = static_cast<FeatureKind>(rng() % 4);
  auto off = [&] {
    return static_cast<std::int16_t>(static_cast<int>(rng() % (2 * max_offset + 1)) - max_offset);
  };
  f.ux = off();
  f.uy = off();
  f.vx = off();
  f.vy = off();
  f.channel_u = static_cast<std::uint8_t>(rng() % 3);
  f.channel_v = static_cast<std::uint8_t>(rng() % 3);
  auto ext = [&] { return static_cast<std::uint16_t>(1 + rng() % max_region); };
  f.wu = ext();
  f.hu = ext();
  f.wv = ext();
  f.hv = ext();
  return f;
}

TEST(FeatureImageTest, IntegralSumsMatchDirectSums) {
  const RgbdFrame frame = randomFrame(37, 23, 3, 5);
  auto img = FeatureImage::create(frame);
  ASSERT_OK(img.status());
  const Reference ref(frame);
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < 400; ++trial) {
    int x0 = static_cast<int>(rng() % 38), x1 = static_cast<int>(rng() % 38);
    int y0 = static_cast<int>(rng() % 24), y1 = static_cast<int>(rng() % 24);
    if (x0 > x1) std::swap(x0, x1);
    if (y0 > y1) std::swap(y0, y1);
    const BoxSums s = img->boxSums(x0, y0, x1, y1);
    double depth = 0.0;
    std::uint32_t count = 0, lab[3] = {0, 0, 0};
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) {
        const float d = frame.depth_m.at<float>(y, x);
        if (d > 0.0f) {
          depth += d;
          ++count;
        }
        for (int c = 0; c < 3; ++c) lab[c] += ref.lab.at<cv::Vec3b>(y, x)[c];
      }
    }
    EXPECT_EQ(s.count, count);
    EXPECT_NEAR(s.depth_m, depth, 1e-9);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(s.lab[c], lab[c]);
  }
}

TEST(FeatureImageTest, RejectsBadInput) {
  RgbdFrame frame = randomFrame(8, 6, 2, 1);
  EXPECT_STATUS_CODE(FeatureImage::create(cv::Mat(), frame.depth_m).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(FeatureImage::create(frame.color, cv::Mat(5, 8, CV_32FC1)).status(),
                     StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(FeatureImage::create(frame.color, cv::Mat(6, 8, CV_16UC1)).status(),
                     StatusCode::kInvalidArgument);
}

TEST(FeatureImageTest, NonFiniteDepthIsInvalid) {
  RgbdFrame frame = randomFrame(4, 4, 2, 1);
  frame.depth_m.at<float>(1, 1) = std::nanf("");
  frame.depth_m.at<float>(2, 2) = -1.0f;
  auto img = FeatureImage::create(frame);
  ASSERT_OK(img.status());
  EXPECT_EQ(img->depthAt(1, 1), 0.0f);
  EXPECT_EQ(img->depthAt(2, 2), 0.0f);
  EXPECT_TRUE(std::isfinite(img->boxSums(0, 0, 4, 4).depth_m));
}

// Every kind, normalised and not, including probes that fall outside the
// image and regions without valid depth (the image border is within the
// offset range on every side).
TEST(FeaturesTest, MatchBruteForceOnRandomImages) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const RgbdFrame frame = randomFrame(40, 30, 3, seed);
    auto img = FeatureImage::create(frame);
    ASSERT_OK(img.status());
    const Reference ref(frame);
    std::mt19937_64 rng(seed * 77);
    int invalid_reads = 0;
    for (int trial = 0; trial < 3000; ++trial) {
      const Feature f = randomFeature(rng, 30, 12);
      const int x = static_cast<int>(rng() % 40);
      const int y = static_cast<int>(rng() % 30);
      const float d = frame.depth_m.at<float>(y, x);
      if (!(d > 0.0f)) continue;
      for (bool normalized : {true, false}) {
        const float scale = featureScale(d, normalized);
        const float expected = ref.value(f, x, y, scale);
        const float got = evaluateFeature(*img, f, x, y, scale);
        if (std::abs(expected) >= kInvalidProbeValue / 2) ++invalid_reads;
        ASSERT_NEAR(got, expected, 1e-4f * std::max(1.0f, std::abs(expected)))
            << "kind " << toString(f.kind) << " at (" << x << "," << y << ") normalized "
            << normalized;
      }
    }
    EXPECT_GT(invalid_reads, 100) << "the test must exercise out-of-image and invalid probes";
  }
}

TEST(FeaturesTest, InvalidProbeRules) {
  RgbdFrame frame = randomFrame(10, 10, 2, 3);
  frame.depth_m.setTo(1.0f);
  frame.depth_m.at<float>(5, 7) = 0.0f;  // invalid pixel at (7, 5)
  auto img = FeatureImage::create(frame);
  ASSERT_OK(img.status());
  Feature f;
  f.kind = FeatureKind::kDepthPoint;
  f.ux = 2;  // (7, 5) from (5, 5)
  EXPECT_FLOAT_EQ(evaluateFeature(*img, f, 5, 5, 1.0f), kInvalidProbeValue - 1.0f);
  f.ux = 100;  // outside
  f.vx = 100;
  EXPECT_FLOAT_EQ(evaluateFeature(*img, f, 5, 5, 1.0f), 0.0f);
  f.kind = FeatureKind::kDepthRegion;
  f.ux = 2;
  f.vx = 0;
  f.wu = f.hu = 1;  // only the invalid pixel
  EXPECT_FLOAT_EQ(evaluateFeature(*img, f, 5, 5, 1.0f), kInvalidProbeValue - 1.0f);
  f.wu = f.hu = 3;  // 8 valid pixels of depth 1 around it
  EXPECT_FLOAT_EQ(evaluateFeature(*img, f, 5, 5, 1.0f), 0.0f);
  // Normalisation: offset 4 px·m at depth 2 m probes 2 px away.
  frame.depth_m.setTo(2.0f);
  frame.depth_m.at<float>(5, 7) = 0.0f;
  auto img2 = FeatureImage::create(frame);
  ASSERT_OK(img2.status());
  f.kind = FeatureKind::kDepthPoint;
  f.ux = 4;
  f.vx = 0;
  EXPECT_FLOAT_EQ(evaluateFeature(*img2, f, 5, 5, featureScale(2.0f, true)),
                  kInvalidProbeValue - 2.0f);
  EXPECT_FLOAT_EQ(evaluateFeature(*img2, f, 5, 5, featureScale(2.0f, false)),
                  0.0f);  // (9, 5) valid
}

TEST(FeatureParamsTest, Validate) {
  FeatureParams p;
  EXPECT_OK(p.validate());
  p.max_region = 0;
  EXPECT_STATUS_CODE(p.validate(), StatusCode::kInvalidArgument);
  p = FeatureParams{};
  p.max_offset = -1;
  EXPECT_STATUS_CODE(p.validate(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(parseFeatureFamilies("color").isOk());
  EXPECT_FALSE(parseFeatureFamilies("sound").isOk());
}

}  // namespace
}  // namespace semmap
