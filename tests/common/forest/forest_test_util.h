#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <opencv2/core.hpp>

#include "common/forest/random_forest_gen.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/forest/forest_trainer.h"

namespace semmap::testing {

/// A random frame: noise colour, depth in [0.5, 4] m with ~15 % invalid
/// pixels, labels 0..num_classes-1 with ~5 % ignore.
inline RgbdFrame randomFrame(int w, int h, int num_classes, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  RgbdFrame f;
  f.name = "random-" + std::to_string(seed);
  f.color = cv::Mat(h, w, CV_8UC3);
  f.depth_m = cv::Mat(h, w, CV_32FC1);
  f.labels = cv::Mat(h, w, CV_16UC1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      auto& c = f.color.at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) c[k] = static_cast<std::uint8_t>(rng() % 256);
      f.depth_m.at<float>(y, x) =
          (rng() % 100) < 15 ? 0.0f : 0.5f + 3.5f * static_cast<float>(rng() % 10000) / 10000.0f;
      f.labels.at<std::uint16_t>(y, x) =
          (rng() % 100) < 5
              ? kIgnoreLabel
              : static_cast<std::uint16_t>(rng() % static_cast<std::uint64_t>(num_classes));
    }
  }
  auto cam = PinholeCamera::create(w, h, 525.0 * w / 640.0, 525.0 * w / 640.0, (w - 1) / 2.0,
                                   (h - 1) / 2.0);
  if (cam.isOk()) f.camera = *cam;
  return f;
}

/// A learnable toy scene: background at 2 m with grey colour, class 1 a red
/// block closer to the camera, class 2 a blue block further away; light
/// noise so features matter.
inline RgbdFrame toyFrame(int w, int h, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  RgbdFrame f = randomFrame(w, h, 3, seed);
  const int bx = static_cast<int>(rng() % static_cast<std::uint64_t>(w / 2));
  const int by = static_cast<int>(rng() % static_cast<std::uint64_t>(h / 2));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      int cls = 0;
      if (x >= bx && x < bx + w / 3 && y >= by && y < by + h / 3) cls = 1;
      if (x >= w - w / 4 && y >= h / 2) cls = 2;
      const int noise = static_cast<int>(rng() % 20);
      auto& c = f.color.at<cv::Vec3b>(y, x);
      c = cls == 0   ? cv::Vec3b(100 + noise, 100 + noise, 100 + noise)
          : cls == 1 ? cv::Vec3b(200 + noise, 30, 30)
                     : cv::Vec3b(30, 30, 200 + noise);
      const float d = cls == 0 ? 2.0f : cls == 1 ? 1.2f : 2.5f;
      f.depth_m.at<float>(y, x) = (rng() % 100) < 3 ? 0.0f : d + 0.01f * static_cast<float>(noise);
      f.labels.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(cls);
    }
  }
  return f;
}

inline ClassTable toyClasses(int n) {
  return numberedClasses(n, 40, 128);
}

/// Training options of the forests tests and fixtures train: `trees` trees
/// of depth ≤ `max_depth` from `pixels` pixels per image, `candidates` per
/// family and node, nodes of ≥ 20 pixels, no progress display; the rest the
/// defaults.
inline TrainOptions quickTrainOptions(int trees, int pixels, int candidates, int max_depth) {
  TrainOptions o;
  o.trees.num_trees = trees;
  o.trees.pixels_per_image = pixels;
  o.trees.candidates_per_family = candidates;
  o.trees.min_support = 20;
  o.trees.max_depth = max_depth;
  o.show_progress = false;
  return o;
}

/// Small, fast training options for tests.
inline TrainOptions smallTrainOptions() {
  TrainOptions o = quickTrainOptions(2, 300, 60, 8);
  o.trees.thresholds_per_feature = 6;
  o.features.max_offset = 20;
  o.features.max_region = 8;
  return o;
}

}  // namespace semmap::testing
