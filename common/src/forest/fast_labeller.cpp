#include "semmap/forest/fast_labeller.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <deque>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "fast_labeller_kernels.h"
#include "semmap/core/check.h"
#include "semmap/core/parallel.h"

namespace semmap {

// The SIMD kernels read IntegralCell as 6 words / 3 doubles.
static_assert(sizeof(IntegralCell) == 24);
static_assert(offsetof(IntegralCell, depth_m) == 0);
static_assert(offsetof(IntegralCell, count) == 8);
static_assert(offsetof(IntegralCell, l) == 12);
static_assert(offsetof(IntegralCell, a) == 16);
static_assert(offsetof(IntegralCell, b) == 20);

Status FastLabellerOptions::validate() const {
  if (threads < 0 || threads > kMaxThreads) {
    return invalidArgumentError("fast labeller threads: " + std::to_string(threads) +
                                " outside [0, " + std::to_string(kMaxThreads) + "]");
  }
  if (stride < 1 || stride > kMaxStride) {
    return invalidArgumentError("fast labeller stride: " + std::to_string(stride) +
                                " outside [1, " + std::to_string(kMaxStride) + "]");
  }
  if (rows_per_band < 1 || rows_per_band > 4096) {
    return invalidArgumentError("fast labeller rows_per_band: " + std::to_string(rows_per_band) +
                                " outside [1, 4096]");
  }
  if (gather != GatherPath::kAuto && gather != GatherPath::kHardware &&
      gather != GatherPath::kScalarLoads) {
    return invalidArgumentError("fast labeller gather: invalid value " +
                                std::to_string(static_cast<int>(gather)));
  }
  if (simd != SimdPath::kAuto && simd != SimdPath::kBaseline) {
    return invalidArgumentError("fast labeller simd: invalid value " +
                                std::to_string(static_cast<int>(simd)));
  }
  return floor.validate();
}

namespace {

std::int32_t packPair(int lo, int hi) {
  return static_cast<std::int32_t>(
      static_cast<std::uint32_t>(static_cast<std::uint16_t>(lo)) |
      (static_cast<std::uint32_t>(static_cast<std::uint16_t>(hi)) << 16));
}

}  // namespace

Result<CompiledForest> CompiledForest::compile(const RandomForest& forest) {
  std::size_t total_nodes = 0;
  for (const DecisionTree& tree : forest.trees()) total_nodes += tree.nodes.size();
  if (total_nodes > kMaxNodes) {
    return invalidArgumentError("fast labeller: forest has " + std::to_string(total_nodes) +
                                " nodes, more than the limit of " + std::to_string(kMaxNodes));
  }
  CompiledForest out;
  out.num_classes_ = forest.numClasses();
  out.depth_normalized_ = forest.featureParams().depth_normalized;
  out.nodes_.reserve(total_nodes);
  const auto num_classes = static_cast<std::size_t>(forest.numClasses());
  std::uint32_t leaf_base = 0;
  for (const DecisionTree& tree : forest.trees()) {
    out.max_depth_ = std::max(out.max_depth_, tree.depth());
    const auto root = static_cast<std::uint32_t>(out.nodes_.size());
    out.roots_.push_back(root);
    // Breadth-first re-layout: nodes are numbered in the order they leave
    // the queue, and an inner node's two children get the next two free
    // numbers, so siblings stay adjacent and each level is contiguous.
    std::deque<std::uint32_t> queue{0};
    out.nodes_.emplace_back();
    std::uint32_t next_free = root + 1;
    std::uint32_t position = root;
    while (!queue.empty()) {
      const ForestNode& src = tree.nodes[queue.front()];
      queue.pop_front();
      Node& dst = out.nodes_[position];
      if (src.isLeaf()) {
        dst.threshold = std::numeric_limits<float>::infinity();
        dst.child = position;
        dst.meta = kLeafFlag;
        dst.leaf = leaf_base + src.index;
      } else {
        const Feature& f = src.feature;
        dst.offset_u = packPair(f.ux, f.uy);
        dst.offset_v = packPair(f.vx, f.vy);
        dst.extent_u = static_cast<std::uint32_t>(packPair(f.wu, f.hu));
        dst.extent_v = static_cast<std::uint32_t>(packPair(f.wv, f.hv));
        dst.threshold = src.threshold;
        dst.child = next_free;
        out.kinds_ |= 1u << static_cast<unsigned>(f.kind);
        dst.meta = static_cast<std::uint32_t>(f.kind) |
                   (static_cast<std::uint32_t>(f.channel_u) << kChannelUShift) |
                   (static_cast<std::uint32_t>(f.channel_v) << kChannelVShift);
        queue.push_back(src.index);
        queue.push_back(src.index + 1);
        out.nodes_.emplace_back();
        out.nodes_.emplace_back();
        next_free += 2;
      }
      ++position;
    }
    out.distributions_.insert(out.distributions_.end(), tree.leaf_distributions.begin(),
                              tree.leaf_distributions.end());
    leaf_base += static_cast<std::uint32_t>(tree.leaf_distributions.size() /
                                            std::max<std::size_t>(1, num_classes));
  }
  return out;
}

namespace {

/// Per-thread buffers of one labelling call.
struct Scratch {
  std::vector<std::int32_t> xs;
  std::vector<std::int32_t> ys;
  std::vector<float> scales;
  std::vector<std::uint32_t> leaves;
  fastlabel::QueueBuffers queues;

