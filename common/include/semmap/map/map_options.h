#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/status.h"

namespace semmap {

/// How an observation changes a voxel's class beliefs (SPEC §5).
enum class UpdateRule {
  /// log Bel(c) += log p(c|q) − log π(c): the labeller's prior π is divided
  /// out of every observation, so only the map prior Bel0 (applied once, at
  /// voxel creation) acts as a prior. The default.
  kProper,
  /// The thesis's eq. 4.42 taken literally: log Bel(c) += log p(c|q). Counts
  /// π once per observation; kept for comparison.
  kThesis,
};
std::string_view toString(UpdateRule rule);  ///< "proper" / "thesis"
std::optional<UpdateRule> parseUpdateRule(std::string_view text);

/// How the pixels of one frame that fall into one voxel are combined.
enum class ObservationMode {
  /// Every pixel is an independent observation (the thesis): their
  /// log-likelihood ratios add up, then the voxel is normalised and clamped
  /// once per frame.
  kIndependent,
  /// The distributions falling into a voxel in a frame are averaged and
  /// count as one observation. Pixels of one frame in one voxel see the same
  /// surface through the same labeller and are far from independent; this
  /// keeps one frame from saturating a voxel. The default: the views
  /// evaluation (docs/views.md) measured it 2.8 points of mean accuracy
  /// better than kIndependent on the kitchen, 0.8 worse on synthetic data.
  kPerFrameAverage,
};
std::string_view toString(ObservationMode mode);  ///< "independent" / "average"
std::optional<ObservationMode> parseObservationMode(std::string_view text);

/// The prior Bel0 a voxel starts from when MapOptions::map_prior is empty.
enum class VoxelPrior {
  /// Uniform over the classes.
  kUniform,
  /// Under the proper rule: the labeller's prior π (the class frequencies
  /// its posteriors assume, ClassProbabilityImage::prior) of the frame that
  /// creates the voxel, uniform when the frame states none. The proper
  /// rule divides π out of every observation so that it is counted once;
  /// this puts it back that once, so a voxel seen by one frame has the
  /// labeller's own posterior instead of a likelihood that favours rare
  /// classes. The default. Under the thesis rule every observation already
  /// carries π, and the voxel starts uniform.
  kLabeller,
};
std::string_view toString(VoxelPrior prior);  ///< "uniform" / "labeller"
std::optional<VoxelPrior> parseVoxelPrior(std::string_view text);

/// What free space does to the map, and so what a query's "unknown" means.
/// The numbering is that of MapFrameUpdate::FreeSpace and of the map file.
enum class FreeSpaceMode : std::uint8_t {
  /// No free space: voxels only gain occupancy. Every known voxel was seen
  /// as surface; everything else, free or not, is unknown.
  kOff = 0,
  /// Cheap: subsampled rays lower the occupancy of voxels already seen as
  /// surface (so moved objects fade out), and never create voxels. A voxel
  /// that is known and below the threshold is free; space no surface was
  /// ever seen in stays unknown even where rays crossed it, so a planner
  /// must not read unknown as "unobserved".
  kClearSeenSurface = 1,
  /// OctoMap's semantics (insertPointCloud with discretize = true): one ray
  /// per distinct endpoint voxel, from the camera to that voxel's centre;
  /// every voxel it crosses gets one miss and is created in unknown space,
  /// the endpoint voxels one hit (occupied wins within a frame). Free,
  /// occupied and unknown (never crossed by a ray) are all answerable.
  kFullRayCast = 2,
};
std::string_view toString(FreeSpaceMode mode);  ///< "off" / "clear_seen_surface" / "full_ray_cast"
std::optional<FreeSpaceMode> parseFreeSpaceMode(std::string_view text);

/// Every tunable of a SemanticMap. Natural logs ("nats") throughout.
struct MapOptions {
  static constexpr double kDefaultVoxelSizeM = 0.02;
  static constexpr double kMinVoxelSizeM = 0.005;
  static constexpr double kMaxVoxelSizeM = 0.5;
  static constexpr float kDefaultMinRangeM = 0.2f;
  static constexpr float kDefaultMaxRangeM = 4.0f;
  static constexpr int kDefaultEvidenceCap = 3;
  static constexpr int kMaxEvidenceCap = 65535;
  static constexpr int kDefaultFullRayPixelStride = 1;

  /// Leaf edge length. 1–10 cm is the intended range; 5 mm–50 cm accepted.
  double voxel_size_m = kDefaultVoxelSizeM;
  /// Pixels whose depth lies outside [min_range_m, max_range_m] are ignored
  /// (neither labelled nor used for free space).
  float min_range_m = kDefaultMinRangeM;
  float max_range_m = kDefaultMaxRangeM;
  /// Use every pixel_stride-th pixel in x and y for labels (1 = all).
  int pixel_stride = 1;

