#include "semmap/map/object_calibration.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>

#include <Eigen/Cholesky>

namespace semmap {
namespace {

constexpr const char* kMagic = "semmap-object-calibration";

double safeLogRatio(double a, double b) {
  if (!(b > 0.0)) return 0.0;  // class extents unknown: the feature carries nothing
  return std::log(std::max(a, 1e-4) / b);
}

bool sameName(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  }
  return true;
}

/// Newton's method (IRLS) on the L2-penalised log-likelihood over
/// standardised features: a convex problem, so a fixed number of damped
/// steps converges from zero without tuning.
ObjectCalibration::Regression fitRegression(const std::vector<const CalibrationSample*>& samples,
                                            double l2) {
  ObjectCalibration::Regression r;
  const std::size_t n = samples.size();
  constexpr int K = kObjectFeatureCount;
  for (const CalibrationSample* s : samples) (s->positive ? r.positives : r.negatives)++;
  for (int k = 0; k < K; ++k) {
    double mean = 0.0, sq = 0.0;
    for (const CalibrationSample* s : samples) mean += s->features[k];
    mean /= static_cast<double>(n);
    for (const CalibrationSample* s : samples)
      sq += (s->features[k] - mean) * (s->features[k] - mean);
    r.mean[k] = mean;
    r.scale[k] = std::max(1e-6, std::sqrt(sq / static_cast<double>(n)));
  }
  Eigen::MatrixXd X(n, K + 1);
  Eigen::VectorXd y(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < K; ++k) X(i, k) = (samples[i]->features[k] - r.mean[k]) / r.scale[k];
    X(i, K) = 1.0;
    y(i) = samples[i]->positive ? 1.0 : 0.0;
  }
  Eigen::VectorXd w = Eigen::VectorXd::Zero(K + 1);
  Eigen::VectorXd penalty = Eigen::VectorXd::Constant(K + 1, l2);
  penalty(K) = 1e-6;  // the bias is (almost) free
  for (int iter = 0; iter < 100; ++iter) {
    const Eigen::VectorXd z = X * w;
    Eigen::VectorXd p(n), wt(n);
    for (std::size_t i = 0; i < n; ++i) {
      p(i) = 1.0 / (1.0 + std::exp(-z(i)));
      wt(i) = std::max(p(i) * (1.0 - p(i)), 1e-9);
    }
    const Eigen::VectorXd g = X.transpose() * (p - y) + penalty.cwiseProduct(w);
    Eigen::MatrixXd H = X.transpose() * wt.asDiagonal() * X;
    H.diagonal() += penalty;
    const Eigen::VectorXd step = H.ldlt().solve(g);
    if (!step.allFinite()) break;
    w -= step;
    if (step.norm() < 1e-9) break;
  }
  for (int k = 0; k < K; ++k) r.weights[k] = w(k);
  r.bias = w(K);
  r.fitted = true;
  return r;
}

void writeRegression(std::ostringstream& out, const ObjectCalibration::Regression& r) {
  out << " fitted " << (r.fitted ? 1 : 0) << " positives " << r.positives << " negatives "
      << r.negatives << " bias " << r.bias;
  auto list = [&](const char* name, const ObjectFeatures& v) {
    out << ' ' << name;
    for (const double x : v) out << ' ' << x;
  };
  list("mean", r.mean);
  list("scale", r.scale);
  list("weights", r.weights);
}

// Reads `features` values a list (a format-1 file has fewer than
// kObjectFeatureCount); the missing ones get mean 0, scale 1 and weight 0,
// so they do not change the probability.
Result<ObjectCalibration::Regression> readRegression(std::istringstream& in, int features,
                                                     const std::string& where) {
  ObjectCalibration::Regression r;
  auto expect = [&](const char* word) -> Status {
    std::string w;
    if (!(in >> w) || w != word)
      return invalidArgumentError(where + ": expected '" + word + "', got '" + w + "'");
    return okStatus();
  };
  int fitted = 0;
  SEMMAP_RETURN_IF_ERROR(expect("fitted"));
  in >> fitted;
  SEMMAP_RETURN_IF_ERROR(expect("positives"));
  in >> r.positives;
  SEMMAP_RETURN_IF_ERROR(expect("negatives"));
  in >> r.negatives;
  SEMMAP_RETURN_IF_ERROR(expect("bias"));
  in >> r.bias;
  for (const auto& [name, v] : {std::pair{"mean", &r.mean}, std::pair{"scale", &r.scale},
                                std::pair{"weights", &r.weights}}) {
    SEMMAP_RETURN_IF_ERROR(expect(name));
    for (int k = 0; k < features; ++k) in >> (*v)[static_cast<std::size_t>(k)];
  }
  for (int k = features; k < kObjectFeatureCount; ++k) r.scale[static_cast<std::size_t>(k)] = 1.0;
  if (!in) return invalidArgumentError(where + ": truncated or non-numeric values");
  r.fitted = fitted != 0;
  if (!r.fitted) return ObjectCalibration::Regression{};
  for (int k = 0; k < kObjectFeatureCount; ++k) {
    if (!std::isfinite(r.mean[k]) || !std::isfinite(r.weights[k]) || !(r.scale[k] > 0.0) ||
        !std::isfinite(r.scale[k]))
      return invalidArgumentError(where + ": non-finite or non-positive values");
  }
  if (!std::isfinite(r.bias)) return invalidArgumentError(where + ": non-finite bias");
  return r;
}

}  // namespace

