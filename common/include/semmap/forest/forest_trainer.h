#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/forest/random_forest.h"

namespace semmap {

/// Everything a training run needs besides the images (SPEC §3).
struct TrainOptions {
  FeatureParams features;
  TreeTrainingParams trees;
  int threads = 0;  ///< 0 = all cores; the result does not depend on it
  /// Progress on stderr (samples in leaves, rate, ETA, tree, nodes, depth;
  /// semmap/core/progress.h): redrawn in place on a terminal, a whole line
  /// every 10 s or 10 % otherwise.
  bool show_progress = true;
  /// The training set's floor, for the height family (unset: estimated on
  /// each frame from its dominant plane, see FloorOptions).
  FloorOptions floor;

  Status validate() const;
};

/// The training images: `load(i)` for i < num_images returns a frame with
/// colour, depth and labels (ClassIds < classes.size() or kIgnoreLabel). It
/// is called from several threads at once and at most once per image.
struct TrainingData {
  std::size_t num_images = 0;
  std::function<Result<RgbdFrame>(std::size_t index)> load;
  ClassTable classes;
};

/// Training data from frames already in memory (tests, small sets).
TrainingData trainingDataFromFrames(std::vector<RgbdFrame> frames, ClassTable classes);
/// Training data from opened datasets, in order. All sources must carry the
/// same class table (kInvalidArgument naming the one that differs).
/// The sources must outlive the returned TrainingData.
Result<TrainingData> trainingDataFromSources(const std::vector<const FrameSource*>& sources);

/// Trains a forest (SPEC §3): the images are shuffled with the seed and
/// split into `num_trees` disjoint subsets, one per tree; each image
/// contributes up to `pixels_per_image` pixels with valid depth and a label
/// (even: the same number per class present, each class without
/// replacement; uneven: uniformly without replacement). Trees grow depth
/// first; each node draws `candidates_per_family` (feature, threshold)
/// pairs per enabled family and keeps the best by information gain; a node
/// becomes a leaf at max_depth, below min_support pixels, or when no
/// candidate has positive gain. Leaves get p(c|l) ∝ p(c|l,Q)·π(c)/p(c|Q)
/// with π from `prior` (p(c|D) counts every pixel with valid depth and a
/// label in the training set).
///
/// Deterministic for a seed, whatever the thread count. Uses `threads`
/// threads for image loading and candidate evaluation. Memory: one tree's
/// images at a time (about 10 MB per 640×480 image).
/// Errors: invalid options, fewer images than trees, frames without labels
/// or with out-of-table labels, no usable pixel at all.
Result<RandomForest> trainForest(const TrainingData& data, const TrainOptions& options);

/// Building blocks, public so tests can check them against hand computations.
namespace internal {
/// Shannon entropy in bits of the (weighted) class counts `counts[c]·weights[c]`
/// (weights empty = all 1). 0 for an empty histogram.
double entropyBits(const std::vector<double>& counts, const std::vector<double>& weights);
/// Information gain (thesis eq. 4.14) of splitting `parent` into `left` and
/// parent − left, with the same weighting.
double informationGain(const std::vector<double>& parent, const std::vector<double>& left,
                       const std::vector<double>& weights);
/// p(c|l) ∝ hist[c]/Σhist · prior[c] / sample_freq[c], normalised; classes
/// with sample_freq 0 get 0. Falls back to the plain histogram when every
/// corrected entry is 0.
std::vector<float> correctedLeafDistribution(const std::vector<double>& hist,
                                             const std::vector<double>& sample_freq,
                                             const std::vector<double>& prior);
}  // namespace internal

}  // namespace semmap
