#pragma once

// Object-level evaluation (issue 22): ground-truth object instances from
// labelled, posed frames, the matching of map objects to them, and the
// per-class precision, recall and reliability curve of object confidences.
//
// Units: metres, world frame W. Not thread safe; one accumulator per thread.

#include <cstddef>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"

namespace semmap {

/// Options of TruthObjectAccumulator.
struct TruthObjectOptions {
  /// Edge of the truth grid, metres. Use the map's voxel size so truth cells
  /// and map voxels share one grid (both are floor(p / cell)). > 0.
  double cell_m = 0.02;
  /// Every stride-th pixel along both image axes is back-projected. ≥ 1.
  int stride = 2;
  /// A cell is kept when its class (instance) was seen in it in at least
  /// this many frames: label noise at object borders rarely repeats across
  /// views. ≥ 1.
  int min_frames = 3;
  /// Components (or instances) with fewer kept cells are not objects. ≥ 1.
  int min_cells = 10;
  /// Use the frames' instance images when they have them (synthetic data):
  /// one truth object per (class, instance id). Without instance images,
  /// or with this off, the kept cells of a class are split into
  /// 26-connected components (the kitchen, whose labels carry no instances).
  bool use_instances = true;

  Status validate() const;
};

/// One ground-truth object instance.
struct TruthObject {
  ClassId class_id = 0;
  int instance_id = 0;  ///< from the instance images; 0 when found by connectivity
  Eigen::Vector3d centroid_W = Eigen::Vector3d::Zero();  ///< mean kept-cell centre
  Eigen::AlignedBox3d box_W;                             ///< of the kept cells' cubes
  /// Extents along the principal axes of the kept cell centres, each the
  /// spread plus one cell, largest first (MapObject's estimator).
  Eigen::Vector3d principal_extents_m = Eigen::Vector3d::Zero();
  /// Kept cells as packed grid keys (TruthObjectAccumulator::cellKey),
  /// ascending.
  std::vector<std::uint64_t> cells;
};

/// Collects labelled pixels of posed frames into a voxel grid and turns
/// them into truth objects per class.
class TruthObjectAccumulator {
 public:
  explicit TruthObjectAccumulator(const TruthObjectOptions& options = {});

  /// Adds one frame's labelled pixels (frame.labels, optional
  /// frame.instances), back-projected with T_W_C (pass the pose the map
  /// was fused with). Frames without labels are skipped. Background (class
  /// 0) and the ignore label are not collected.
  void add(const RgbdFrame& frame, const Eigen::Isometry3d& T_W_C);
  /// add() with the frame's own pose; skipped when it has none.
  void add(const RgbdFrame& frame);

  /// The truth objects of class c, largest first (ties: lower centroid x).
  std::vector<TruthObject> objects(ClassId class_id) const;
  /// The classes seen in any added frame (ascending).
  std::vector<ClassId> classes() const;

  /// The grid key of the cell holding p_W (21 bits per axis).
  std::uint64_t cellKey(const Eigen::Vector3d& p_W) const;
  Eigen::Vector3d cellCenter(std::uint64_t key) const;
  double cellSize() const { return options_.cell_m; }

 private:
  struct Cell {
    std::uint32_t frames = 0;
    std::uint32_t last_frame = 0xFFFFFFFFu;
  };
  TruthObjectOptions options_;
  std::uint32_t frame_count_ = 0;
  /// Per (class << 16 | instance) the cells it was seen in.
  std::unordered_map<std::uint32_t, std::unordered_map<std::uint64_t, Cell>> cells_;
};

/// Mean and spread of the voxel (or cell) centres: centroid and extents
/// along the principal axes, each the spread plus one voxel, largest first.
void principalExtents(const std::vector<Eigen::Vector3d>& centres, double voxel_m,
                      Eigen::Vector3d* centroid_W, Eigen::Vector3d* extents_m);

/// One predicted object to evaluate: what the query returned, reduced to
/// what the matching needs.
struct PredictedObject {
  ClassId class_id = 0;
  Eigen::Vector3d centroid_W = Eigen::Vector3d::Zero();
  /// The object's voxel centres (for the overlap test).
  std::vector<Eigen::Vector3d> voxel_centres_W;
  /// What it is ranked and thresholded by: the calibrated confidence, or
  /// the mean belief without a calibration.
  double confidence = 0.0;
};

/// How a predicted object is matched to a truth object of its class.
struct ObjectMatchOptions {
  static constexpr double kDefaultMaxDistanceM = 0.05;
  static constexpr double kDefaultMinOverlap = 0.5;

  /// Centroids at most this far apart, metres. > 0.
  double max_distance_m = kDefaultMaxDistanceM;
  /// And at least this fraction of the object's voxels lies in a truth cell
  /// of the object or one of its 26 neighbours (the map's shell is noisier
  /// than the labels'). In [0, 1].
  double min_overlap = kDefaultMinOverlap;

  Status validate() const;
};

/// Per predicted object (same order), the index of the truth object it is
/// matched to, or -1. Greedy one-to-one by descending confidence (as in
/// detection benchmarks): a truth object already taken by a more confident
/// prediction makes every later one a false positive (a duplicate).
std::vector<int> matchObjects(const std::vector<PredictedObject>& predicted,
                              const std::vector<TruthObject>& truth,
                              const TruthObjectAccumulator& grid,
                              const ObjectMatchOptions& options = {});

/// Object-level precision/recall at a confidence threshold and the
/// reliability curve of the confidences, for one class or summed.
struct ObjectClassReport {
  std::string name;
  std::size_t truth_objects = 0;
  std::size_t predicted = 0;   ///< all predictions, any confidence
  std::size_t tp = 0, fp = 0;  ///< among predictions with confidence ≥ threshold
  std::size_t fn = 0;          ///< truth objects without a kept match
  double precision = 0.0;      ///< NaN without kept predictions
  double recall = 0.0;         ///< NaN without truth objects
};

struct ReliabilityBin {
  double lo = 0.0, hi = 0.0;  ///< confidence range [lo, hi) (the last bin includes 1)
  std::size_t count = 0;
  double mean_confidence = 0.0;     ///< NaN when empty
  double observed_frequency = 0.0;  ///< fraction matched; NaN when empty
};

/// Accumulates matched predictions over scenes and classes.
class ObjectEvaluation {
 public:
  /// `threshold`: predictions below it are not counted in tp/fp (they are
  /// in the reliability curve). `bins` ≥ 1.
  ObjectEvaluation(const ClassTable& classes, double threshold, int bins = 10);

  /// One scene's predictions of one class against its truth objects.
  void add(ClassId class_id, const std::vector<PredictedObject>& predicted,
           const std::vector<int>& match, std::size_t truth_objects);

  ObjectClassReport classReport(ClassId class_id) const;
  /// Summed over the classes added.
  ObjectClassReport total() const;
  std::vector<ReliabilityBin> reliability() const;
  /// Expected calibration error: Σ_b n_b / N · |frequency_b − confidence_b|.
  /// NaN without predictions.
  double expectedCalibrationError() const;
  /// The report as text: per class, the total, the reliability bins.
  std::string toText() const;

 private:
  ClassTable classes_;
  double threshold_;
  int bins_;
  std::vector<ObjectClassReport> per_class_;
  std::vector<std::size_t> bin_count_, bin_true_;
  std::vector<double> bin_confidence_;
};

}  // namespace semmap
