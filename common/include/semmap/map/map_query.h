#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/result.h"
#include "semmap/map/map_index.h"

namespace semmap {

/// Options of the object queries (SPEC §5 "map queries").
struct ObjectQueryOptions {
  static constexpr float kDefaultMinBelief = 0.5f;
  static constexpr int kDefaultMinVoxels = 3;
  static constexpr int kDefaultHaloVoxels = 1;

  /// A voxel belongs to class c when its argmax is c and Bel(c) ≥ this.
  /// In [0, 1].
  float min_belief = kDefaultMinBelief;
  /// Components with fewer voxels are dropped (speckle). ≥ 1.
  int min_voxels = kDefaultMinVoxels;
  /// Voxel adjacency of the 3-D connected components: 6 (faces), 18 (and
  /// edges) or 26 (and corners; the default, since thin walls such as a
  /// mug's sampled at 2 cm touch only along edges and corners).
  int connectivity = 26;
  /// Keep at most this many objects (best first); 0 = all.
  std::size_t max_objects = 0;

  // --- Product features against a noisy per-pixel classifier (docs/views.md
  // "Where is the mug"). All default to off, which is the plain query above.

  /// A voxel counts only when Bel(c) − max_{k≠c} Bel(k) ≥ this, i.e. the
  /// map must prefer c over the runner-up by this much (a voxel at 0.5 mug,
  /// 0.45 table is a coin toss, not a mug). In [0, 1]; 0 = argmax alone.
  float min_margin = 0.0f;
  /// Core/halo grouping when > min_belief: components are seeded only from
  /// "core" voxels with Bel(c) ≥ core_belief and grow (breadth first,
  /// nearest core wins) at most halo_voxels steps into the weaker member
  /// voxels; weaker voxels farther from every core are dropped, and two
  /// cores joined only through weak voxels stay two objects. Keeps an
  /// object's own blurred rim but not the doubtful voxels that connect it
  /// to its support or to another object. 0 = off (every member seeds).
  /// In [0, 1].
  float core_belief = 0.0f;
  /// Steps (voxel neighbourhoods of `connectivity`) a core grows into weaker
  /// voxels. ≥ 0; only used with core_belief.
  int halo_voxels = kDefaultHaloVoxels;
  /// Size prior, metres: objects whose largest box side (box_W, voxel
  /// cubes) is below min_extent_m or above max_extent_m are dropped (a
  /// 0.6 m slab is not a mug). Applied after grouping, so a real object is
  /// judged by its own size once core/halo has split it from its
  /// neighbours. 0 = no bound. max_extent_m, when set, must be ≥ min_extent_m.
  double min_extent_m = 0.0;
  double max_extent_m = 0.0;
  /// Shape prior, metres: objects whose thinnest principal extent
  /// (MapObject::principal_extents_m.z()) is below this are dropped. A mug,
  /// a bottle or a box has volume; a patch of mislabelled table or wall is a
  /// surface one or two voxels thick, whatever its orientation in the map.
  /// 0 = off.
  double min_thickness_m = 0.0;

  // --- Instances, not blobs (issue 22; docs/views.md "Instances"). Both
  // off by default.
  /// Belief-valley split (persistence clustering): voxels join in order of
  /// falling belief, each to the neighbouring group with the highest peak;
  /// two groups that meet stay apart when the lower one's peak rises more
  /// than split_valley above the meeting voxel, in logit units of Bel(c)
  /// (log(b / (1 − b)), clamped to ±10); and a group keeps only the voxels
  /// within split_valley of its peak. Separates two objects joined through
  /// doubtful voxels, and a mug from the smeared mug label on the table it
  /// stands on, without a fixed core threshold: the threshold is relative
  /// to each object's own peak. 0 = off. ≥ 0; not combined with
  /// core_belief (core/halo wins).
  float split_valley = 0.0f;
  /// Geometric split: an object whose largest principal extent exceeds
  /// this is cut in two by 2-means on its voxel centres (started from the
  /// two halves along that axis), and each part again while it is longer:
  /// two touching mugs of equal belief have no valley, but together they
  /// are twice a mug. Give the class's size with a margin (e.g. 1.5 × the
  /// calibration's class extent). 0 = off. ≥ 0.
  double split_extent_m = 0.0;

