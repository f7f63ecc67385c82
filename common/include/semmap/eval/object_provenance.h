#pragma once

// Where a map object's evidence came from (semmap eval3d --where): for the
// objects a query returned, which labelled pixels landed in their voxels
// (the truth projected with the poses the map was fused with), what the 2D
// forest said there, how many frames saw them and from what range. And the
// check that the first objects a query ranks are the true ones.
//
// Units: metres, world frame W. Not thread safe; one instance per thread.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/eval/object_eval.h"
#include "semmap/map/map_index.h"
#include "semmap/map/map_query.h"

namespace semmap {

/// The pixels of one object, summed over frames.
struct ObjectPixelStats {
  /// Per class the truth labels of the pixels, then one slot for unlabelled
  /// (kIgnoreLabel or any value ≥ the class count).
  std::vector<std::uint64_t> truth;
  std::vector<std::uint64_t> forest;  ///< the 2D labels, same layout
  std::uint64_t pixels = 0;
  std::size_t frames = 0;  ///< frames with at least one pixel in the object
  double range_sum_m = 0.0;
  double range_min_m = std::numeric_limits<double>::infinity();
  double range_max_m = 0.0;

  double meanRangeM() const { return pixels > 0 ? range_sum_m / static_cast<double>(pixels) : 0.0; }
  double minRangeM() const { return pixels > 0 ? range_min_m : 0.0; }
};

/// Accumulates ObjectPixelStats for chosen objects of one map.
/// Holds a reference to `index`, which must outlive it.
class ObjectProvenance {
 public:
  /// `object_voxels[k]` are the indices into `index` of object k's voxels
  /// (ScoredObjects::voxels); a voxel claimed by two objects counts for the
  /// later one.
  ObjectProvenance(const MapIndex& index,
                   const std::vector<std::vector<std::uint32_t>>& object_voxels, int num_classes);

  /// Adds one frame: every pixel with depth > 0 back-projected with T_W_C
  /// (the pose the map was fused with); `labels_2d` is the forest's CV_16UC1
  /// label image of the frame. Frames must come with distinct, increasing
  /// `frame_index`.
  void add(const RgbdFrame& frame, const cv::Mat& labels_2d, const Eigen::Isometry3d& T_W_C,
           std::size_t frame_index);

  std::size_t size() const { return stats_.size(); }
  const ObjectPixelStats& stats(std::size_t k) const { return stats_[k]; }

 private:
  std::size_t slot(std::uint16_t label) const;

  const MapIndex& index_;
  std::size_t num_classes_;
  std::vector<std::int32_t> object_of_;  ///< per voxel of the index: object or -1
  std::vector<ObjectPixelStats> stats_;
  std::vector<std::int64_t> last_frame_;  ///< per object, the last frame counted
};

/// The true object nearest `centroid_W`: its index into `truths` and the
/// distance; {truths.size(), +inf} when there is none.
std::pair<std::size_t, double> nearestTruth(const std::vector<TruthObject>& truths,
                                            const Eigen::Vector3d& centroid_W);

/// For each true object, the distance to the nearest of the first
/// truths.size() found objects (+inf when none was found): the first N
/// answers of a query should be the N true objects.
std::vector<double> nearestOfFirstFound(const std::vector<TruthObject>& truths,
                                        const std::vector<MapObject>& found);

}  // namespace semmap
