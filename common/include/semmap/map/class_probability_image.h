#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "semmap/core/status.h"

namespace semmap {

/// Per-pixel class distributions for one frame: the map's input from any
/// labeller (the forest, a network, ground truth turned soft).
///
/// Layout: `probabilities` is row-major with the `num_classes` values of a
/// pixel contiguous, i.e. pixel (x, y) class c is at
/// `((y * width + x) * num_classes + c)`. `valid[y * width + x] != 0` marks
/// pixels that carry a distribution; the others are skipped (SPEC §2: pixels
/// without valid depth are not classified). Values need not be normalised
/// (the map normalises), but must be finite and non-negative with a positive
/// sum on valid pixels.
///
/// `prior` is the class prior π the distributions carry (the forest's
/// p(c|D), SPEC §3); empty means uniform. The map's default update rule
/// divides it out once per observation (SPEC §5).
///
/// Plain value type, header-only so producers need not link the map.
struct ClassProbabilityImage {
  int width = 0;
  int height = 0;
  int num_classes = 0;
  std::vector<float> probabilities;
  std::vector<std::uint8_t> valid;
  std::vector<float> prior;

  /// An all-invalid image of the given size, probabilities zero.
  static ClassProbabilityImage create(int width, int height, int num_classes) {
    ClassProbabilityImage image;
    image.width = width;
    image.height = height;
    image.num_classes = num_classes;
    if (width > 0 && height > 0 && num_classes > 0) {
      const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
      image.probabilities.assign(pixels * static_cast<std::size_t>(num_classes), 0.0f);
      image.valid.assign(pixels, 0);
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
  bool isValid(int x, int y) const { return valid[pixelIndex(x, y)] != 0; }
  void setValid(int x, int y, bool v) { valid[pixelIndex(x, y)] = v ? 1 : 0; }

  /// Checks sizes and the prior (cheap; per-pixel values are checked by the
  /// consumer while it reads them). kInvalidArgument naming the field.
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
    if (valid.size() != pixels) {
      return invalidArgumentError("class probability image validity mask holds " +
                                  std::to_string(valid.size()) + " entries, expected " +
                                  std::to_string(pixels));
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