  UpdateRule update_rule = UpdateRule::kProper;
  ObservationMode observation_mode = ObservationMode::kPerFrameAverage;
  /// Floor on the normalised log beliefs, applied after every update, so a
  /// voxel can still change its mind: from the floor a class needs about
  /// |floor| nats of contrary evidence to win. In [-30, -0.01].
  float log_belief_floor = -10.0f;
  /// Observed probabilities are raised to at least this before the log, so a
  /// single confident-but-wrong pixel cannot push a class to −∞. In (0, 0.1].
  float min_observation_probability = 1e-4f;
  /// The map prior Bel0 applied once per voxel at creation; empty = from
  /// voxel_prior. Otherwise one positive entry per class (normalised by the
  /// map), used for every voxel.
  std::vector<float> map_prior;
  /// Where Bel0 comes from when map_prior is empty. See VoxelPrior.
  VoxelPrior voxel_prior = VoxelPrior::kLabeller;
  /// Correlated evidence: a voxel's class evidence counts as at most this
  /// many independent observations (an observation is one frame under
  /// kPerFrameAverage, one pixel under kIndependent). Up to K observations
  /// the update is the plain Bayesian sum; after n > K the voxel holds
  /// log Bel0 + K · (mean evidence of all n observations), normalised. The
  /// views of a surface are not independent: the forest makes the same
  /// mistake on the same surface from similar viewpoints, and summing 200
  /// such looks turns a systematic 55:45 error into certainty that nothing
  /// can overturn. With the cap a voxel's label follows its average evidence
  /// weighed against the prior, and its belief saturates no higher than K
  /// agreeing looks would make it (docs/views.md "Correlated evidence"
  /// measured it). 0 = no cap (every observation independent, the thesis's
  /// assumption). 0..65535 (the per-voxel observation count saturates
  /// there; beyond it the mean becomes a running average over the last
  /// ~65535 observations).
  int evidence_cap = kDefaultEvidenceCap;

  /// OctoMap's occupancy hit/miss model, kept apart from the class beliefs.
  float prob_hit = 0.7f;
  float prob_miss = 0.4f;
  float clamp_min = 0.12f;
  float clamp_max = 0.97f;
  /// A voxel is reported occupied when its occupancy probability exceeds this.
  float occupancy_threshold = 0.5f;

  /// Free space on or off; free_space_mode says which (FreeSpaceMode).
  /// Either way only occupancy changes (a miss), never the class beliefs.
  bool free_space = false;
  /// Which free space `free_space = true` turns on: kClearSeenSurface (the
  /// default, cheap) or kFullRayCast; kOff is not accepted here (set
  /// free_space = false). activeFreeSpaceMode() is what the map does.
  FreeSpaceMode free_space_mode = FreeSpaceMode::kClearSeenSurface;

  // kClearSeenSurface: cells along rays in front of the measured surface by
  // more than free_space_margin_m are observed empty, so moved objects fade
  // out. Only voxels that already exist are updated: unknown space is never
  // filled with free voxels.
  /// Cast one free-space ray per free_space_pixel_stride² pixels.
  int free_space_pixel_stride = 4;
  /// Free-space cells are 2^free_space_level voxels wide (0 = leaf size);
  /// one cell hit by a ray marks every voxel inside it that was not a
  /// surface hit in the same frame. In 0..4.
  int free_space_level = 1;
  /// Distance in front of the surface that is never cleared, on top of half
  /// a free-space cell's diagonal (which the map adds itself).
  float free_space_margin_m = 0.05f;

  // kFullRayCast: leaf-size cells, no margin (OctoMap's model).
  /// Rays go to the distinct endpoint voxels of every full_ray_pixel_stride-th
  /// pixel in x and y (of the pixels the map fuses): 1 = one ray per
  /// distinct endpoint voxel of the frame, exactly OctoMap's discretised
  /// insertPointCloud; k > 1 casts fewer rays (about 1/k² at close range,
  /// fewer free cells far away). 1..64.
  int full_ray_pixel_stride = kDefaultFullRayPixelStride;

  /// Threads for the per-pixel stage of integrate() (0 = all cores). The
  /// map is bit-identical for every value: threads only compute keys, the
  /// accumulation runs in pixel order. A runtime knob, not saved in files.
  int num_threads = 1;

  /// OK, or kInvalidArgument naming the first offending field and value.
  /// `num_classes` (when > 0) checks map_prior's length.
  Status validate(int num_classes = 0) const;

  /// kOff when free_space is false, else free_space_mode.
  FreeSpaceMode activeFreeSpaceMode() const {
    return free_space ? free_space_mode : FreeSpaceMode::kOff;
  }
};

}  // namespace semmap
