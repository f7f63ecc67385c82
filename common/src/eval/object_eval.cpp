#include "semmap/eval/object_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <unordered_set>

#include <Eigen/Eigenvalues>

#include "semmap/core/check.h"

namespace semmap {
namespace {

constexpr std::int64_t kBias = 1 << 20;
constexpr std::uint64_t kAxisMask = 0x1FFFFF;

std::uint64_t offsetKey(std::uint64_t k, int dx, int dy, int dz) {
  const int d[3] = {dx, dy, dz};
  std::uint64_t out = 0;
  for (int a = 0; a < 3; ++a) {
    const std::uint64_t i =
        ((k >> (21 * a)) & kAxisMask) + static_cast<std::uint64_t>(static_cast<std::int64_t>(d[a]));
    out |= (i & kAxisMask) << (21 * a);
  }
  return out;
}

double nanIfZero(std::size_t num, std::size_t den) {
  return den == 0 ? std::numeric_limits<double>::quiet_NaN()
                  : static_cast<double>(num) / static_cast<double>(den);
}

}  // namespace

Status TruthObjectOptions::validate() const {
  if (!(cell_m > 0.0 && std::isfinite(cell_m)))
    return invalidArgumentError("truth objects: cell_m must be > 0");
  if (stride < 1) return invalidArgumentError("truth objects: stride must be >= 1");
  if (min_frames < 1) return invalidArgumentError("truth objects: min_frames must be >= 1");
  if (min_cells < 1) return invalidArgumentError("truth objects: min_cells must be >= 1");
  return okStatus();
}

Status ObjectMatchOptions::validate() const {
  if (!(max_distance_m > 0.0 && std::isfinite(max_distance_m)))
    return invalidArgumentError("object matching: max_distance_m must be > 0");
  if (!(min_overlap >= 0.0 && min_overlap <= 1.0))
    return invalidArgumentError("object matching: min_overlap must be in [0, 1]");
  return okStatus();
}

TruthObjectAccumulator::TruthObjectAccumulator(const TruthObjectOptions& options)
    : options_(options) {
  SEMMAP_CHECK(options.validate().isOk()) << options.validate().message();
}

std::uint64_t TruthObjectAccumulator::cellKey(const Eigen::Vector3d& p_W) const {
  std::uint64_t k = 0;
  for (int a = 0; a < 3; ++a) {
    const auto i = static_cast<std::uint64_t>(
        static_cast<std::int64_t>(std::floor(p_W[a] / options_.cell_m)) + kBias);
    k |= (i & kAxisMask) << (21 * a);
  }
  return k;
}

Eigen::Vector3d TruthObjectAccumulator::cellCenter(std::uint64_t k) const {
  Eigen::Vector3d c;
  for (int a = 0; a < 3; ++a) {
    c[a] = (static_cast<double>(static_cast<std::int64_t>((k >> (21 * a)) & kAxisMask) - kBias) +
            0.5) *
           options_.cell_m;
  }
  return c;
}

void TruthObjectAccumulator::add(const RgbdFrame& frame) {
  if (frame.T_W_C) add(frame, *frame.T_W_C);
}

void TruthObjectAccumulator::add(const RgbdFrame& frame, const Eigen::Isometry3d& T_W_C) {
  if (frame.labels.empty()) return;
  const bool instances = options_.use_instances && !frame.instances.empty();
  const std::uint32_t frame_no = frame_count_++;
  for (int v = 0; v < frame.depth_m.rows; v += options_.stride) {
    for (int u = 0; u < frame.depth_m.cols; u += options_.stride) {
      const std::uint16_t label = frame.labels.at<std::uint16_t>(v, u);
      if (label == 0 || label == kIgnoreLabel) continue;
      const float d = frame.depth_m.at<float>(v, u);
      if (!(d > 0.0f)) continue;
      const std::uint32_t instance = instances ? frame.instances.at<std::uint16_t>(v, u) : 0u;
      const Eigen::Vector3d p = T_W_C * frame.camera.backProject(u, v, d);
      Cell& c = cells_[(static_cast<std::uint32_t>(label) << 16) | instance][cellKey(p)];
      if (c.last_frame != frame_no) {
        c.last_frame = frame_no;
        ++c.frames;
      }
    }
  }
}

std::vector<ClassId> TruthObjectAccumulator::classes() const {
  std::vector<ClassId> out;
  for (const auto& [label, cells] : cells_) out.push_back(static_cast<ClassId>(label >> 16));
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

void principalExtents(const std::vector<Eigen::Vector3d>& centres, double voxel_m,
                      Eigen::Vector3d* centroid_W, Eigen::Vector3d* extents_m) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& c : centres) mean += c;
  if (!centres.empty()) mean /= static_cast<double>(centres.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& c : centres) cov += (c - mean) * (c - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d ext;
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d axis = eig.eigenvectors().col(a);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const Eigen::Vector3d& c : centres) {
      const double t = axis.dot(c - mean);
      lo = std::min(lo, t);
      hi = std::max(hi, t);
    }
    ext[a] = centres.empty() ? 0.0 : hi - lo + voxel_m;
  }
  std::sort(ext.data(), ext.data() + 3, std::greater<>());
  if (centroid_W) *centroid_W = mean;
  if (extents_m) *extents_m = ext;
}

