#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"
#include "semmap/forest/feature_image.h"
#include "semmap/forest/random_forest.h"

namespace semmap {

/// The output of soft labelling one frame (SPEC §4).
///   probabilities  width·height·C floats, row-major, pixel-major (the C
///                  class probabilities of pixel (x, y) start at
///                  (y·width + x)·C). All zero where there is no prediction.
///   labels         CV_16UC1 argmax class, kIgnoreLabel = no prediction
///                  (invalid depth).
///   confidence     CV_32FC1 probability of the argmax class, 0 = none.
struct SoftLabelling {
  int width = 0;
  int height = 0;
  int num_classes = 0;
  std::vector<float> probabilities;
  cv::Mat labels;
  cv::Mat confidence;

  bool hasPrediction(int x, int y) const { return labels.at<std::uint16_t>(y, x) != kIgnoreLabel; }
  const float* distribution(int x, int y) const {
    return probabilities.data() + (static_cast<std::size_t>(y) * width + x) * num_classes;
  }
};

struct LabellerOptions {
  static constexpr int kDefaultThreads = 0;
  int threads = kDefaultThreads;  ///< 0 = all cores
  Status validate() const;
};

/// The reference labeller: per valid-depth pixel the mean over trees of the
/// leaf distributions (summed in tree order in float, then multiplied by
/// 1.0f/T),
/// argmax (lowest class on ties) and its confidence. Simple and exact: the
/// oracle for faster labellers. Thread safe; the result does not depend on
/// the thread count.
class ForestLabeller {
 public:
  ForestLabeller(std::shared_ptr<const RandomForest> forest, LabellerOptions options = {});

  const RandomForest& forest() const { return *forest_; }

  /// kInvalidArgument when the frame lacks colour or depth.
  Result<SoftLabelling> label(const RgbdFrame& frame) const;
  SoftLabelling label(const FeatureImage& image) const;

 private:
  std::shared_ptr<const RandomForest> forest_;
  LabellerOptions options_;
};

}  // namespace semmap
