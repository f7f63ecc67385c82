#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"
#include "semmap/forest/feature_image.h"
#include "semmap/forest/forest_labeller.h"
#include "semmap/forest/random_forest.h"

namespace semmap {

/// Which SIMD code path labels. kAuto picks the best instruction set the CPU
/// supports at run time (Highway dynamic dispatch: AVX-512, AVX2, SSE4, …);
/// kBaseline forces the portable baseline build (Highway's static target:
/// SCALAR, one lane, with Highway 1.0 on x86-64 without -m flags) that runs
/// on any CPU of the architecture. Both give bit-identical results.
enum class SimdPath : std::uint8_t { kAuto = 0, kBaseline = 1 };

/// How the SIMD path reads the probes (depth, colour, integral cells) of a
/// vector of pixels: with the CPU's gather instructions or with one scalar
/// load per lane. Both give bit-identical results. kAuto takes scalar loads
/// on AMD CPUs without AVX-512 (Zen 1–3 microcode their gathers: on this
/// project's Zen 1 machines 13 % faster with scalar loads) and the gather
/// instructions elsewhere.
enum class GatherPath : std::uint8_t { kAuto = 0, kHardware = 1, kScalarLoads = 2 };

struct FastLabellerOptions {
  static constexpr int kMaxThreads = 1024;
  /// Beyond 16 px the bilinear upsampling blurs object borders away.
  static constexpr int kMaxStride = 16;

  /// Worker threads (the caller's thread is one of them); 0 = all cores.
  /// The output does not depend on it.
  int threads = 0;
  /// Label every `stride`-th pixel in x and y (from (0, 0)) and give every
  /// other valid-depth pixel the bilinear blend of the labelled grid
  /// neighbours that have a prediction (weights renormalised). A valid pixel
  /// none of whose grid neighbours has a prediction is labelled directly.
  /// stride 1 = every pixel, identical to the reference ForestLabeller.
  int stride = 1;
  /// Image rows (grid rows at stride > 1) per parallel work item: the
  /// pixels of a band are partitioned node by node, so larger bands fill
  /// SIMD vectors better deep in the trees; 32 still gives 15 bands of a
  /// 480-row image to balance over two threads.
  int rows_per_band = 32;
  SimdPath simd = SimdPath::kAuto;
  GatherPath gather = GatherPath::kAuto;
  /// The floor for a forest with height features (the session's; unset:
  /// estimated per frame, see FloorOptions). Unused by other forests.
  FloorOptions floor;

  Status validate() const;
};

/// A random forest compiled into the flat layout the fast labeller walks:
/// all trees in one array of 32-byte nodes, each tree breadth-first (its
/// hot top levels share a few cache lines; children adjacent, right =
/// left + 1), and all leaf distributions in one separate float array.
/// Immutable; thread safe.
class CompiledForest {
 public:
  /// One node. Offsets and extents are packed as 16-bit pairs (x low, y
  /// high) so one 32-bit gather reads both; `meta` holds kind (bits 0–2),
  /// channel_u (3–4), channel_v (5–6) and the leaf flag (bit 8).
  struct alignas(32) Node {
    std::int32_t offset_u = 0;
    std::int32_t offset_v = 0;
    std::uint32_t extent_u = 0;
    std::uint32_t extent_v = 0;
    float threshold = 0.0f;   ///< +inf for leaves (a leaf "steps" onto itself)
    std::uint32_t child = 0;  ///< global index of the left child; a leaf's own index
    std::uint32_t meta = 0;
    std::uint32_t leaf = 0;  ///< global leaf row in distributions() (leaves only)
  };
  static_assert(sizeof(Node) == 32);
  static constexpr std::uint32_t kLeafFlag = 1u << 8;
  static constexpr std::uint32_t kKindMask = 7u;
  static constexpr unsigned kChannelUShift = 3;
  static constexpr unsigned kChannelVShift = 5;

  /// Gather indices are node·8 + field in 32-bit signed lanes.
  static constexpr std::size_t kMaxNodes = (std::size_t{1} << 28) - 1;

  /// Compiles `forest`; kInvalidArgument when its trees hold more than
  /// kMaxNodes nodes in total.
  static Result<CompiledForest> compile(const RandomForest& forest);

  int numTrees() const { return static_cast<int>(roots_.size()); }
  int numClasses() const { return num_classes_; }
  int maxDepth() const { return max_depth_; }
  bool depthNormalized() const { return depth_normalized_; }
  /// Whether some inner node splits on a feature of this kind (the
  /// labeller prepares per-frame data only for the kinds present).
  bool hasKind(FeatureKind kind) const { return (kinds_ >> static_cast<unsigned>(kind)) & 1u; }
  const std::vector<Node>& nodes() const { return nodes_; }
  const std::vector<std::uint32_t>& roots() const { return roots_; }
  /// numClasses() floats per global leaf, the forest's p(c|l) verbatim.
  const std::vector<float>& distributions() const { return distributions_; }

