#pragma once

// Calibrated object confidence (issue 22): the probability that a map
// object (findObjects) is a true instance of its class, from a logistic
// regression over object features the map already knows.
//
// Voxel beliefs are not object confidence: on the kitchen a 205-voxel patch
// of table has mean belief 0.89 as "mug". The regression is fitted on
// objects of a calibration split the forest was not trained on (a forest
// is over-confident on its own frames), each labelled true or false
// against ground-truth instances (semmap calibrate, docs/views.md).
//
// Stored as a text file beside the model (`MODEL.calib`, calibrationPathFor),
// so model files keep their format. Thread safety: const methods may run
// concurrently.

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/class_table.h"
#include "semmap/core/result.h"
#include "semmap/map/map_query.h"

namespace semmap {

/// The object features of the regression, in this order:
///  0 logit of the mean belief (clamped to [1e-4, 1 − 1e-4]),
///  1 mean margin over the runner-up class,
///  2 log voxel count,
///  3 log(1 + mean observations per voxel),
///  4 log(1 + the most observations of one voxel) (≈ frames that saw it
///    under the per-frame average model),
///  5 log(largest principal extent / the class's),
///  6 log(thinnest principal extent / the class's),
///  7 Σ over the three axes of |log(extent / the class's)|,
///  8 log(1 + views) (MapObject::views, from the map's block records),
///  9 angular spread of the views, radians,
/// 10 mean range of the views, metres,
/// 11 the fraction of its voxels with known free space in front of them
///    (MapObject::free_front_fraction; only full_ray_cast maps know free
///    space, so calibrate on maps of the free-space mode you will query).
/// Maps without view records give 0 for 8-10, other modes 0 for 11.
/// The class's extents are the median principal extents of its truth
/// instances in the calibration labels.
inline constexpr int kObjectFeatureCount = 12;
/// Format 1 files have the first 11 (no free space); they load with a zero
/// weight on the rest.
inline constexpr int kObjectFeatureCountV1 = 11;
using ObjectFeatures = std::array<double, kObjectFeatureCount>;

ObjectFeatures objectFeatures(const MapObject& object, const Eigen::Vector3d& class_extents_m);

/// One labelled object of the calibration split.
struct CalibrationSample {
  ClassId class_id = 0;
  ObjectFeatures features{};
  bool positive = false;  ///< matched to a truth instance of its class
};

/// Fitting options.
struct CalibrationFitOptions {
  static constexpr double kDefaultL2 = 1.0;

  /// L2 penalty on the standardised weights (not the bias). ≥ 0.
  double l2 = kDefaultL2;
  /// A class gets its own regression with at least this many positive and
  /// this many negative samples; otherwise it uses the model pooled over
  /// every class. ≥ 1.
  int min_per_label = 8;

  Status validate() const;
};

class ObjectCalibration {
 public:
  /// 2: feature 11 (free space in front). 1 still loads.
  static constexpr int kFormatVersion = 2;

  /// One logistic regression over standardised features.
  struct Regression {
    bool fitted = false;
    ObjectFeatures mean{};
    ObjectFeatures scale{};  ///< standard deviation, ≥ 1e-6
    ObjectFeatures weights{};
    double bias = 0.0;
    std::size_t positives = 0, negatives = 0;
    double probability(const ObjectFeatures& f) const;
  };
  struct ClassEntry {
    std::string name;
    Eigen::Vector3d extents_m = Eigen::Vector3d::Zero();  ///< 0 = unknown (the class had no truth)
    Regression regression;
  };

  ObjectCalibration() = default;

  /// Fits one regression per class with enough samples and one pooled over
  /// all. `class_extents_m` per class index (zero = no truth instances).
  /// kInvalidArgument without both positive and negative samples.
  static Result<ObjectCalibration> fit(const ClassTable& classes,
                                       const std::vector<Eigen::Vector3d>& class_extents_m,
                                       const std::vector<CalibrationSample>& samples,
                                       const CalibrationFitOptions& options = {});

  /// The calibrated probability that `object` is a true instance of its
  /// class: the class's regression, else the pooled one. nullopt when the
  /// class is not in the calibration (by name).
  std::optional<double> confidence(const MapObject& object) const;

  /// Text form: "semmap-object-calibration 2", "features 12", then one line per class and
  /// one for the pooled model (see the .cpp for the grammar).
  std::string toText() const;
  static Result<ObjectCalibration> parse(const std::string& text, const std::string& source);
  Status save(const std::string& path) const;
  /// kNotFound when the file does not exist; kInvalidArgument when it is
  /// malformed or of a newer version.
  static Result<ObjectCalibration> load(const std::string& path);

  const std::vector<ClassEntry>& classes() const { return classes_; }
  const Regression& pooled() const { return pooled_; }
  /// Index of `name` (case-insensitive) in classes(), or -1.
  int findClass(const std::string& name) const;

 private:
  std::vector<ClassEntry> classes_;
  Regression pooled_;
};

/// The calibration file that belongs to a model: MODEL + ".calib".
std::string calibrationPathFor(const std::string& model_path);

/// What the query does with confidences.
struct ConfidenceOptions {
  static constexpr double kDefaultMinConfidence = 0.5;
  /// Objects with a lower calibrated confidence are dropped. In [0, 1].
  double min_confidence = kDefaultMinConfidence;
  /// Keep every object (still ranked by confidence).
  bool all = false;
  Status validate() const;
};

/// Sets each object's confidence from `calibration`, ranks by it
/// (descending; ties keep findObjects' order) and drops those below
/// min_confidence unless `all`. Returns, for each kept object in its new
/// order, its index in the input (to reorder per-object side data such as
/// the voxel lists). kInvalidArgument when the class is not calibrated.
/// Without a calibration (nullptr) nothing changes: confidence stays unset,
/// findObjects' ranking by belief mass stands and nothing is dropped.
Result<std::vector<std::size_t>> rankByConfidence(const ObjectCalibration* calibration,
                                                  const ConfidenceOptions& options,
                                                  std::vector<MapObject>* objects);

}  // namespace semmap
