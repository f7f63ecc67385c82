#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/core/class_table.h"
#include "semmap/core/status.h"

namespace semmap {

/// The labelling of one frame: per-pixel class distributions with their
/// argmax and its probability. The one type from labeller to map to wire:
/// the labellers (ForestLabeller, FastLabeller) produce it, the map fuses
/// it, proto/convert encodes it, and a client decodes into it. Any other
/// producer (a network, ground truth turned soft) fills it the same way.
///
/// "No prediction" has one encoding: `labels(y, x) == kIgnoreLabel` (SPEC
/// §2: pixels without valid depth are not classified). Such a pixel's
/// probabilities and confidence are 0. create() makes an image with no
/// prediction anywhere; setPrediction() marks a pixel after its values are
/// written.
///
///   probabilities  width·height·C floats, row-major, pixel-major: pixel
///                  (x, y) class c is at (y·width + x)·C + c. On predicted
///                  pixels finite and non-negative with a positive sum; they
///                  need not be normalised (the map normalises). Empty in a
///                  labelling decoded from an argmax-only message.
///   labels         CV_16UC1 argmax class (lowest class on ties).
///   confidence     CV_32FC1 probability of the argmax class.
///   prior          the class prior π the distributions carry (the forest's
///                  p(c|D), SPEC §3); empty means uniform. The map's default
///                  update rule divides it out once per observation (SPEC §5).
///
/// Plain value type, header-only so producers need not link the map. A
/// 640x480x8 labelling is 10 MB: move it, do not copy it.
struct ClassProbabilityImage {
  int width = 0;
  int height = 0;
  int num_classes = 0;
  std::vector<float> probabilities;
  cv::Mat labels;
  cv::Mat confidence;
  std::vector<float> prior;

  /// An image of the given size without any prediction, probabilities zero.
  static ClassProbabilityImage create(int width, int height, int num_classes) {
    ClassProbabilityImage image;
    image.width = width;
    image.height = height;
    image.num_classes = num_classes;
    if (width > 0 && height > 0 && num_classes > 0) {
      const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
      image.probabilities.assign(pixels * static_cast<std::size_t>(num_classes), 0.0f);
      image.labels = cv::Mat(height, width, CV_16UC1, cv::Scalar(kIgnoreLabel));
      image.confidence = cv::Mat(height, width, CV_32FC1, cv::Scalar(0.0f));
    }
    return image;
  }

  std::size_t pixelIndex(int x, int y) const {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
           static_cast<std::size_t>(x);
  }
  float* pixel(int x, int y) {
    return probabilities.data() + pixelIndex(x, y) * static_cast<std::size_t>(num_classes);
  }
  const float* pixel(int x, int y) const {
    return probabilities.data() + pixelIndex(x, y) * static_cast<std::size_t>(num_classes);
  }
  bool hasPrediction(int x, int y) const { return labels.at<std::uint16_t>(y, x) != kIgnoreLabel; }

  /// Marks (x, y) as predicted with the values now in pixel(x, y): the
  /// argmax (lowest class on ties) and its probability, as the labellers
  /// compute them.
  void setPrediction(int x, int y) {
    const float* p = pixel(x, y);
    int best = 0;
    for (int c = 1; c < num_classes; ++c) {
      if (p[c] > p[best]) best = c;
    }
    labels.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(best);
    confidence.at<float>(y, x) = p[best];
  }
  /// Marks (x, y) as without prediction and zeroes its values.
  void clearPrediction(int x, int y) {
    float* p = pixel(x, y);
    for (int c = 0; c < num_classes; ++c) p[c] = 0.0f;
    labels.at<std::uint16_t>(y, x) = kIgnoreLabel;
    confidence.at<float>(y, x) = 0.0f;
  }

  /// Checks sizes, image types and the prior (cheap; per-pixel values are
  /// checked by the consumer while it reads them). kInvalidArgument naming
  /// the field.
  Status validate() const {
    if (width <= 0 || height <= 0 || width > 8192 || height > 8192) {
      return invalidArgumentError("class probability image size " + std::to_string(width) + "x" +
                                  std::to_string(height) + " is not in 1..8192");
    }
    if (num_classes <= 0 || num_classes > 256) {
      return invalidArgumentError("class probability image num_classes " +
                                  std::to_string(num_classes) + " is not in 1..256");
    }
    const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    if (probabilities.size() != pixels * static_cast<std::size_t>(num_classes)) {
      return invalidArgumentError("class probability image holds " +
                                  std::to_string(probabilities.size()) + " values, expected " +
                                  std::to_string(pixels * static_cast<std::size_t>(num_classes)));
    }
    if (labels.type() != CV_16UC1 || labels.cols != width || labels.rows != height) {
      return invalidArgumentError("class probability image labels must be CV_16UC1 " +
                                  std::to_string(width) + "x" + std::to_string(height));
    }
    if (confidence.type() != CV_32FC1 || confidence.cols != width || confidence.rows != height) {
      return invalidArgumentError("class probability image confidence must be CV_32FC1 " +
                                  std::to_string(width) + "x" + std::to_string(height));
    }
    if (!prior.empty()) {
      if (prior.size() != static_cast<std::size_t>(num_classes)) {
        return invalidArgumentError("class probability image prior has " +
                                    std::to_string(prior.size()) + " entries for " +
                                    std::to_string(num_classes) + " classes");
      }
      for (std::size_t c = 0; c < prior.size(); ++c) {
        if (!std::isfinite(prior[c]) || prior[c] <= 0.0f) {
          return invalidArgumentError("class probability image prior[" + std::to_string(c) +
                                      "] = " + std::to_string(prior[c]) +
                                      " is not a positive finite value");
        }
      }
    }
    return okStatus();
  }
};

}  // namespace semmap