 private:
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> roots_;
  std::vector<float> distributions_;
  int num_classes_ = 0;
  int max_depth_ = 0;
  bool depth_normalized_ = true;
  std::uint32_t kinds_ = 0;  ///< bit k: a node of FeatureKind k exists
};

/// The production soft labeller (SPEC §4): per valid-depth pixel the mean
/// of the leaf distributions over the trees, the argmax (lowest class on
/// ties) and its confidence, bit-identical to the reference ForestLabeller
/// at stride 1 (same float operations in the same order; see
/// docs/labelling.md).
///
/// How it is fast: the per-frame FeatureImage (Lab + 5-channel integral
/// image) is built once and shared by all trees; rows are split into bands
/// over `threads` threads; in a band, the valid-depth pixels at each tree
/// node are evaluated together in SIMD vectors (16 lanes with AVX-512, 8
/// with AVX2) with the node's fields broadcast, and compress-stored into
/// their child's list (node queues, depth first).
///
/// Buffers: a frame needs about 25 MB of buffers at 640×480 (feature
/// image, packed colour, node queues, the output). Fresh ones cost a page
/// fault per 4 KB on every frame (glibc maps blocks this large straight
/// from the kernel and unmaps them on free), which doubled the cost of a
/// frame on a deep forest. So the labeller keeps the working buffers of
/// finished calls in a small pool (at most kMaxIdleWorkspaces, guarded by a
/// mutex) and the next call takes one; recycle() hands an output's buffers
/// back the same way. Memory: about 14 MB per idle workspace at 640×480.
///
/// Thread safety: all methods are const and safe to call concurrently; one
/// instance can be shared by any number of sessions and threads (each call
/// then uses up to `threads` threads of its own). Copies share the pool.
class FastLabeller {
 public:
  /// kInvalidArgument for a null forest or invalid options.
  static Result<FastLabeller> create(std::shared_ptr<const RandomForest> forest,
                                     FastLabellerOptions options = {});

  const RandomForest& forest() const { return *forest_; }
  const std::shared_ptr<const RandomForest>& sharedForest() const { return forest_; }
  const FastLabellerOptions& options() const { return options_; }

  /// kInvalidArgument when the frame lacks colour or depth or they differ
  /// in size (from FeatureImage::create), or the forest has world-frame
  /// features (world normal, height) and the frame has no pose T_W_C. The
  /// geometry planes are computed only when the forest reads them.
  Result<ClassProbabilityImage> label(const RgbdFrame& frame) const;
  /// `image` must hold the forest's geometry planes (checked: a programmer
  /// error otherwise; see RandomForest::geometrySpec()).
  ClassProbabilityImage label(const FeatureImage& image) const;
  /// The same with other options for this call only (e.g. a session's own
  /// stride or thread count); kInvalidArgument when they are invalid or
  /// `image` lacks the forest's geometry planes.
  Result<ClassProbabilityImage> label(const FeatureImage& image,
                                      const FastLabellerOptions& options) const;
  /// From a frame with per-call options: the preprocessing goes into a
  /// pooled FeatureImage (the service's label stage).
  Result<ClassProbabilityImage> label(const RgbdFrame& frame,
                                      const FastLabellerOptions& options) const;

  /// Gives the buffers of a labelling this labeller produced back for a
  /// later call to reuse (its output is written into them). Optional: a
  /// labelling that is simply destroyed costs only fresh buffers next time.
  /// Mats still shared with other headers are not reused.
  void recycle(ClassProbabilityImage&& labelling) const;

  /// Idle working buffers (and as many idle outputs) kept for reuse.
  static constexpr std::size_t kMaxIdleWorkspaces = 4;

  /// Name of the instruction set `path` runs on this CPU (e.g. "AVX3",
  /// "AVX2", "EMU128"), as Highway names its targets.
  static std::string simdTargetName(SimdPath path = SimdPath::kAuto);

 private:
  struct Workspace;
  class Pool;

  FastLabeller(std::shared_ptr<const RandomForest> forest,
               std::shared_ptr<const CompiledForest> compiled, FastLabellerOptions options);

  void run(const FeatureImage& image, const FastLabellerOptions& options, Workspace& workspace,
           ClassProbabilityImage& out) const;

  std::shared_ptr<const RandomForest> forest_;
  std::shared_ptr<const CompiledForest> compiled_;
  FastLabellerOptions options_;
  std::shared_ptr<Pool> pool_;
};

}  // namespace semmap
