#include "semmap/forest/forest_labeller.h"

#include <utility>

#include "semmap/core/check.h"
#include "semmap/core/parallel.h"

namespace semmap {

Status LabellerOptions::validate() const {
  if (threads < 0 || threads > 1024) {
    return invalidArgumentError("labeller threads: " + std::to_string(threads) +
                                " outside [0, 1024]");
  }
  return floor.validate();
}

ForestLabeller::ForestLabeller(std::shared_ptr<const RandomForest> forest, LabellerOptions options)
    : forest_(std::move(forest)), options_(options) {
  SEMMAP_CHECK(forest_ != nullptr) << "ForestLabeller needs a forest";
}

Result<ClassProbabilityImage> ForestLabeller::label(const RgbdFrame& frame) const {
  SEMMAP_ASSIGN_OR_RETURN(FeatureImage image,
                          FeatureImage::create(frame, forest_->geometrySpec(options_.floor),
                                               resolveThreadCount(options_.threads)));
  return label(image);
}

ClassProbabilityImage ForestLabeller::label(const FeatureImage& image) const {
  const RandomForest& forest = *forest_;
  const Status geometry = forest.checkGeometry(image);
  SEMMAP_CHECK(geometry.isOk()) << geometry.message();
  const int w = image.width();
  const int h = image.height();
  const int num_classes = forest.numClasses();
  const int num_trees = forest.numTrees();
  const bool normalized = forest.featureParams().depth_normalized;
  ClassProbabilityImage out = ClassProbabilityImage::create(w, h, num_classes);
  out.prior = forest.prior();
  const float inv_trees = 1.0f / static_cast<float>(num_trees);
  parallelFor(
      0, static_cast<std::size_t>(h), resolveThreadCount(options_.threads),
      [&](std::size_t row, int) {
        const int y = static_cast<int>(row);
        auto* labels = out.labels.ptr<std::uint16_t>(y);
        auto* conf = out.confidence.ptr<float>(y);
        for (int x = 0; x < w; ++x) {
          const float d = image.depthAt(x, y);
          if (!(d > 0.0f)) continue;
          const float scale = featureScale(d, normalized);
          float* p = out.probabilities.data() + (static_cast<std::size_t>(y) * w + x) * num_classes;
          for (int t = 0; t < num_trees; ++t) {
            const float* leaf = forest.leafDistribution(t, forest.findLeaf(t, image, x, y, scale));
            for (int c = 0; c < num_classes; ++c) p[c] += leaf[c];
          }
          int best = 0;
          for (int c = 0; c < num_classes; ++c) {
            p[c] *= inv_trees;
            if (p[c] > p[best]) best = c;
          }
          labels[x] = static_cast<std::uint16_t>(best);
          conf[x] = p[best];
        }
      },
      4);
  return out;
}

}  // namespace semmap
