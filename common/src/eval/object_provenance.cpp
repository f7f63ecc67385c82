#include "semmap/eval/object_provenance.h"

#include <algorithm>

namespace semmap {

ObjectProvenance::ObjectProvenance(const MapIndex& index,
                                   const std::vector<std::vector<std::uint32_t>>& object_voxels,
                                   int num_classes)
    : index_(index),
      num_classes_(static_cast<std::size_t>(std::max(0, num_classes))),
      object_of_(index.size(), -1),
      stats_(object_voxels.size()),
      last_frame_(object_voxels.size(), -1) {
  for (ObjectPixelStats& s : stats_) {
    s.truth.assign(num_classes_ + 1, 0);
    s.forest.assign(num_classes_ + 1, 0);
  }
  for (std::size_t k = 0; k < object_voxels.size(); ++k) {
    for (const std::uint32_t v : object_voxels[k]) {
      if (v < object_of_.size()) object_of_[v] = static_cast<std::int32_t>(k);
    }
  }
}

std::size_t ObjectProvenance::slot(std::uint16_t label) const {
  return label < num_classes_ ? static_cast<std::size_t>(label) : num_classes_;
}

void ObjectProvenance::add(const RgbdFrame& frame, const cv::Mat& labels_2d,
                           const Eigen::Isometry3d& T_W_C, std::size_t frame_index) {
  if (stats_.empty()) return;
  for (int v = 0; v < frame.depth_m.rows; ++v) {
    for (int u = 0; u < frame.depth_m.cols; ++u) {
      const float d = frame.depth_m.at<float>(v, u);
      if (!(d > 0.0f)) continue;
      const std::int32_t voxel = index_.findPoint(T_W_C * frame.camera.backProject(u, v, d));
      if (voxel < 0) continue;
      const std::int32_t k = object_of_[static_cast<std::size_t>(voxel)];
      if (k < 0) continue;
      ObjectPixelStats& g = stats_[static_cast<std::size_t>(k)];
      ++g.truth[slot(frame.labels.at<std::uint16_t>(v, u))];
      ++g.forest[slot(labels_2d.at<std::uint16_t>(v, u))];
      ++g.pixels;
      g.range_sum_m += d;
      g.range_min_m = std::min<double>(g.range_min_m, d);
      g.range_max_m = std::max<double>(g.range_max_m, d);
      std::int64_t& last = last_frame_[static_cast<std::size_t>(k)];
      if (last != static_cast<std::int64_t>(frame_index)) {
        last = static_cast<std::int64_t>(frame_index);
        ++g.frames;
      }
    }
  }
}

std::pair<std::size_t, double> nearestTruth(const std::vector<TruthObject>& truths,
                                            const Eigen::Vector3d& centroid_W) {
  double best = std::numeric_limits<double>::infinity();
  std::size_t best_truth = truths.size();
  for (std::size_t t = 0; t < truths.size(); ++t) {
    const double d = (truths[t].centroid_W - centroid_W).norm();
    if (d < best) {
      best = d;
      best_truth = t;
    }
  }
  return {best_truth, best};
}

std::vector<double> nearestOfFirstFound(const std::vector<TruthObject>& truths,
                                        const std::vector<MapObject>& found) {
  std::vector<double> matched(truths.size(), std::numeric_limits<double>::infinity());
  for (std::size_t k = 0; k < std::min(found.size(), truths.size()); ++k) {
    for (std::size_t t = 0; t < truths.size(); ++t) {
      matched[t] = std::min(matched[t], (truths[t].centroid_W - found[k].centroid_W).norm());
    }
  }
  return matched;
}

}  // namespace semmap