  void clear() {
    xs.clear();
    ys.clear();
    scales.clear();
  }
  void add(int x, int y, float depth_m, bool normalized) {
    xs.push_back(x);
    ys.push_back(y);
    scales.push_back(featureScale(depth_m, normalized));
  }
};

}  // namespace

/// The working buffers of one call; they only grow.
struct FastLabeller::Workspace {
  FeatureImage image;
  std::vector<std::uint32_t> color;
  std::vector<fastlabel::DepthCell> depth_cells;
  std::vector<Scratch> scratch;  // one per thread
  /// A recycled output whose buffers the next call writes into.
  ClassProbabilityImage output;
};

/// Idle workspaces, shared by copies of a labeller.
class FastLabeller::Pool {
 public:
  std::unique_ptr<Workspace> take() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!idle_.empty()) {
        std::unique_ptr<Workspace> w = std::move(idle_.back());
        idle_.pop_back();
        if (w->output.probabilities.capacity() == 0 && !outputs_.empty()) {
          w->output = std::move(outputs_.back());
          outputs_.pop_back();
        }
        return w;
      }
    }
    return std::make_unique<Workspace>();
  }
  void give(std::unique_ptr<Workspace> w) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (idle_.size() < kMaxIdleWorkspaces) idle_.push_back(std::move(w));
  }
  void giveOutput(ClassProbabilityImage&& out) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (outputs_.size() < kMaxIdleWorkspaces) outputs_.push_back(std::move(out));
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<Workspace>> idle_;
  std::vector<ClassProbabilityImage> outputs_;
};

FastLabeller::FastLabeller(std::shared_ptr<const RandomForest> forest,
                           std::shared_ptr<const CompiledForest> compiled,
                           FastLabellerOptions options)
    : forest_(std::move(forest)),
      compiled_(std::move(compiled)),
      options_(options),
      pool_(std::make_shared<Pool>()) {}

Result<FastLabeller> FastLabeller::create(std::shared_ptr<const RandomForest> forest,
                                          FastLabellerOptions options) {
  if (forest == nullptr) return invalidArgumentError("fast labeller: no forest given");
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_ASSIGN_OR_RETURN(CompiledForest compiled, CompiledForest::compile(*forest));
  return FastLabeller(std::move(forest),
                      std::make_shared<const CompiledForest>(std::move(compiled)), options);
}

namespace {

/// Returns a pool's workspace when the call ends, whatever path it takes.
template <typename Pool, typename Workspace>
struct Lease {
  Pool& pool;
  std::unique_ptr<Workspace> workspace;
  ~Lease() { pool.give(std::move(workspace)); }
};

}  // namespace

