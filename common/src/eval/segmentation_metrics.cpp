#include "semmap/eval/segmentation_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <limits>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/check.h"
#include "semmap/core/json.h"

namespace semmap {

ConfusionMatrix::ConfusionMatrix(int num_classes)
    : num_classes_(num_classes),
      counts_(static_cast<std::size_t>(num_classes) * static_cast<std::size_t>(num_classes), 0),
      unpredicted_(static_cast<std::size_t>(num_classes), 0) {
  SEMMAP_CHECK(num_classes > 0 && num_classes <= kMaxClasses) << "bad class count " << num_classes;
}

void ConfusionMatrix::add(ClassId truth, ClassId predicted, std::uint64_t count) {
  SEMMAP_DCHECK(truth < num_classes_ && predicted < num_classes_);
  counts_[static_cast<std::size_t>(truth) * static_cast<std::size_t>(num_classes_) + predicted] +=
      count;
}

void ConfusionMatrix::addUnpredicted(ClassId truth, std::uint64_t count) {
  SEMMAP_DCHECK(truth < num_classes_);
  unpredicted_[truth] += count;
}

Status ConfusionMatrix::accumulate(const cv::Mat& truth, const cv::Mat& predicted,
                                   const std::string& what) {
  if (truth.type() != CV_16UC1 || predicted.type() != CV_16UC1) {
    return invalidArgumentError(what +
                                ": ground truth and prediction must be CV_16UC1 label images");
  }
  if (truth.size() != predicted.size()) {
    return invalidArgumentError(what + ": ground truth is " + std::to_string(truth.cols) + "x" +
                                std::to_string(truth.rows) + ", prediction " +
                                std::to_string(predicted.cols) + "x" +
                                std::to_string(predicted.rows));
  }
  ConfusionMatrix local(num_classes_);
  for (int y = 0; y < truth.rows; ++y) {
    const auto* t = truth.ptr<std::uint16_t>(y);
    const auto* p = predicted.ptr<std::uint16_t>(y);
    for (int x = 0; x < truth.cols; ++x) {
      if (t[x] == kIgnoreLabel) continue;
      if (t[x] >= num_classes_) {
        return invalidArgumentError(what + ": ground-truth class " + std::to_string(t[x]) +
                                    " at (" + std::to_string(x) + "," + std::to_string(y) +
                                    ") outside the " + std::to_string(num_classes_) + " classes");
      }
      if (p[x] == kIgnoreLabel) {
        local.addUnpredicted(t[x]);
        continue;
      }
      if (p[x] >= num_classes_) {
        return invalidArgumentError(what + ": predicted class " + std::to_string(p[x]) +
                                    " outside the " + std::to_string(num_classes_) + " classes");
      }
      local.add(t[x], p[x]);
    }
  }
  return merge(local);
}

Status ConfusionMatrix::merge(const ConfusionMatrix& other) {
  if (other.num_classes_ != num_classes_) {
    return invalidArgumentError("confusion matrices of " + std::to_string(num_classes_) + " and " +
                                std::to_string(other.num_classes_) + " classes cannot be merged");
  }
  for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
  for (std::size_t i = 0; i < unpredicted_.size(); ++i) unpredicted_[i] += other.unpredicted_[i];
  return okStatus();
}

std::uint64_t ConfusionMatrix::predictedPixels() const {
  std::uint64_t s = 0;
  for (auto c : counts_) s += c;
  return s;
}

std::uint64_t ConfusionMatrix::truthPixels() const {
  std::uint64_t s = predictedPixels();
  for (auto c : unpredicted_) s += c;
  return s;
}

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
double ratio(std::uint64_t a, std::uint64_t b) {
  return b == 0 ? kNaN : static_cast<double>(a) / static_cast<double>(b);
}

MeanMetrics mean(const std::vector<ClassMetrics>& classes, std::size_t first) {
  MeanMetrics m;
  double sums[3] = {0, 0, 0};
  int counts[3] = {0, 0, 0};
  for (std::size_t c = first; c < classes.size(); ++c) {
    const double v[3] = {classes[c].precision, classes[c].recall, classes[c].accuracy};
    for (int k = 0; k < 3; ++k) {
      if (!std::isnan(v[k])) {
        sums[k] += v[k];
        ++counts[k];
      }
    }
  }
  m.precision = counts[0] ? sums[0] / counts[0] : kNaN;
  m.recall = counts[1] ? sums[1] / counts[1] : kNaN;
  m.accuracy = counts[2] ? sums[2] / counts[2] : kNaN;
  return m;
}

std::string num(double v, int digits = 4) {
  if (std::isnan(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}
std::string cell(double v) {
  if (std::isnan(v)) return "     -";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%6.3f", v);
  return buf;
}
std::string meanJson(const MeanMetrics& m) {
  return "{\"precision\": " + num(m.precision) + ", \"recall\": " + num(m.recall) +
         ", \"accuracy\": " + num(m.accuracy) + "}";
}
}  // namespace

SegmentationReport computeReport(const ConfusionMatrix& matrix, const ClassTable& classes) {
  SEMMAP_CHECK(classes.size() == matrix.numClasses())
      << "class table does not match the confusion matrix";
  SegmentationReport r;
  const int C = matrix.numClasses();
  for (int c = 0; c < C; ++c) {
    ClassMetrics m;
    m.name = classes.name(static_cast<ClassId>(c));
    m.tp = matrix.at(c, c);
    for (int k = 0; k < C; ++k) {
      if (k == c) continue;
      m.fp += matrix.at(k, c);
      m.fn += matrix.at(c, k);
    }
    m.precision = ratio(m.tp, m.tp + m.fp);
    m.recall = ratio(m.tp, m.tp + m.fn);
    m.accuracy = ratio(m.tp, m.tp + m.fp + m.fn);
    r.classes.push_back(m);
  }
  r.without_background = mean(r.classes, 1);
  r.with_background = mean(r.classes, 0);
  r.truth_pixels = matrix.truthPixels();
  r.predicted_pixels = matrix.predictedPixels();
  r.coverage = ratio(r.predicted_pixels, r.truth_pixels);
  return r;
}

std::string formatReport(const SegmentationReport& r, const std::string& title) {
  std::ostringstream os;
  if (!title.empty()) os << title << "\n";
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%-22s %9s %9s %9s %12s %12s %12s\n", "class", "precision",
                "recall", "accuracy", "tp", "fp", "fn");
  os << buf;
  for (const ClassMetrics& m : r.classes) {
    std::snprintf(buf, sizeof(buf), "%-22s    %s    %s    %s %12llu %12llu %12llu\n",
                  m.name.substr(0, 22).c_str(), cell(m.precision).c_str(), cell(m.recall).c_str(),
                  cell(m.accuracy).c_str(), static_cast<unsigned long long>(m.tp),
                  static_cast<unsigned long long>(m.fp), static_cast<unsigned long long>(m.fn));
    os << buf;
  }
  auto meanRow = [&](const char* name, const MeanMetrics& m) {
    std::snprintf(buf, sizeof(buf), "%-22s    %s    %s    %s\n", name, cell(m.precision).c_str(),
                  cell(m.recall).c_str(), cell(m.accuracy).c_str());
    os << buf;
  };
  meanRow("mean w/o background", r.without_background);
  meanRow("mean with background", r.with_background);
  std::snprintf(buf, sizeof(buf), "coverage %.4f (%llu of %llu ground-truth pixels predicted)\n",
                std::isnan(r.coverage) ? 0.0 : r.coverage,
                static_cast<unsigned long long>(r.predicted_pixels),
                static_cast<unsigned long long>(r.truth_pixels));
  os << buf;
  return os.str();
}

std::string reportToJson(const SegmentationReport& r, const std::string& title) {
  std::ostringstream os;
  os << "{\n  \"title\": " << jsonString(title) << ",\n  \"classes\": [\n";
  for (std::size_t c = 0; c < r.classes.size(); ++c) {
    const ClassMetrics& m = r.classes[c];
    os << "    {\"index\": " << c << ", \"name\": " << jsonString(m.name) << ", \"tp\": " << m.tp
       << ", \"fp\": " << m.fp << ", \"fn\": " << m.fn << ", \"precision\": " << num(m.precision)
       << ", \"recall\": " << num(m.recall) << ", \"accuracy\": " << num(m.accuracy) << "}"
       << (c + 1 < r.classes.size() ? "," : "") << "\n";
  }
  os << "  ],\n  \"mean_without_background\": " << meanJson(r.without_background)
     << ",\n  \"mean_with_background\": " << meanJson(r.with_background)
     << ",\n  \"truth_pixels\": " << r.truth_pixels
     << ",\n  \"predicted_pixels\": " << r.predicted_pixels
     << ",\n  \"coverage\": " << num(r.coverage, 6) << "\n}\n";
  return os.str();
}

std::string confusionToCsv(const ConfusionMatrix& matrix, const ClassTable& classes) {
  std::ostringstream os;
  os << "truth\\predicted";
  for (int c = 0; c < matrix.numClasses(); ++c) os << "," << classes.name(static_cast<ClassId>(c));
  os << ",unpredicted\n";
  for (int t = 0; t < matrix.numClasses(); ++t) {
    os << classes.name(static_cast<ClassId>(t));
    for (int p = 0; p < matrix.numClasses(); ++p) os << "," << matrix.at(t, p);
    os << "," << matrix.unpredicted(t) << "\n";
  }
  return os.str();
}

Status writeConfusionPng(const ConfusionMatrix& matrix, const ClassTable& classes,
                         const std::string& path) {
  const int C = matrix.numClasses();
  const int cell_px = 64;
  const int margin = 140;
  cv::Mat img(margin + C * cell_px + 10, margin + C * cell_px + 10, CV_8UC3,
              cv::Scalar(255, 255, 255));
  try {
    for (int t = 0; t < C; ++t) {
      std::uint64_t row = 0;
      for (int p = 0; p < C; ++p) row += matrix.at(t, p);
      for (int p = 0; p < C; ++p) {
        const double f =
            row ? static_cast<double>(matrix.at(t, p)) / static_cast<double>(row) : 0.0;
        const int shade = static_cast<int>(std::lround(255.0 * (1.0 - f)));
        const cv::Rect r(margin + p * cell_px, margin + t * cell_px, cell_px, cell_px);
        cv::rectangle(img, r, cv::Scalar(shade, shade, 255), cv::FILLED);
        cv::rectangle(img, r, cv::Scalar(160, 160, 160), 1);
        char buf[16];
        std::snprintf(buf, sizeof(buf), "%.0f%%", 100.0 * f);
        cv::putText(img, buf, {r.x + 8, r.y + cell_px / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                    f > 0.5 ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      }
      const std::string name = classes.name(static_cast<ClassId>(t)).substr(0, 14);
      cv::putText(img, name, {6, margin + t * cell_px + cell_px / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX,
                  0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      // Column names, rotated by drawing into a strip and transposing.
      cv::Mat strip(cell_px, margin - 10, CV_8UC3, cv::Scalar(255, 255, 255));
      cv::putText(strip, name, {4, cell_px / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      cv::Mat rotated;
      cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
      rotated.copyTo(img(cv::Rect(margin + t * cell_px, 5, rotated.cols, rotated.rows)));
    }
    cv::putText(img, "truth \\ predicted", {6, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  } catch (const std::exception& e) {
    return internalError("confusion picture for " + path + ": " + e.what());
  }
  // Drawn in OpenCV's BGR order, which writeImage passes to imwrite as is.
  return writeImage(path, img);
}

Status writeTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return internalError("cannot write " + path);
  out << text;
  if (!out) return internalError("write failed for " + path);
  return okStatus();
}

PairedEvaluation::PairedEvaluation(int num_classes)
    : all_a_(num_classes), all_b_(num_classes), common_a_(num_classes), common_b_(num_classes) {}

Status PairedEvaluation::accumulate(const cv::Mat& truth, const cv::Mat& a, const cv::Mat& b,
                                    const std::string& what) {
  if (truth.type() != CV_16UC1 || a.type() != CV_16UC1 || b.type() != CV_16UC1 ||
      truth.size() != a.size() || truth.size() != b.size()) {
    return invalidArgumentError(
        what + ": ground truth and both predictions must be CV_16UC1 images of one size");
  }
  SEMMAP_RETURN_IF_ERROR(all_a_.accumulate(truth, a, what + " (set A)"));
  SEMMAP_RETURN_IF_ERROR(all_b_.accumulate(truth, b, what + " (set B)"));
  cv::Mat a_common = a.clone();
  cv::Mat b_common = b.clone();
  for (int y = 0; y < truth.rows; ++y) {
    auto* pa = a_common.ptr<std::uint16_t>(y);
    auto* pb = b_common.ptr<std::uint16_t>(y);
    for (int x = 0; x < truth.cols; ++x) {
      if (pa[x] == kIgnoreLabel || pb[x] == kIgnoreLabel) pa[x] = pb[x] = kIgnoreLabel;
    }
  }
  // Pixels where only one set predicts count as "unpredicted" in the common
  // matrices, so their coverage is the fraction both sets cover.
  SEMMAP_RETURN_IF_ERROR(common_a_.accumulate(truth, a_common, what));
  return common_b_.accumulate(truth, b_common, what);
}

}  // namespace semmap
