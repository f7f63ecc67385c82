#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/core/class_table.h"
#include "semmap/core/result.h"

namespace semmap {

/// Pixel counts of SPEC §6 over a test set: a C×C confusion matrix
/// (rows = ground truth, columns = prediction) over the pixels that have
/// both ground truth and a prediction, plus, per true class, the pixels
/// that had ground truth but no prediction (for coverage). Value type; not
/// thread safe for concurrent add (accumulate per thread and merge()).
class ConfusionMatrix {
 public:
  ConfusionMatrix() = default;
  explicit ConfusionMatrix(int num_classes);

  int numClasses() const { return num_classes_; }
  void add(ClassId truth, ClassId predicted, std::uint64_t count = 1);
  void addUnpredicted(ClassId truth, std::uint64_t count = 1);

  /// Adds one frame. `truth` and `predicted` are CV_16UC1 of the same size;
  /// kIgnoreLabel in truth = no ground truth (skipped), in predicted = no
  /// prediction. kInvalidArgument (naming `what`) for a size/type mismatch
  /// or a class ≥ numClasses().
  Status accumulate(const cv::Mat& truth, const cv::Mat& predicted,
                    const std::string& what = "frame");
  Status merge(const ConfusionMatrix& other);

  std::uint64_t at(int truth, int predicted) const {
    return counts_[static_cast<std::size_t>(truth) * static_cast<std::size_t>(num_classes_) +
                   static_cast<std::size_t>(predicted)];
  }
  std::uint64_t unpredicted(int truth) const {
    return unpredicted_[static_cast<std::size_t>(truth)];
  }
  std::uint64_t predictedPixels() const;  ///< pixels with truth and prediction
  std::uint64_t truthPixels() const;      ///< pixels with truth
  friend bool operator==(const ConfusionMatrix&, const ConfusionMatrix&) = default;

 private:
  int num_classes_ = 0;
  std::vector<std::uint64_t> counts_;
  std::vector<std::uint64_t> unpredicted_;
};

/// Per-class SPEC §6 figures. Ratios are NaN when undefined (0/0).
struct ClassMetrics {
  std::string name;
  std::uint64_t tp = 0, fp = 0, fn = 0;
  double precision = 0.0;  ///< tp/(tp+fp)
  double recall = 0.0;     ///< tp/(tp+fn)
  double accuracy = 0.0;   ///< tp/(tp+fp+fn), the PASCAL VOC measure
};

/// Means over classes; classes whose ratio is undefined (never in ground
/// truth nor predicted) are left out of the mean.
struct MeanMetrics {
  double precision = 0.0, recall = 0.0, accuracy = 0.0;
};

struct SegmentationReport {
  std::vector<ClassMetrics> classes;
  MeanMetrics without_background;  ///< classes 1..C-1 (class 0 is the background)
  MeanMetrics with_background;     ///< classes 0..C-1
  std::uint64_t truth_pixels = 0;
  std::uint64_t predicted_pixels = 0;
  double coverage = 0.0;  ///< predicted_pixels / truth_pixels
};

/// Computes the SPEC §6 figures. `classes` names the rows (its size must
/// equal the matrix's; CHECK otherwise).
SegmentationReport computeReport(const ConfusionMatrix& matrix, const ClassTable& classes);

/// The table printed by `semmap eval`: one row per class, then the two
/// means, then coverage.
std::string formatReport(const SegmentationReport& report, const std::string& title = "");
/// JSON object {"title", "classes": [...], "mean_without_background",
/// "mean_with_background", "truth_pixels", "predicted_pixels", "coverage"};
/// NaN becomes null.
std::string reportToJson(const SegmentationReport& report, const std::string& title = "");
/// CSV: header "truth\\predicted,<names>,unpredicted", one row per true class.
std::string confusionToCsv(const ConfusionMatrix& matrix, const ClassTable& classes);
/// A picture of the row-normalised confusion matrix (white = 0, dark = 1)
/// with class names and the row percentages. kInternal naming the file.
Status writeConfusionPng(const ConfusionMatrix& matrix, const ClassTable& classes,
                         const std::string& path);
Status writeTextFile(const std::string& path, const std::string& text);

/// Two prediction sets on the same pixels (SPEC §6: the 2D forest output
/// and the 3D map back-projection). Each set gets its own full matrix (with
/// its own coverage) and a matrix restricted to the pixels where both sets
/// predict, so the comparison cannot be won by predicting fewer pixels.
class PairedEvaluation {
 public:
  explicit PairedEvaluation(int num_classes);
  /// truth, a, b: CV_16UC1 of one size, kIgnoreLabel = none.
  Status accumulate(const cv::Mat& truth, const cv::Mat& predicted_a, const cv::Mat& predicted_b,
                    const std::string& what = "frame");
  const ConfusionMatrix& allA() const { return all_a_; }
  const ConfusionMatrix& allB() const { return all_b_; }
  const ConfusionMatrix& commonA() const { return common_a_; }  ///< pixels where both predict
  const ConfusionMatrix& commonB() const { return common_b_; }

 private:
  ConfusionMatrix all_a_, all_b_, common_a_, common_b_;
};

}  // namespace semmap