Result<ClassProbabilityImage> FastLabeller::label(const RgbdFrame& frame) const {
  Lease<Pool, Workspace> lease{*pool_, pool_->take()};
  Workspace& w = *lease.workspace;
  SEMMAP_RETURN_IF_ERROR(w.image.assign(frame, forest_->geometrySpec(options_.floor),
                                        resolveThreadCount(options_.threads)));
  ClassProbabilityImage out = std::move(w.output);
  run(w.image, options_, w, out);
  return out;
}

ClassProbabilityImage FastLabeller::label(const FeatureImage& image) const {
  const Status geometry = forest_->checkGeometry(image);
  SEMMAP_CHECK(geometry.isOk()) << geometry.message();
  Lease<Pool, Workspace> lease{*pool_, pool_->take()};
  ClassProbabilityImage out = std::move(lease.workspace->output);
  run(image, options_, *lease.workspace, out);
  return out;
}

Result<ClassProbabilityImage> FastLabeller::label(const FeatureImage& image,
                                                  const FastLabellerOptions& options) const {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_RETURN_IF_ERROR(forest_->checkGeometry(image));
  Lease<Pool, Workspace> lease{*pool_, pool_->take()};
  ClassProbabilityImage out = std::move(lease.workspace->output);
  run(image, options, *lease.workspace, out);
  return out;
}

Result<ClassProbabilityImage> FastLabeller::label(const RgbdFrame& frame,
                                                  const FastLabellerOptions& options) const {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  Lease<Pool, Workspace> lease{*pool_, pool_->take()};
  Workspace& w = *lease.workspace;
  SEMMAP_RETURN_IF_ERROR(w.image.assign(frame, forest_->geometrySpec(options.floor),
                                        resolveThreadCount(options.threads)));
  ClassProbabilityImage out = std::move(w.output);
  run(w.image, options, w, out);
  return out;
}

void FastLabeller::recycle(ClassProbabilityImage&& labelling) const {
  // A Mat whose data another header still shares must not be written again.
  auto unshared = [](cv::Mat& m) {
    if (!m.empty() && m.u != nullptr && m.u->refcount > 1) m.release();
  };
  unshared(labelling.labels);
  unshared(labelling.confidence);
  if (labelling.probabilities.capacity() == 0) return;
  pool_->giveOutput(std::move(labelling));
}

std::string FastLabeller::simdTargetName(SimdPath path) {
  return fastlabel::targetName(path == SimdPath::kBaseline);
}

