#pragma once

#include <cstddef>
#include <cstdint>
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
  static constexpr int kDefaultConnectivity = 26;

  /// A voxel belongs to class c when its argmax is c and Bel(c) ≥ this.
  /// In [0, 1].
  float min_belief = kDefaultMinBelief;
  /// Components with fewer voxels are dropped (speckle). ≥ 1.
  int min_voxels = kDefaultMinVoxels;
  /// Voxel adjacency of the 3-D connected components: 6 (faces), 18 (and
  /// edges) or 26 (and corners; the default, since thin walls such as a
  /// mug's sampled at 2 cm touch only along edges and corners).
  int connectivity = kDefaultConnectivity;
  /// Keep at most this many objects (best first); 0 = all.
  std::size_t max_objects = 0;

  Status validate() const;
};

/// One object instance: a 3-D connected component of class-c voxels.
struct MapObject {
  ClassId class_id = 0;
  std::string class_name;
  Eigen::Vector3d centroid_W = Eigen::Vector3d::Zero();  ///< mean of voxel centres, metres
  Eigen::AlignedBox3d box_W;  ///< axis-aligned box of the voxels' cubes (not their centres)
  std::size_t voxel_count = 0;
  double volume_m3 = 0.0;     ///< voxel_count · voxel size³ (observed surface shell, not the solid)
  float mean_belief = 0.0f;   ///< mean Bel(c) over the voxels
  float max_belief = 0.0f;
  /// Ranking score: Σ Bel(c) over the voxels (evidence mass). Ranks large
  /// confident objects above small or doubtful fragments of the same class.
  double score = 0.0;
};

/// The objects of class c, best first (score descending; ties: lower
/// centroid x, then y, z). kInvalidArgument for a class outside the map's
/// table or bad options. Cost: O(voxels of class c · neighbours) via the
/// index's block tables; no full map scan.
Result<std::vector<MapObject>> findObjects(const MapIndex& index, ClassId class_id,
                                           const ObjectQueryOptions& options = {});

/// The normalised class distribution of the voxel containing p_W.
/// kNotFound when that voxel is unknown, unobserved or not occupied.
Result<std::vector<float>> classDistributionAt(const MapIndex& index, const Eigen::Vector3d& p_W);

/// The object of class c (findObjects with `options`) nearest to p_W, by
/// the distance from p_W to the object's closest voxel centre; `distance_m`
/// receives that distance. kNotFound when the map holds no such object.
Result<MapObject> nearestObject(const MapIndex& index, ClassId class_id, const Eigen::Vector3d& p_W,
                                const ObjectQueryOptions& options = {}, double* distance_m = nullptr);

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