  Status validate() const;
};

/// One object instance: a 3-D connected component of class-c voxels.
struct MapObject {
  ClassId class_id = 0;
  std::string class_name;
  Eigen::Vector3d centroid_W = Eigen::Vector3d::Zero();  ///< mean of voxel centres, metres
  Eigen::AlignedBox3d box_W;  ///< axis-aligned box of the voxels' cubes (not their centres)
  std::size_t voxel_count = 0;
  double volume_m3 = 0.0;  ///< voxel_count · voxel size³ (observed surface shell, not the solid)
  float mean_belief = 0.0f;  ///< mean Bel(c) over the voxels
  float max_belief = 0.0f;
  /// Ranking score: Σ Bel(c) over the voxels (evidence mass). Ranks large
  /// confident objects above small or doubtful fragments of the same class.
  double score = 0.0;
  /// Mean of Bel(c) − max_{k≠c} Bel(k) over the voxels.
  float mean_margin = 0.0f;
  /// Σ of the voxels' observation counts (frames under the per-frame average
  /// model, pixels under the independent one; see SemanticOcTreeNode).
  std::uint64_t observations = 0;
  /// Extents along the three principal axes (covariance eigenvectors) of
  /// the voxel centres, each the spread of the centres plus one voxel,
  /// sorted largest first: rotation invariant, unlike box_W. For a shape
  /// with equal variances (a square, a cube) the axes are arbitrary and an
  /// extent lies between the side and the diagonal.
  Eigen::Vector3d principal_extents_m = Eigen::Vector3d::Zero();
  /// The most observations of any one of its voxels: under the per-frame
  /// average model, how many frames saw its most-seen voxel (a lower bound
  /// of the views that support the object).
  std::uint32_t max_voxel_observations = 0;
  // --- views (from the map's per-block records, SemanticMap::blockViews;
  // all zero for maps without them: format < 6, version-1 journals) ------
  /// Frames that saw the object: the most views of any 8×8×8 block its
  /// voxels lie in (a lower bound of the frames that saw any part of it).
  std::uint32_t views = 0;
  /// Angular spread of the viewing directions, degrees: the angle whose
  /// cosine is the length of the mean unit view vector over its blocks'
  /// views (0 = all from one direction; 90 = from opposite sides evenly).
  float view_spread_deg = 0.0f;
  /// Mean camera-to-block distance over those views, metres.
  float mean_range_m = 0.0f;
  /// When it was last seen: the map's frame sequence number
  /// (SemanticMap::framesFused() after that frame) and that frame's
  /// timestamp, seconds; 0 when unknown.
  std::uint64_t last_seen_sequence = 0;
  double last_seen_time_s = 0.0;
  /// Fraction of its voxels with a face neighbour the map knows to be free
  /// (a ray crossed it): surface seen with empty space in front of it, as a
  /// real object's is. Only a full_ray_cast map knows free space
  /// (FreeSpaceMode); 0 for every other mode.
  float free_front_fraction = 0.0f;
  /// The calibrated probability that this is a true instance of the class
  /// (ObjectCalibration, rankByConfidence); unset without a calibration.
  std::optional<float> confidence;
};

/// The objects of class c, best first (score descending; ties: lower
/// centroid x, then y, z). kInvalidArgument for a class outside the map's
/// table or bad options. Cost: O(voxels of class c · neighbours) via the
/// index's block tables; no full map scan.
Result<std::vector<MapObject>> findObjects(const MapIndex& index, ClassId class_id,
                                           const ObjectQueryOptions& options = {});

/// findObjects() that also returns, per object in the same order, its
/// voxels as indices into index.voxels() (ascending). `object_voxels` must
/// not be null; it is overwritten.
Result<std::vector<MapObject>> findObjects(const MapIndex& index, ClassId class_id,
                                           const ObjectQueryOptions& options,
                                           std::vector<std::vector<std::uint32_t>>* object_voxels);

/// The normalised class distribution of the voxel containing p_W.
/// kNotFound when that voxel is unknown, unobserved or not occupied.
Result<std::vector<float>> classDistributionAt(const MapIndex& index, const Eigen::Vector3d& p_W);

/// The object of class c (findObjects with `options`) nearest to p_W, by
/// the distance from p_W to the object's closest voxel centre; `distance_m`
/// receives that distance. kNotFound when the map holds no such object.
Result<MapObject> nearestObject(const MapIndex& index, ClassId class_id, const Eigen::Vector3d& p_W,
                                const ObjectQueryOptions& options = {},
                                double* distance_m = nullptr);

/// Voxels per argmax class whose centre lies inside a world box.
struct ClassHistogram {
  std::vector<std::size_t> voxels;  ///< per class, voxels with argmax c and belief ≥ min_belief
  std::vector<double> belief_mass;  ///< per class, Σ Bel(argmax) of those voxels
  std::size_t total = 0;            ///< Σ voxels
};

/// kInvalidArgument for an empty or non-finite box or min_belief outside
/// [0, 1]. Visits only the index blocks overlapping the box.
Result<ClassHistogram> classHistogram(const MapIndex& index, const Eigen::AlignedBox3d& box_W,
                                      float min_belief = 0.0f);

}  // namespace semmap