ObjectFeatures objectFeatures(const MapObject& o, const Eigen::Vector3d& class_extents_m) {
  ObjectFeatures f{};
  const double b = std::clamp<double>(o.mean_belief, 1e-4, 1.0 - 1e-4);
  f[0] = std::log(b / (1.0 - b));
  f[1] = o.mean_margin;
  const double voxels = static_cast<double>(std::max<std::size_t>(1, o.voxel_count));
  f[2] = std::log(voxels);
  f[3] = std::log1p(static_cast<double>(o.observations) / voxels);
  f[4] = std::log1p(static_cast<double>(o.max_voxel_observations));
  const Eigen::Vector3d& e = o.principal_extents_m;
  f[5] = safeLogRatio(e.x(), class_extents_m.x());
  f[6] = safeLogRatio(e.z(), class_extents_m.z());
  f[7] = 0.0;
  for (int a = 0; a < 3; ++a) f[7] += std::abs(safeLogRatio(e[a], class_extents_m[a]));
  f[8] = std::log1p(static_cast<double>(o.views));
  f[9] = static_cast<double>(o.view_spread_deg) * M_PI / 180.0;
  f[10] = o.mean_range_m;
  f[11] = o.free_front_fraction;
  return f;
}

double ObjectCalibration::Regression::probability(const ObjectFeatures& f) const {
  double z = bias;
  for (int k = 0; k < kObjectFeatureCount; ++k) z += weights[k] * (f[k] - mean[k]) / scale[k];
  return 1.0 / (1.0 + std::exp(-z));
}

Status CalibrationFitOptions::validate() const {
  if (!(l2 >= 0.0 && std::isfinite(l2)))
    return invalidArgumentError("calibration: l2 must be >= 0");
  if (min_per_label < 1) return invalidArgumentError("calibration: min_per_label must be >= 1");
  return okStatus();
}

Status ConfidenceOptions::validate() const {
  if (!(min_confidence >= 0.0 && min_confidence <= 1.0))
    return invalidArgumentError("min_confidence must be in [0, 1]");
  return okStatus();
}

Result<ObjectCalibration> ObjectCalibration::fit(
    const ClassTable& classes, const std::vector<Eigen::Vector3d>& class_extents_m,
    const std::vector<CalibrationSample>& samples, const CalibrationFitOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (class_extents_m.size() != static_cast<std::size_t>(classes.size()))
    return invalidArgumentError("calibration: one extent per class is required");
  std::vector<const CalibrationSample*> all;
  std::size_t positives = 0;
  for (const CalibrationSample& s : samples) {
    if (s.class_id >= static_cast<std::size_t>(classes.size()))
      return invalidArgumentError("calibration: a sample's class is outside the class table");
    for (const double x : s.features) {
      if (!std::isfinite(x)) return invalidArgumentError("calibration: non-finite feature");
    }
    all.push_back(&s);
    positives += s.positive ? 1 : 0;
  }
  if (positives == 0 || positives == samples.size()) {
    return invalidArgumentError("calibration: needs both true and false objects (got " +
                                std::to_string(positives) + " true of " +
                                std::to_string(samples.size()) + ")");
  }
  ObjectCalibration cal;
  cal.pooled_ = fitRegression(all, options.l2);
  for (int c = 0; c < classes.size(); ++c) {
    ClassEntry e;
    e.name = classes.name(static_cast<ClassId>(c));
    e.extents_m = class_extents_m[static_cast<std::size_t>(c)];
    std::vector<const CalibrationSample*> mine;
    std::size_t pos = 0;
    for (const CalibrationSample* s : all) {
      if (s->class_id != c) continue;
      mine.push_back(s);
      pos += s->positive ? 1 : 0;
    }
    const auto need = static_cast<std::size_t>(options.min_per_label);
    if (pos >= need && mine.size() - pos >= need) e.regression = fitRegression(mine, options.l2);
    cal.classes_.push_back(std::move(e));
  }
  return cal;
}

int ObjectCalibration::findClass(const std::string& name) const {
  for (std::size_t i = 0; i < classes_.size(); ++i) {
    if (sameName(classes_[i].name, name)) return static_cast<int>(i);
  }
  return -1;
}

std::optional<double> ObjectCalibration::confidence(const MapObject& object) const {
  const int c = findClass(object.class_name);
  if (c < 0) return std::nullopt;
  const ClassEntry& e = classes_[static_cast<std::size_t>(c)];
  const ObjectFeatures f = objectFeatures(object, e.extents_m);
  return e.regression.fitted ? e.regression.probability(f) : pooled_.probability(f);
}

