#include "fixtures.h"

#include <fstream>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

namespace semmap::testing {

RgbdFrame makeFrame(int seed, double timestamp_s, int num_classes, bool with_pose) {
  RgbdFrame f = RgbdFrame::allocate(
      PinholeCamera::create(kFixtureWidth, kFixtureHeight, 7.5, 7.25, 3.5, 2.5).value());
  f.name = std::string("f").append(std::to_string(seed));
  f.timestamp_s = timestamp_s;
  for (int r = 0; r < kFixtureHeight; ++r) {
    for (int c = 0; c < kFixtureWidth; ++c) {
      const int i = r * kFixtureWidth + c;
      f.color.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uchar>((30 * c + seed) % 256),
                                              static_cast<uchar>((40 * r + 7 * seed) % 256),
                                              static_cast<uchar>((i * 5 + 100) % 256));
      // On the 1/5000 m grid so the TUM round trip is exact in float.
      f.depth_m.at<float>(r, c) = static_cast<float>((2500 + 211 * ((i + seed) % 48)) / 5000.0);
      f.labels.at<std::uint16_t>(r, c) = static_cast<std::uint16_t>((i + seed) % num_classes);
      f.instances.at<std::uint16_t>(r, c) = static_cast<std::uint16_t>((i / 3 + seed) % 4);
    }
  }
  f.depth_m.at<float>(1, 2) = kInvalidDepth;
  f.labels.at<std::uint16_t>(0, 1) = kIgnoreLabel;
  if (with_pose) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(0.3 + 0.1 * seed, Eigen::Vector3d(1, 2, 3).normalized())
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.1 * seed, -0.25, 1.5 + 0.01 * seed);
    f.T_W_C = T;
  }
  return f;
}

ClassTable makeClasses(int num_classes) {
  std::vector<ClassInfo> classes;
  for (int i = 0; i < num_classes; ++i) {
    classes.push_back(
        {static_cast<ClassId>(i),
         i == 0 ? std::string("background") : std::string("class").append(std::to_string(i)),
         {static_cast<std::uint8_t>(40 * i), 10, 200}});
  }
  return ClassTable::create(classes).value();
}

void writeText(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

void writePng(const std::filesystem::path& path, const cv::Mat& image) {
  std::filesystem::create_directories(path.parent_path());
  ASSERT_TRUE(cv::imwrite(path.string(), image)) << path;
}

cv::Mat u16(int width, int height, int value) {
  return cv::Mat(height, width, CV_16UC1, cv::Scalar(value));
}

}  // namespace semmap::testing