std::vector<TruthObject> TruthObjectAccumulator::objects(ClassId class_id) const {
  std::vector<std::vector<std::uint64_t>> groups;
  std::vector<int> instance_of;
  for (const auto& [label, cells] : cells_) {
    if ((label >> 16) != class_id) continue;
    std::vector<std::uint64_t> kept;
    for (const auto& [key, c] : cells) {
      if (static_cast<int>(c.frames) >= options_.min_frames) kept.push_back(key);
    }
    const int instance = static_cast<int>(label & 0xFFFF);
    if (instance != 0) {
      groups.push_back(std::move(kept));
      instance_of.push_back(instance);
      continue;
    }
    // No instance ids: 26-connected components of the kept cells.
    std::unordered_map<std::uint64_t, bool> seen;
    for (const std::uint64_t k : kept) seen.emplace(k, false);
    for (const std::uint64_t start : kept) {
      if (seen[start]) continue;
      std::vector<std::uint64_t> component, todo = {start};
      seen[start] = true;
      while (!todo.empty()) {
        const std::uint64_t k = todo.back();
        todo.pop_back();
        component.push_back(k);
        for (int dz = -1; dz <= 1; ++dz) {
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
              const auto it = seen.find(offsetKey(k, dx, dy, dz));
              if (it == seen.end() || it->second) continue;
              it->second = true;
              todo.push_back(it->first);
            }
          }
        }
      }
      groups.push_back(std::move(component));
      instance_of.push_back(0);
    }
  }
  std::vector<TruthObject> out;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].size() < static_cast<std::size_t>(options_.min_cells)) continue;
    TruthObject t;
    t.class_id = class_id;
    t.instance_id = instance_of[g];
    t.cells = std::move(groups[g]);
    std::sort(t.cells.begin(), t.cells.end());
    std::vector<Eigen::Vector3d> centres;
    centres.reserve(t.cells.size());
    const Eigen::Vector3d half = Eigen::Vector3d::Constant(0.5 * options_.cell_m);
    for (const std::uint64_t k : t.cells) {
      centres.push_back(cellCenter(k));
      t.box_W.extend(centres.back() - half);
      t.box_W.extend(centres.back() + half);
    }
    principalExtents(centres, options_.cell_m, &t.centroid_W, &t.principal_extents_m);
    out.push_back(std::move(t));
  }
  std::sort(out.begin(), out.end(), [](const TruthObject& a, const TruthObject& b) {
    if (a.cells.size() != b.cells.size()) return a.cells.size() > b.cells.size();
    return a.centroid_W.x() < b.centroid_W.x();
  });
  return out;
}