namespace {

// Calls fn(std::integral_constant<int, C>) for the common class counts 2–8
// (their loops unrolled, the sums kept in registers) and
// fn(integral_constant<int, 0>) for any other count (read at run time).
template <typename Fn>
void withClassCount(int num_classes, Fn&& fn) {
  switch (num_classes) {
    case 2:
      return fn(std::integral_constant<int, 2>{});
    case 3:
      return fn(std::integral_constant<int, 3>{});
    case 4:
      return fn(std::integral_constant<int, 4>{});
    case 5:
      return fn(std::integral_constant<int, 5>{});
    case 6:
      return fn(std::integral_constant<int, 6>{});
    case 7:
      return fn(std::integral_constant<int, 7>{});
    case 8:
      return fn(std::integral_constant<int, 8>{});
    default:
      return fn(std::integral_constant<int, 0>{});
  }
}

// The mean of the leaf distributions, argmax and confidence of the n
// pixels in `s` (leaves found), with the reference's operations and order.
// kClasses = out.num_classes, or 0 to read it at run time.
template <int kClasses>
void writeMeans(const CompiledForest& forest, const Scratch& s, std::size_t n,
                ClassProbabilityImage& out) {
  const int num_trees = forest.numTrees();
  const int num_classes = kClasses > 0 ? kClasses : forest.numClasses();
  const float inv_trees = 1.0f / static_cast<float>(num_trees);
  const float* dist = forest.distributions().data();
  for (std::size_t i = 0; i < n; ++i) {
    const int x = s.xs[i];
    const int y = s.ys[i];
    float* p =
        out.probabilities.data() + (static_cast<std::size_t>(y) * out.width + x) * num_classes;
    for (int t = 0; t < num_trees; ++t) {
      const float* leaf =
          dist +
          static_cast<std::size_t>(s.leaves[static_cast<std::size_t>(t) * n + i]) * num_classes;
      for (int c = 0; c < num_classes; ++c) p[c] += leaf[c];
    }
    int best = 0;
    for (int c = 0; c < num_classes; ++c) {
      p[c] *= inv_trees;
      if (p[c] > p[best]) best = c;
    }
    out.labels.ptr<std::uint16_t>(y)[x] = static_cast<std::uint16_t>(best);
    out.confidence.ptr<float>(y)[x] = p[best];
  }
}

/// Labels the pixels collected in `s` and writes their mean distribution,
/// argmax and confidence, with the reference's operations and order: the
/// leaf distributions summed in tree order from 0, times 1/T.
void labelCollected(const CompiledForest& forest, const fastlabel::FrameView& view, Scratch& s,
                    bool baseline, bool scalar_gather, ClassProbabilityImage& out) {
  const std::size_t n = s.xs.size();
  if (n == 0) return;
  const int num_trees = forest.numTrees();
  const int num_classes = forest.numClasses();
  if (s.leaves.size() < n * static_cast<std::size_t>(num_trees))
    s.leaves.resize(n * static_cast<std::size_t>(num_trees));
  fastlabel::findLeaves(forest, view, s.xs.data(), s.ys.data(), s.scales.data(), n, s.leaves.data(),
                        s.queues, baseline, scalar_gather);
  withClassCount(num_classes,
                 [&](auto classes) { writeMeans<decltype(classes)::value>(forest, s, n, out); });
}

// Stride k > 1, rows [y_begin, y_end): every valid pixel off the grid gets
// the bilinear blend of its up to four grid neighbours that have a
// prediction (weights renormalised); one without any goes to `s`, to be
// labelled directly. kClasses = out.num_classes, or 0 to read it at run time.
template <int kClasses>
void blendRows(const FeatureImage& image, int k, int y_begin, int y_end, bool normalized,
               Scratch& s, ClassProbabilityImage& out) {
  const int w = image.width();
  const int h = image.height();
  const int num_classes = kClasses > 0 ? kClasses : out.num_classes;
  std::vector<float> acc_storage(kClasses > 0 ? 0 : static_cast<std::size_t>(num_classes));
  float acc_fixed[kClasses > 0 ? kClasses : 1];
  float* acc = kClasses > 0 ? acc_fixed : acc_storage.data();
  const float inv_k = 1.0f / static_cast<float>(k);
  for (int y = y_begin; y < y_end; ++y) {
    const int gy0 = y - y % k;
    const int gy1 = gy0 + k < h ? gy0 + k : -1;
    const float fy = gy1 >= 0 ? static_cast<float>(y - gy0) * inv_k : 0.0f;
    const float* depth = image.depth() + static_cast<std::size_t>(y) * w;
    const std::uint16_t* labels0 = out.labels.ptr<std::uint16_t>(gy0);
    const std::uint16_t* labels1 = gy1 >= 0 ? out.labels.ptr<std::uint16_t>(gy1) : nullptr;
    std::uint16_t* labels = out.labels.ptr<std::uint16_t>(y);
    float* confidence = out.confidence.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      if (!(depth[x] > 0.0f)) continue;
      if (y == gy0 && x % k == 0) continue;  // a grid pixel, labelled in phase 1
      const int gx0 = x - x % k;
      const int gx1 = gx0 + k < w ? gx0 + k : -1;
      const float fx = gx1 >= 0 ? static_cast<float>(x - gx0) * inv_k : 0.0f;
      const int nx[4] = {gx0, gx1, gx0, gx1};
      const int ny[4] = {gy0, gy0, gy1, gy1};
      const std::uint16_t* nl[4] = {labels0, labels0, labels1, labels1};
      const float nw[4] = {(1.0f - fx) * (1.0f - fy), fx * (1.0f - fy), (1.0f - fx) * fy, fx * fy};
      for (int c = 0; c < num_classes; ++c) acc[c] = 0.0f;
      float total = 0.0f;
      for (int j = 0; j < 4; ++j) {
        if (nx[j] < 0 || ny[j] < 0 || nw[j] <= 0.0f) continue;
        if (nl[j][nx[j]] == kIgnoreLabel) continue;
        const float* q = out.pixel(nx[j], ny[j]);
        for (int c = 0; c < num_classes; ++c) acc[c] += nw[j] * q[c];
        total += nw[j];
      }
      if (total <= 0.0f) {
        s.add(x, y, depth[x], normalized);
        continue;
      }
      float* p = out.probabilities.data() + (static_cast<std::size_t>(y) * w + x) * num_classes;
      const float inv_total = 1.0f / total;
      int best = 0;
      for (int c = 0; c < num_classes; ++c) {
        p[c] = acc[c] * inv_total;
        if (p[c] > p[best]) best = c;
      }
      labels[x] = static_cast<std::uint16_t>(best);
      confidence[x] = p[best];
    }
  }
}

