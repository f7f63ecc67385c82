#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/camera/class_probability_image.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"
#include "semmap/forest/feature_image.h"
#include "semmap/forest/random_forest.h"

namespace semmap {

struct LabellerOptions {
  int threads = 0;  ///< 0 = all cores
  /// The floor for a forest with height features (unset: estimated per
  /// frame, see FloorOptions).
  FloorOptions floor;
  Status validate() const;
};

/// The reference labeller (SPEC §4): per valid-depth pixel the mean over
/// trees of the leaf distributions (summed in tree order in float, then
/// multiplied by 1.0f/T), argmax (lowest class on ties) and its confidence;
/// the output carries the forest's prior. Simple and exact: the oracle for
/// faster labellers. Thread safe; the result does not depend on the thread
/// count.
class ForestLabeller {
 public:
  ForestLabeller(std::shared_ptr<const RandomForest> forest, LabellerOptions options = {});

  const RandomForest& forest() const { return *forest_; }

  /// kInvalidArgument when the frame lacks colour or depth, or the forest
  /// has world-frame features (world normal, height) and the frame no pose.
  /// The geometry planes are computed only when the forest reads them.
  Result<ClassProbabilityImage> label(const RgbdFrame& frame) const;
  /// `image` must hold the forest's geometry planes (checked: a programmer
  /// error otherwise; see RandomForest::geometrySpec()).
  ClassProbabilityImage label(const FeatureImage& image) const;

 private:
  std::shared_ptr<const RandomForest> forest_;
  LabellerOptions options_;
};

}  // namespace semmap
