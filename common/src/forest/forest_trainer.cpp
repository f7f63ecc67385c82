#include "semmap/forest/forest_trainer.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <deque>
#include <mutex>
#include <numeric>
#include <random>
#include <utility>

#include "semmap/core/parallel.h"
#include "semmap/core/progress.h"
#include "semmap/core/timer.h"

namespace semmap {

Status TrainOptions::validate() const {
  SEMMAP_RETURN_IF_ERROR(features.validate());
  SEMMAP_RETURN_IF_ERROR(trees.validate());
  if (threads < 0 || threads > 1024)
    return invalidArgumentError("threads: " + std::to_string(threads) + " outside [0, 1024]");
  return floor.validate();
}

TrainingData trainingDataFromFrames(std::vector<RgbdFrame> frames, ClassTable classes) {
  auto shared = std::make_shared<const std::vector<RgbdFrame>>(std::move(frames));
  TrainingData data;
  data.num_images = shared->size();
  data.classes = std::move(classes);
  data.load = [shared](std::size_t i) -> Result<RgbdFrame> { return (*shared)[i]; };
  return data;
}

Result<TrainingData> trainingDataFromSources(const std::vector<const FrameSource*>& sources) {
  if (sources.empty()) return invalidArgumentError("training data: no dataset given");
  TrainingData data;
  std::vector<std::pair<const FrameSource*, std::size_t>> index;
  for (const FrameSource* s : sources) {
    if (!s->classTable())
      return invalidArgumentError("training data: " + s->path() + " has no labels / class table");
    if (index.empty()) {
      data.classes = *s->classTable();
    } else if (!(*s->classTable() == data.classes)) {
      return invalidArgumentError("training data: the class table of " + s->path() +
                                  " differs from that of " + sources.front()->path());
    }
    for (std::size_t i = 0; i < s->size(); ++i) index.emplace_back(s, i);
  }
  data.num_images = index.size();
  auto shared = std::make_shared<const decltype(index)>(std::move(index));
  data.load = [shared](std::size_t i) -> Result<RgbdFrame> {
    return (*shared)[i].first->read((*shared)[i].second);
  };
  return data;
}

namespace internal {

double entropyBits(const std::vector<double>& counts, const std::vector<double>& weights) {
  double total = 0.0;
  for (std::size_t c = 0; c < counts.size(); ++c)
    total += counts[c] * (weights.empty() ? 1.0 : weights[c]);
  if (total <= 0.0) return 0.0;
  double h = 0.0;
  for (std::size_t c = 0; c < counts.size(); ++c) {
    const double p = counts[c] * (weights.empty() ? 1.0 : weights[c]) / total;
    if (p > 0.0) h -= p * std::log2(p);
  }
  return h;
}

double informationGain(const std::vector<double>& parent, const std::vector<double>& left,
                       const std::vector<double>& weights) {
  std::vector<double> right(parent.size());
  double wp = 0.0, wl = 0.0;
  for (std::size_t c = 0; c < parent.size(); ++c) {
    right[c] = parent[c] - left[c];
    const double w = weights.empty() ? 1.0 : weights[c];
    wp += parent[c] * w;
    wl += left[c] * w;
  }
  if (wp <= 0.0) return 0.0;
  return entropyBits(parent, weights) - (wl / wp) * entropyBits(left, weights) -
         ((wp - wl) / wp) * entropyBits(right, weights);
}

std::vector<float> correctedLeafDistribution(const std::vector<double>& hist,
                                             const std::vector<double>& sample_freq,
                                             const std::vector<double>& prior) {
  const std::size_t n = hist.size();
  std::vector<double> p(n, 0.0);
  double total = 0.0;
  for (double h : hist) total += h;
  double sum = 0.0;
  for (std::size_t c = 0; c < n; ++c) {
    if (sample_freq[c] > 0.0 && total > 0.0) p[c] = hist[c] / total * prior[c] / sample_freq[c];
    sum += p[c];
  }
  std::vector<float> out(n, 0.0f);
  if (sum <= 0.0) {
    for (std::size_t c = 0; c < n; ++c)
      out[c] = total > 0.0 ? static_cast<float>(hist[c] / total) : 1.0f / static_cast<float>(n);
    return out;
  }
  for (std::size_t c = 0; c < n; ++c) out[c] = static_cast<float>(p[c] / sum);
  return out;
}

}  // namespace internal

namespace {

using internal::correctedLeafDistribution;

struct Sample {
  std::uint32_t image;
  std::uint16_t x, y;
  std::uint16_t label;
  float scale;
};

/// Seeds derived by SplitMix64, so every (seed, stream) pair is independent
/// of how work is scheduled.
std::uint64_t mixSeed(std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = a + 0x9e3779b97f4a7c15ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

/// Uniform integer in [lo, hi] from a 64-bit engine, identical on every
/// standard library (std::uniform_int_distribution is not specified).
int uniformInt(std::mt19937_64& rng, int lo, int hi) {
  const std::uint64_t span = static_cast<std::uint64_t>(hi - lo) + 1;
  return lo + static_cast<int>(rng() % span);
}
double uniformReal(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

/// |value| at or above this means one of the feature's two probes read
/// kInvalidProbeValue: real values are differences of depths (< 65 m) or of
/// 8-bit Lab values (≤ 255), while one invalid probe gives at least
/// 1000 − 255 in magnitude.
constexpr float kRealFeatureBound = kInvalidProbeValue / 2.0f;

struct Candidate {
  Feature feature;
  std::uint64_t seed = 0;
};

struct Split {
  double gain = 0.0;
  Feature feature;
  float threshold = 0.0f;
  bool valid = false;
};

struct TmpNode {
  bool leaf = true;
  Feature feature;
  float threshold = 0.0f;
  int left = -1, right = -1;
  std::vector<double> hist;
};

/// Training progress through the shared reporter: samples that reached a
/// leaf out of all samples (the work left shrinks with them).
class Progress {
 public:
  Progress(bool enabled, std::uint64_t total_samples, int num_trees)
      : reporter_("training", std::max<std::uint64_t>(1, total_samples), "samples",
                  enabled ? ProgressOptions{} : ProgressOptions{ProgressOptions::Mode::kOff}),
        trees_(num_trees) {}
  void node(int tree, int depth, std::uint64_t leaf_samples) {
    ++nodes_;
    done_ += leaf_samples;
    reporter_.update(done_, "tree " + std::to_string(tree + 1) + "/" + std::to_string(trees_) +
                                ", " + std::to_string(nodes_) + " nodes, depth " +
                                std::to_string(depth));
  }
  void finish() { reporter_.finish(std::to_string(nodes_) + " nodes"); }

 private:
  ProgressReporter reporter_;
  int trees_;
  std::uint64_t nodes_ = 0;
  std::uint64_t done_ = 0;
};

class TreeBuilder {
 public:
  TreeBuilder(const TrainOptions& opt, int num_classes, const std::vector<FeatureImage>& images,
              std::vector<Sample>& samples, const std::vector<double>& weights, std::uint64_t seed,
              int tree_index, Progress& progress)
      : opt_(opt),
        params_(opt.trees),
        C_(num_classes),
        images_(images),
        samples_(samples),
        weights_(weights),
        rng_(seed),
        tree_index_(tree_index),
        progress_(progress),
        threads_(resolveThreadCount(opt.threads)) {
    const int m = params_.candidates_per_family;
    thresholds_ = std::min(params_.thresholds_per_feature, m);
    features_per_family_ = std::max(1, m / thresholds_);
    scratch_.resize(static_cast<std::size_t>(threads_));
  }

  std::vector<TmpNode> build() {
    nodes_.clear();
    grow(0, samples_.size(), 0);
    return std::move(nodes_);
  }

 private:
  struct Scratch {
    std::vector<float> values;
    std::vector<double> buckets;
    std::vector<float> taus;
  };

  Feature drawFeature(bool color) {
    Feature f;
    const bool region = (rng_() & 1u) != 0;
    f.kind = color ? (region ? FeatureKind::kColorRegion : FeatureKind::kColorPoint)
                   : (region ? FeatureKind::kDepthRegion : FeatureKind::kDepthPoint);
    const int mo = opt_.features.max_offset;
    f.ux = static_cast<std::int16_t>(uniformInt(rng_, -mo, mo));
    f.uy = static_cast<std::int16_t>(uniformInt(rng_, -mo, mo));
    f.vx = static_cast<std::int16_t>(uniformInt(rng_, -mo, mo));
    f.vy = static_cast<std::int16_t>(uniformInt(rng_, -mo, mo));
    if (color) {
      f.channel_u = static_cast<std::uint8_t>(uniformInt(rng_, 0, 2));
      f.channel_v = static_cast<std::uint8_t>(uniformInt(rng_, 0, 2));
    }
    if (region) {
      const int mr = opt_.features.max_region;
      f.wu = static_cast<std::uint16_t>(uniformInt(rng_, 1, mr));
      f.hu = static_cast<std::uint16_t>(uniformInt(rng_, 1, mr));
      f.wv = static_cast<std::uint16_t>(uniformInt(rng_, 1, mr));
      f.hv = static_cast<std::uint16_t>(uniformInt(rng_, 1, mr));
    }
    return f;
  }

  // A geometric feature (issue 23): a point feature on the family's planes.
  // channel_u is a real channel; channel_v is the zero channel with
  // probability 1/(real + 1), so about half the height and curvature
  // features test a value rather than a difference; half the u probes sit
  // on the query pixel itself (where its own normal or height is read).
  Feature drawGeometricFeature(FeatureKind kind) {
    Feature f;
    f.kind = kind;
    const int real = geometricChannels(kind);
    const int mo = opt_.features.max_offset;
    f.ux = static_cast<std::int16_t>(uniformInt(rng_, -mo, mo));
    f.uy = static_cast<std::int16_t>(uniformInt(rng_, -mo, mo));
    f.vx = static_cast<std::int16_t>(uniformInt(rng_, -mo, mo));
    f.vy = static_cast<std::int16_t>(uniformInt(rng_, -mo, mo));
    if ((rng_() & 1u) != 0) f.ux = f.uy = 0;
    f.channel_u = static_cast<std::uint8_t>(uniformInt(rng_, 0, real - 1));
    const int cv = uniformInt(rng_, 0, real);
    f.channel_v = static_cast<std::uint8_t>(cv == real ? kZeroChannel : cv);
    return f;
  }

  float value(const Feature& f, const Sample& s) const {
    return evaluateFeature(images_[s.image], f, s.x, s.y, s.scale);
  }

  /// Best threshold for one feature on samples [begin, end).
  Split evaluateCandidate(const Candidate& cand, std::size_t begin, std::size_t end,
                          const std::vector<double>& parent, Scratch& sc) const {
    Split best;
    best.feature = cand.feature;
    const std::size_t n = end - begin;
    sc.values.resize(n);
    for (std::size_t i = 0; i < n; ++i) sc.values[i] = value(cand.feature, samples_[begin + i]);
    std::mt19937_64 rng(cand.seed);
    // Each threshold is uniform between the min and max of its own random
    // subset of the node's pixels, taken over the values both of whose
    // probes are real (kInvalidProbeValue is a marker, not an observation).
    // Counting the marker would stretch the range to ±1000 whenever one
    // probe in the subset is off the image or on invalid depth: real depth
    // differences (centimetres) then get ~0.1 % of the thresholds, colour
    // differences (up to 255) ~25 %, so the colour family won splits by
    // default (docs/forest.md, "Threshold range"). A threshold inside the
    // real range still sends every value with an invalid u probe right and
    // every one with an invalid v probe left. Only a subset without any real
    // value falls back to the full range.
    const std::size_t subset =
        std::min<std::size_t>(n, static_cast<std::size_t>(params_.threshold_sample_pixels));
    sc.taus.clear();
    for (int k = 0; k < thresholds_; ++k) {
      float lo = 0.0f, hi = 0.0f, all_lo = 0.0f, all_hi = 0.0f;
      bool any_real = false;
      for (std::size_t j = 0; j < subset; ++j) {
        const float v = subset == n ? sc.values[j] : sc.values[rng() % n];
        if (j == 0 || v < all_lo) all_lo = v;
        if (j == 0 || v > all_hi) all_hi = v;
        if (std::fabs(v) >= kRealFeatureBound) continue;
        if (!any_real || v < lo) lo = v;
        if (!any_real || v > hi) hi = v;
        any_real = true;
      }
      if (!any_real) {
        lo = all_lo;
        hi = all_hi;
      }
      if (hi > lo)
        sc.taus.push_back(
            static_cast<float>(lo + (static_cast<double>(hi) - lo) * uniformReal(rng)));
    }
    if (sc.taus.empty()) return best;
    std::sort(sc.taus.begin(), sc.taus.end());
    const std::size_t K = sc.taus.size();
    sc.buckets.assign((K + 1) * static_cast<std::size_t>(C_), 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t b = static_cast<std::size_t>(
          std::upper_bound(sc.taus.begin(), sc.taus.end(), sc.values[i]) - sc.taus.begin());
      sc.buckets[b * static_cast<std::size_t>(C_) + samples_[begin + i].label] += 1.0;
    }
    // Left of threshold k holds buckets 0..k (values < tau_k).
    std::vector<double> left(static_cast<std::size_t>(C_), 0.0);
    for (std::size_t k = 0; k < K; ++k) {
      for (int c = 0; c < C_; ++c)
        left[static_cast<std::size_t>(c)] +=
            sc.buckets[k * static_cast<std::size_t>(C_) + static_cast<std::size_t>(c)];
      const double g = internal::informationGain(parent, left, weights_);
      if (g > best.gain) {
        best.gain = g;
        best.threshold = sc.taus[k];
        best.valid = true;
      }
    }
    return best;
  }

  int grow(std::size_t begin, std::size_t end, int depth) {
    const int id = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
    std::vector<double> hist(static_cast<std::size_t>(C_), 0.0);
    for (std::size_t i = begin; i < end; ++i) hist[samples_[i].label] += 1.0;
    const std::size_t n = end - begin;
    int classes_present = 0;
    for (double h : hist) classes_present += h > 0.0 ? 1 : 0;
    Split best;
    if (depth < params_.max_depth && n >= static_cast<std::size_t>(params_.min_support) &&
        classes_present > 1) {
      best = findSplit(begin, end, hist);
    }
    if (!best.valid || best.gain <= 1e-12) {
      nodes_[static_cast<std::size_t>(id)].hist = std::move(hist);
      progress_.node(tree_index_, depth, n);
      return id;
    }
    // Stable partition keeps samples grouped by image (memory locality).
    auto mid_it = std::stable_partition(
        samples_.begin() + static_cast<std::ptrdiff_t>(begin),
        samples_.begin() + static_cast<std::ptrdiff_t>(end),
        [&](const Sample& s) { return value(best.feature, s) < best.threshold; });
    const std::size_t mid = static_cast<std::size_t>(mid_it - samples_.begin());
    if (mid == begin || mid == end) {
      nodes_[static_cast<std::size_t>(id)].hist = std::move(hist);
      progress_.node(tree_index_, depth, n);
      return id;
    }
    progress_.node(tree_index_, depth, 0);
    const int l = grow(begin, mid, depth + 1);
    const int r = grow(mid, end, depth + 1);
    TmpNode& node = nodes_[static_cast<std::size_t>(id)];
    node.leaf = false;
    node.feature = best.feature;
    node.threshold = best.threshold;
    node.left = l;
    node.right = r;
    return id;
  }

  Split findSplit(std::size_t begin, std::size_t end, const std::vector<double>& parent) {
    std::vector<Candidate> cands;
    const bool use_color = hasFamily(opt_.features.families, FeatureFamilies::kColor);
    const bool use_depth = hasFamily(opt_.features.families, FeatureFamilies::kDepth);
    // Candidates are drawn on this thread in a fixed order, so the forest
    // depends only on the seed.
    // The thesis's families first, so a colour+depth forest draws exactly
    // what it drew before the geometric families existed.
    for (int fam = 0; fam < 2; ++fam) {
      if ((fam == 0 && !use_color) || (fam == 1 && !use_depth)) continue;
      for (int k = 0; k < features_per_family_; ++k) {
        Candidate c;
        c.feature = drawFeature(fam == 0);
        c.seed = rng_();
        cands.push_back(c);
      }
    }
    constexpr std::pair<FeatureFamilies, FeatureKind> kGeometric[] = {
        {FeatureFamilies::kNormal, FeatureKind::kNormalPoint},
        {FeatureFamilies::kWorldNormal, FeatureKind::kWorldNormalPoint},
        {FeatureFamilies::kHeight, FeatureKind::kHeightPoint},
        {FeatureFamilies::kCurvature, FeatureKind::kCurvaturePoint},
    };
    for (const auto& [family, kind] : kGeometric) {
      if (!hasFamily(opt_.features.families, family)) continue;
      for (int k = 0; k < features_per_family_; ++k) {
        Candidate c;
        c.feature = drawGeometricFeature(kind);
        c.seed = rng_();
        cands.push_back(c);
      }
    }
    std::vector<Split> results(cands.size());
    const std::size_t n = end - begin;
    const int threads = n * cands.size() < 20000 ? 1 : threads_;
    parallelFor(0, cands.size(), threads, [&](std::size_t i, int t) {
      results[i] =
          evaluateCandidate(cands[i], begin, end, parent, scratch_[static_cast<std::size_t>(t)]);
    });
    // Best per family, then the better of the two (SPEC §3); ties keep the
    // earlier candidate.
    Split best;
    for (const Split& s : results) {
      if (s.valid && s.gain > best.gain) best = s;
    }
    return best;
  }

  const TrainOptions& opt_;
  const TreeTrainingParams& params_;
  const int C_;
  const std::vector<FeatureImage>& images_;
  std::vector<Sample>& samples_;
  const std::vector<double>& weights_;
  std::mt19937_64 rng_;
  int tree_index_;
  Progress& progress_;
  int threads_;
  int thresholds_ = 1;
  int features_per_family_ = 1;
  std::vector<Scratch> scratch_;
  std::vector<TmpNode> nodes_;
};

/// Draws the training pixels of one image (SPEC §3).
void sampleImage(const FeatureImage& img, const cv::Mat& labels, std::uint32_t image_index,
                 int num_classes, const TrainOptions& opt, std::uint64_t seed,
                 std::vector<Sample>& out, std::vector<double>& class_pixels) {
  std::vector<std::vector<std::uint32_t>> by_class(static_cast<std::size_t>(num_classes));
  std::vector<std::uint32_t> all;
  const int w = img.width();
  for (int y = 0; y < img.height(); ++y) {
    const auto* lab = labels.ptr<std::uint16_t>(y);
    for (int x = 0; x < w; ++x) {
      if (lab[x] == kIgnoreLabel || !(img.depthAt(x, y) > 0.0f)) continue;
      const std::uint32_t idx = static_cast<std::uint32_t>(y) * static_cast<std::uint32_t>(w) +
                                static_cast<std::uint32_t>(x);
      class_pixels[lab[x]] += 1.0;
      if (opt.trees.sampling == SamplingMode::kEven) {
        by_class[lab[x]].push_back(idx);
      } else {
        all.push_back(idx);
      }
    }
  }
  std::mt19937_64 rng(seed);
  auto take = [&](std::vector<std::uint32_t>& pool, std::size_t count,
                  std::vector<std::uint32_t>& chosen) {
    count = std::min(count, pool.size());
    for (std::size_t i = 0; i < count; ++i) {  // partial Fisher-Yates
      const std::size_t j = i + static_cast<std::size_t>(rng() % (pool.size() - i));
      std::swap(pool[i], pool[j]);
      chosen.push_back(pool[i]);
    }
  };
  std::vector<std::uint32_t> chosen;
  const std::size_t n = static_cast<std::size_t>(opt.trees.pixels_per_image);
  if (opt.trees.sampling == SamplingMode::kEven) {
    std::size_t present = 0;
    for (const auto& v : by_class) present += v.empty() ? 0 : 1;
    if (present == 0) return;
    const std::size_t per_class = std::max<std::size_t>(1, n / present);
    for (auto& v : by_class) take(v, per_class, chosen);
  } else {
    take(all, n, chosen);
  }
  std::sort(chosen.begin(), chosen.end());
  for (std::uint32_t idx : chosen) {
    const int x = static_cast<int>(idx % static_cast<std::uint32_t>(w));
    const int y = static_cast<int>(idx / static_cast<std::uint32_t>(w));
    Sample s;
    s.image = image_index;
    s.x = static_cast<std::uint16_t>(x);
    s.y = static_cast<std::uint16_t>(y);
    s.label = labels.at<std::uint16_t>(y, x);
    s.scale = featureScale(img.depthAt(x, y), opt.features.depth_normalized);
    out.push_back(s);
  }
}

/// Converts the depth-first build into the breadth-first ForestNode layout.
DecisionTree toBreadthFirst(const std::vector<TmpNode>& tmp, int num_classes,
                            const std::vector<double>& sample_freq,
                            const std::vector<double>& prior) {
  DecisionTree tree;
  std::deque<int> queue{0};
  std::vector<int> order;
  while (!queue.empty()) {
    const int i = queue.front();
    queue.pop_front();
    order.push_back(i);
    if (!tmp[static_cast<std::size_t>(i)].leaf) {
      queue.push_back(tmp[static_cast<std::size_t>(i)].left);
      queue.push_back(tmp[static_cast<std::size_t>(i)].right);
    }
  }
  std::vector<std::uint32_t> position(tmp.size());
  for (std::size_t k = 0; k < order.size(); ++k)
    position[static_cast<std::size_t>(order[k])] = static_cast<std::uint32_t>(k);
  std::uint32_t next_leaf = 0;
  tree.nodes.resize(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    const TmpNode& t = tmp[static_cast<std::size_t>(order[k])];
    if (t.leaf) {
      tree.nodes[k] = ForestNode::makeLeaf(next_leaf++);
      const std::vector<float> p = correctedLeafDistribution(t.hist, sample_freq, prior);
      tree.leaf_distributions.insert(tree.leaf_distributions.end(), p.begin(), p.end());
    } else {
      ForestNode n;
      n.feature = t.feature;
      n.threshold = t.threshold;
      n.index = position[static_cast<std::size_t>(t.left)];
      tree.nodes[k] = n;
    }
  }
  (void)num_classes;
  return tree;
}

}  // namespace

Result<RandomForest> trainForest(const TrainingData& data, const TrainOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  Stopwatch clock;
  const TreeTrainingParams& params = options.trees;
  const int C = data.classes.size();
  if (C < 1) return invalidArgumentError("training: empty class table");
  if (data.num_images < static_cast<std::size_t>(params.num_trees)) {
    return invalidArgumentError("training: " + std::to_string(data.num_images) + " images for " +
                                std::to_string(params.num_trees) +
                                " trees (each tree needs at least one image)");
  }
  if (data.num_images > 0xFFFFFFFFull) return invalidArgumentError("training: too many images");
  const int threads = resolveThreadCount(options.threads);
  // Disjoint random image subsets, one per tree.
  std::vector<std::size_t> perm(data.num_images);
  std::iota(perm.begin(), perm.end(), std::size_t{0});
  std::mt19937_64 shuffle_rng(mixSeed(params.seed, 0x5eed));
  for (std::size_t i = perm.size(); i > 1; --i) std::swap(perm[i - 1], perm[shuffle_rng() % i]);
  const std::size_t T = static_cast<std::size_t>(params.num_trees);
  // The geometry planes the families read, computed once per image.
  const GeometrySpec geometry{geometryPlanesOf(options.features.families), options.features.normals,
                              options.floor};

  std::vector<double> total_pixels(static_cast<std::size_t>(C), 0.0);
  std::vector<std::vector<TmpNode>> tmp_trees(T);
  std::vector<std::vector<double>> sample_freqs(T);
  std::uint64_t num_samples = 0;
  Progress progress(options.show_progress,
                    static_cast<std::uint64_t>(data.num_images) *
                        static_cast<std::uint64_t>(params.pixels_per_image),
                    params.num_trees);
  for (std::size_t t = 0; t < T; ++t) {
    const std::size_t first = t * perm.size() / T;
    const std::size_t last = (t + 1) * perm.size() / T;
    const std::size_t count = last - first;
    std::vector<FeatureImage> images(count);
    std::vector<std::vector<Sample>> per_image(count);
    std::vector<std::vector<double>> per_image_pixels(
        count, std::vector<double>(static_cast<std::size_t>(C), 0.0));
    std::vector<Status> errors(count);
    parallelFor(0, count, threads, [&](std::size_t k, int) {
      const std::size_t image_id = perm[first + k];
      auto frame = data.load(image_id);
      if (!frame.isOk()) {
        errors[k] = frame.status();
        return;
      }
      if (!frame->hasLabels() || frame->labels.type() != CV_16UC1 ||
          frame->labels.size() != frame->depth_m.size()) {
        errors[k] = invalidArgumentError("training image " + frame->name +
                                         ": no label image of the depth size");
        return;
      }
      for (int y = 0; y < frame->labels.rows; ++y) {
        const auto* row = frame->labels.ptr<std::uint16_t>(y);
        for (int x = 0; x < frame->labels.cols; ++x) {
          if (row[x] != kIgnoreLabel && row[x] >= C) {
            errors[k] = invalidArgumentError(
                "training image " + frame->name + ": label " + std::to_string(row[x]) + " at (" +
                std::to_string(x) + "," + std::to_string(y) + ") is not in the class table of " +
                std::to_string(C) + " classes");
            return;
          }
        }
      }
      auto img = FeatureImage::create(*frame, geometry);
      if (!img.isOk()) {
        errors[k] = img.status().withContext("training image " + frame->name);
        return;
      }
      images[k] = std::move(img).value();
      sampleImage(images[k], frame->labels, static_cast<std::uint32_t>(k), C, options,
                  mixSeed(params.seed, image_id + 1), per_image[k], per_image_pixels[k]);
    });
    for (const Status& e : errors) SEMMAP_RETURN_IF_ERROR(e);
    std::vector<Sample> samples;
    for (std::size_t k = 0; k < count; ++k) {
      samples.insert(samples.end(), per_image[k].begin(), per_image[k].end());
      for (int c = 0; c < C; ++c)
        total_pixels[static_cast<std::size_t>(c)] +=
            per_image_pixels[k][static_cast<std::size_t>(c)];
    }
    if (samples.empty()) {
      return invalidArgumentError("training: tree " + std::to_string(t) +
                                  "'s images have no pixel with valid depth and a label");
    }
    num_samples += samples.size();
    std::vector<double> freq(static_cast<std::size_t>(C), 0.0);
    for (const Sample& s : samples) freq[s.label] += 1.0;
    for (double& f : freq) f /= static_cast<double>(samples.size());
    std::vector<double> weights;
    if (params.class_weights) {
      weights.assign(static_cast<std::size_t>(C), 0.0);
      for (int c = 0; c < C; ++c) {
        if (freq[static_cast<std::size_t>(c)] > 0.0)
          weights[static_cast<std::size_t>(c)] = 1.0 / freq[static_cast<std::size_t>(c)];
      }
    }
    TreeBuilder builder(options, C, images, samples, weights, mixSeed(params.seed, 1000 + t),
                        static_cast<int>(t), progress);
    tmp_trees[t] = builder.build();
    sample_freqs[t] = std::move(freq);
  }
  progress.finish();

  // π: p(c|D) is known only once every image has been read, so the leaf
  // correction is applied after all trees are grown.
  std::vector<double> prior(static_cast<std::size_t>(C), 0.0);
  if (params.prior == PriorMode::kUniform) {
    std::fill(prior.begin(), prior.end(), 1.0 / C);
  } else if (params.prior == PriorMode::kDataset) {
    const double total = std::accumulate(total_pixels.begin(), total_pixels.end(), 0.0);
    for (int c = 0; c < C; ++c)
      prior[static_cast<std::size_t>(c)] = total_pixels[static_cast<std::size_t>(c)] / total;
  } else {
    for (const auto& f : sample_freqs) {
      for (int c = 0; c < C; ++c)
        prior[static_cast<std::size_t>(c)] +=
            f[static_cast<std::size_t>(c)] / static_cast<double>(T);
    }
  }
  std::vector<DecisionTree> trees;
  for (std::size_t t = 0; t < T; ++t) {
    // Without correction the leaf keeps its histogram: passing freq as the
    // prior makes the correction factor 1.
    const std::vector<double>& target = params.prior == PriorMode::kNone ? sample_freqs[t] : prior;
    trees.push_back(toBreadthFirst(tmp_trees[t], C, sample_freqs[t], target));
  }
  std::vector<float> prior_f(prior.begin(), prior.end());
  double s = 0.0;
  for (float p : prior_f) s += p;
  for (float& p : prior_f) p = static_cast<float>(p / s);
  TrainingStats stats;
  stats.num_images = static_cast<std::uint32_t>(data.num_images);
  stats.num_samples = num_samples;
  stats.training_time_s = clock.elapsedS();
  return RandomForest::create(data.classes, std::move(prior_f), options.features, params, stats,
                              std::move(trees));
}

}  // namespace semmap