// Resets rows [y0, y1) of `out` to "no prediction".
void clearRows(ClassProbabilityImage& out, int y0, int y1) {
  const std::size_t row_floats = static_cast<std::size_t>(out.width) * out.num_classes;
  std::fill(out.probabilities.begin() + static_cast<std::ptrdiff_t>(row_floats * y0),
            out.probabilities.begin() + static_cast<std::ptrdiff_t>(row_floats * y1), 0.0f);
  out.labels.rowRange(y0, y1).setTo(cv::Scalar(kIgnoreLabel));
  out.confidence.rowRange(y0, y1).setTo(cv::Scalar(0.0f));
}

}  // namespace

void FastLabeller::run(const FeatureImage& image, const FastLabellerOptions& options,
                       Workspace& workspace, ClassProbabilityImage& out) const {
  const CompiledForest& forest = *compiled_;
  const int w = image.width();
  const int h = image.height();
  const int num_classes = forest.numClasses();
  const bool normalized = forest.depthNormalized();
  const bool baseline = options.simd == SimdPath::kBaseline;
  const bool scalar_gather =
      options.gather == GatherPath::kScalarLoads ||
      (options.gather == GatherPath::kAuto && fastlabel::scalarGatherPreferred());
  // The output's buffers are reused when it was recycled at this size; the
  // rows are cleared by the bands of phase 1, in parallel.
  out.width = w;
  out.height = h;
  out.num_classes = num_classes;
  out.probabilities.resize(static_cast<std::size_t>(w) * h * num_classes);
  out.labels.create(h, w, CV_16UC1);
  out.confidence.create(h, w, CV_32FC1);
  out.prior = forest_->prior();
  if (w == 0 || h == 0) return;

  const int threads = resolveThreadCount(options.threads);
  // Per-frame data of the kernel, only for the feature kinds the forest
  // has: the packed colour (one 32-bit load reads all three Lab channels of
  // a colour-point probe) and the compact depth integral (depth-region
  // probes on the AVX2 scalar-load path).
  const bool pack_color = forest.hasKind(FeatureKind::kColorPoint);
  const bool depth_cells = forest.hasKind(FeatureKind::kDepthRegion) &&
                           fastlabel::usesDepthCells(baseline, scalar_gather);
  std::vector<std::uint32_t>& color = workspace.color;
  if (pack_color) color.resize(static_cast<std::size_t>(w) * h);
  std::vector<fastlabel::DepthCell>& cells = workspace.depth_cells;
  const std::size_t cell_stride = static_cast<std::size_t>(w) + 1;
  if (depth_cells) cells.resize(cell_stride * (static_cast<std::size_t>(h) + 1));
  if (pack_color || depth_cells) {
    parallelFor(
        0, static_cast<std::size_t>(h) + 1, threads,
        [&](std::size_t row, int) {
          if (depth_cells) {
            const IntegralCell* src = image.integral() + row * cell_stride;
            fastlabel::DepthCell* dst = cells.data() + row * cell_stride;
            for (std::size_t x = 0; x < cell_stride; ++x) {
              dst[x].depth_m = src[x].depth_m;
              dst[x].count = src[x].count;
              dst[x].unused = 0;
            }
          }
          if (!pack_color || row == static_cast<std::size_t>(h)) return;
          const std::uint8_t* lab = image.lab() + row * static_cast<std::size_t>(w) * 3;
          std::uint32_t* dst = color.data() + row * static_cast<std::size_t>(w);
          for (int x = 0; x < w; ++x) {
            dst[x] = static_cast<std::uint32_t>(lab[3 * x]) |
                     (static_cast<std::uint32_t>(lab[3 * x + 1]) << 8) |
                     (static_cast<std::uint32_t>(lab[3 * x + 2]) << 16);
          }
        },
        32);
  }
  fastlabel::FrameView view;
  view.width = w;
  view.height = h;
  view.depth = image.depth();
  view.color = pack_color ? color.data() : nullptr;
  view.depth_cells = depth_cells ? cells.data() : nullptr;
  view.integral_u32 = reinterpret_cast<const std::uint32_t*>(image.integral());
  view.integral_f64 = reinterpret_cast<const double*>(image.integral());
  view.image = &image;
  for (int p = 0; p < kNumGeometryPlanes; ++p)
    view.geometry[p] = image.geometry(static_cast<GeometryPlane>(p));

  std::vector<Scratch>& scratch = workspace.scratch;
  if (scratch.size() < static_cast<std::size_t>(threads))
    scratch.resize(static_cast<std::size_t>(threads));
  const int k = options.stride;
  const int band_rows = options.rows_per_band;

  // Phase 1: the grid pixels (all pixels at stride 1), in bands of grid rows.
  const int grid_rows = (h + k - 1) / k;
  const int grid_bands = (grid_rows + band_rows - 1) / band_rows;
  parallelFor(0, static_cast<std::size_t>(grid_bands), threads, [&](std::size_t band, int thread) {
    Scratch& s = scratch[static_cast<std::size_t>(thread)];
    s.clear();
    const int g0 = static_cast<int>(band) * band_rows;
    const int g1 = std::min(grid_rows, g0 + band_rows);
    clearRows(out, g0 * k, std::min(h, g1 * k));
    // Tiles of kTile × kTile grid pixels: neighbouring pixels tend to take
    // the same branches, so the node lists stay spatially compact and their
    // gathers hit fewer cache lines.
    constexpr int kTile = 4;
    const int grid_cols = (w + k - 1) / k;
    for (int gt = g0; gt < g1; gt += kTile) {
      const int gt_end = std::min(g1, gt + kTile);
      for (int c0 = 0; c0 < grid_cols; c0 += kTile) {
        const int c_end = std::min(grid_cols, c0 + kTile);
        for (int g = gt; g < gt_end; ++g) {
          const int y = g * k;
          const float* depth = image.depth() + static_cast<std::size_t>(y) * w;
          for (int c = c0; c < c_end; ++c) {
            const int x = c * k;
            if (depth[x] > 0.0f) s.add(x, y, depth[x], normalized);
          }
        }
      }
    }
    labelCollected(forest, view, s, baseline, scalar_gather, out);
  });
  if (k == 1) return;

  // Phase 2: every other valid pixel blends its (up to) four grid
  // neighbours bilinearly, over those that have a prediction.
  const int bands = (h + band_rows - 1) / band_rows;
  parallelFor(0, static_cast<std::size_t>(bands), threads, [&](std::size_t band, int thread) {
    Scratch& s = scratch[static_cast<std::size_t>(thread)];
    s.clear();
    const int y_begin = static_cast<int>(band) * band_rows;
    const int y_end = std::min(h, y_begin + band_rows);
    withClassCount(num_classes, [&](auto classes) {
      blendRows<decltype(classes)::value>(image, k, y_begin, y_end, normalized, s, out);
    });
    labelCollected(forest, view, s, baseline, scalar_gather, out);
  });
}

}  // namespace semmap