std::vector<int> matchObjects(const std::vector<PredictedObject>& predicted,
                              const std::vector<TruthObject>& truth,
                              const TruthObjectAccumulator& grid,
                              const ObjectMatchOptions& options) {
  std::vector<int> match(predicted.size(), -1);
  std::vector<std::size_t> order(predicted.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return predicted[a].confidence > predicted[b].confidence;
  });
  // Each truth object's cells dilated by one cell: a map shell one voxel
  // off the labels' still overlaps.
  std::vector<std::unordered_set<std::uint64_t>> near(truth.size());
  for (std::size_t t = 0; t < truth.size(); ++t) {
    for (const std::uint64_t k : truth[t].cells) {
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) near[t].insert(offsetKey(k, dx, dy, dz));
    }
  }
  std::vector<bool> taken(truth.size(), false);
  for (const std::size_t i : order) {
    const PredictedObject& p = predicted[i];
    double best = std::numeric_limits<double>::infinity();
    int best_t = -1;
    for (std::size_t t = 0; t < truth.size(); ++t) {
      if (taken[t] || truth[t].class_id != p.class_id) continue;
      const double d = (truth[t].centroid_W - p.centroid_W).norm();
      if (d > options.max_distance_m || d >= best) continue;
      std::size_t inside = 0;
      for (const Eigen::Vector3d& c : p.voxel_centres_W) inside += near[t].count(grid.cellKey(c));
      const double overlap =
          p.voxel_centres_W.empty()
              ? 0.0
              : static_cast<double>(inside) / static_cast<double>(p.voxel_centres_W.size());
      if (overlap < options.min_overlap) continue;
      best = d;
      best_t = static_cast<int>(t);
    }
    if (best_t >= 0) {
      taken[static_cast<std::size_t>(best_t)] = true;
      match[i] = best_t;
    }
  }
  return match;
}

ObjectEvaluation::ObjectEvaluation(const ClassTable& classes, double threshold, int bins)
    : classes_(classes), threshold_(threshold), bins_(std::max(1, bins)) {
  per_class_.resize(static_cast<std::size_t>(classes.size()));
  for (int c = 0; c < classes.size(); ++c)
    per_class_[static_cast<std::size_t>(c)].name = classes.name(static_cast<ClassId>(c));
  bin_count_.assign(static_cast<std::size_t>(bins_), 0);
  bin_true_.assign(static_cast<std::size_t>(bins_), 0);
  bin_confidence_.assign(static_cast<std::size_t>(bins_), 0.0);
}

void ObjectEvaluation::add(ClassId class_id, const std::vector<PredictedObject>& predicted,
                           const std::vector<int>& match, std::size_t truth_objects) {
  SEMMAP_CHECK(class_id < per_class_.size()) << "ObjectEvaluation: class out of range";
  SEMMAP_CHECK(match.size() == predicted.size()) << "ObjectEvaluation: one match per object";
  ObjectClassReport& r = per_class_[class_id];
  r.truth_objects += truth_objects;
  r.predicted += predicted.size();
  std::vector<bool> found(truth_objects, false);
  for (std::size_t i = 0; i < predicted.size(); ++i) {
    const double conf = std::clamp(predicted[i].confidence, 0.0, 1.0);
    const bool ok = match[i] >= 0;
    const auto b = std::min<std::size_t>(static_cast<std::size_t>(conf * bins_),
                                         static_cast<std::size_t>(bins_ - 1));
    ++bin_count_[b];
    bin_true_[b] += ok ? 1 : 0;
    bin_confidence_[b] += conf;
    if (predicted[i].confidence < threshold_) continue;
    if (ok) {
      ++r.tp;
      if (static_cast<std::size_t>(match[i]) < found.size())
        found[static_cast<std::size_t>(match[i])] = true;
    } else {
      ++r.fp;
    }
  }
  r.fn += static_cast<std::size_t>(std::count(found.begin(), found.end(), false));
  r.precision = nanIfZero(r.tp, r.tp + r.fp);
  r.recall = nanIfZero(r.tp, r.truth_objects);
}