// Grammar (whitespace-separated tokens, one record per line):
//   semmap-object-calibration VERSION
//   features K
//   class NAME extents E0 E1 E2 <regression>
//   pooled <regression>
// <regression> = fitted 0|1 positives N negatives N bias B mean K×x scale K×x weights K×x
// Class names are single tokens (class tables name classes without spaces).
std::string ObjectCalibration::toText() const {
  std::ostringstream out;
  out.precision(17);
  out << kMagic << ' ' << kFormatVersion << "\nfeatures " << kObjectFeatureCount << '\n';
  for (const ClassEntry& e : classes_) {
    out << "class " << e.name << " extents " << e.extents_m.x() << ' ' << e.extents_m.y() << ' '
        << e.extents_m.z();
    writeRegression(out, e.regression);
    out << '\n';
  }
  out << "pooled";
  writeRegression(out, pooled_);
  out << '\n';
  return out.str();
}

Result<ObjectCalibration> ObjectCalibration::parse(const std::string& text,
                                                   const std::string& source) {
  std::istringstream lines(text);
  std::string line;
  int version = 0;
  {
    if (!std::getline(lines, line)) return invalidArgumentError(source + ": empty file");
    std::istringstream in(line);
    std::string magic;
    in >> magic >> version;
    if (magic != kMagic) return invalidArgumentError(source + ": not an object calibration file");
    if (version < 1 || version > kFormatVersion) {
      return invalidArgumentError(source + ": calibration format version " +
                                  std::to_string(version) + " (this build reads 1.." +
                                  std::to_string(kFormatVersion) + ")");
    }
  }
  ObjectCalibration cal;
  bool pooled = false;
  const int features = version == 1 ? kObjectFeatureCountV1 : kObjectFeatureCount;
  int line_no = 1;
  while (std::getline(lines, line)) {
    ++line_no;
    const std::string where = source + ":" + std::to_string(line_no);
    std::istringstream in(line);
    std::string kind;
    if (!(in >> kind)) continue;
    if (kind == "features") {
      int k = 0;
      in >> k;
      if (k != features)
        return invalidArgumentError(where + ": " + std::to_string(k) + " features, expected " +
                                    std::to_string(features) + " in format " +
                                    std::to_string(version));
    } else if (kind == "class") {
      ClassEntry e;
      std::string word;
      in >> e.name >> word >> e.extents_m.x() >> e.extents_m.y() >> e.extents_m.z();
      if (!in || word != "extents" || !e.extents_m.allFinite() || e.extents_m.minCoeff() < 0.0)
        return invalidArgumentError(where + ": malformed class line");
      SEMMAP_ASSIGN_OR_RETURN(e.regression, readRegression(in, features, where));
      cal.classes_.push_back(std::move(e));
    } else if (kind == "pooled") {
      SEMMAP_ASSIGN_OR_RETURN(cal.pooled_, readRegression(in, features, where));
      pooled = true;
    } else {
      return invalidArgumentError(where + ": unknown record '" + kind + "'");
    }
  }
  if (!pooled || !cal.pooled_.fitted)
    return invalidArgumentError(source + ": no fitted pooled model");
  return cal;
}

Status ObjectCalibration::save(const std::string& path) const {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return internalError("cannot write " + path);
  f << toText();
  f.close();
  if (!f) return internalError("writing " + path + " failed");
  return okStatus();
}

Result<ObjectCalibration> ObjectCalibration::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return notFoundError("no calibration file " + path);
  std::ostringstream s;
  s << f.rdbuf();
  if (s.str().size() > (1u << 20))
    return invalidArgumentError(path + ": too large for a calibration");
  return parse(s.str(), path);
}

std::string calibrationPathFor(const std::string& model_path) {
  return model_path + ".calib";
}

Result<std::vector<std::size_t>> rankByConfidence(const ObjectCalibration* calibration,
                                                  const ConfidenceOptions& options,
                                                  std::vector<MapObject>* objects) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  std::vector<std::size_t> order(objects->size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  if (calibration == nullptr) return order;
  for (MapObject& o : *objects) {
    const std::optional<double> p = calibration->confidence(o);
    if (!p) return invalidArgumentError("the calibration has no class '" + o.class_name + "'");
    o.confidence = static_cast<float>(*p);
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return *(*objects)[a].confidence > *(*objects)[b].confidence;
  });
  if (!options.all) {
    order.erase(std::remove_if(order.begin(), order.end(),
                               [&](std::size_t i) {
                                 return *(*objects)[i].confidence < options.min_confidence;
                               }),
                order.end());
  }
  std::vector<MapObject> kept;
  kept.reserve(order.size());
  for (const std::size_t i : order) kept.push_back(std::move((*objects)[i]));
  *objects = std::move(kept);
  return order;
}

}  // namespace semmap