ObjectClassReport ObjectEvaluation::classReport(ClassId class_id) const {
  SEMMAP_CHECK(class_id < per_class_.size()) << "ObjectEvaluation: class out of range";
  ObjectClassReport r = per_class_[class_id];
  r.precision = nanIfZero(r.tp, r.tp + r.fp);
  r.recall = nanIfZero(r.tp, r.truth_objects);
  return r;
}

ObjectClassReport ObjectEvaluation::total() const {
  ObjectClassReport t;
  t.name = "all";
  for (const ObjectClassReport& r : per_class_) {
    t.truth_objects += r.truth_objects;
    t.predicted += r.predicted;
    t.tp += r.tp;
    t.fp += r.fp;
    t.fn += r.fn;
  }
  t.precision = nanIfZero(t.tp, t.tp + t.fp);
  t.recall = nanIfZero(t.tp, t.truth_objects);
  return t;
}

std::vector<ReliabilityBin> ObjectEvaluation::reliability() const {
  std::vector<ReliabilityBin> out(static_cast<std::size_t>(bins_));
  for (std::size_t b = 0; b < out.size(); ++b) {
    out[b].lo = static_cast<double>(b) / bins_;
    out[b].hi = static_cast<double>(b + 1) / bins_;
    out[b].count = bin_count_[b];
    const double nan = std::numeric_limits<double>::quiet_NaN();
    out[b].mean_confidence =
        bin_count_[b] == 0 ? nan : bin_confidence_[b] / static_cast<double>(bin_count_[b]);
    out[b].observed_frequency = nanIfZero(bin_true_[b], bin_count_[b]);
  }
  return out;
}

double ObjectEvaluation::expectedCalibrationError() const {
  std::size_t n = 0;
  double sum = 0.0;
  for (const ReliabilityBin& b : reliability()) {
    if (b.count == 0) continue;
    n += b.count;
    sum += static_cast<double>(b.count) * std::abs(b.observed_frequency - b.mean_confidence);
  }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : sum / static_cast<double>(n);
}

std::string ObjectEvaluation::toText() const {
  std::string out;
  char line[256];
  auto pct = [](double v) {
    char b[16];
    if (!std::isfinite(v)) return std::string("    -");
    std::snprintf(b, sizeof(b), "%5.1f", 100.0 * v);
    return std::string(b);
  };
  std::snprintf(line, sizeof(line),
                "objects at confidence >= %.2f:\n%-14s %6s %6s %5s %5s %5s %7s %7s\n", threshold_,
                "class", "truth", "pred", "tp", "fp", "fn", "prec", "recall");
  out += line;
  auto row = [&](const ObjectClassReport& r) {
    std::snprintf(line, sizeof(line), "%-14s %6zu %6zu %5zu %5zu %5zu %7s %7s\n", r.name.c_str(),
                  r.truth_objects, r.predicted, r.tp, r.fp, r.fn, pct(r.precision).c_str(),
                  pct(r.recall).c_str());
    out += line;
  };
  for (std::size_t c = 1; c < per_class_.size(); ++c) {
    if (per_class_[c].truth_objects == 0 && per_class_[c].predicted == 0) continue;
    row(classReport(static_cast<ClassId>(c)));
  }
  row(total());
  out += "reliability (confidence bin: objects, mean confidence, observed frequency):\n";
  for (const ReliabilityBin& b : reliability()) {
    std::snprintf(line, sizeof(line), "  [%.1f, %.1f%c %5zu  %s  %s\n", b.lo, b.hi,
                  b.hi >= 1.0 ? ']' : ')', b.count, pct(b.mean_confidence).c_str(),
                  pct(b.observed_frequency).c_str());
    out += line;
  }
  std::snprintf(line, sizeof(line), "expected calibration error: %.3f\n",
                expectedCalibrationError());
  out += line;
  return out;
}

}  // namespace semmap
