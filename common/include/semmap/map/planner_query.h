#pragma once

#include <cstdint>
#include <string_view>

#include <Eigen/Geometry>

#include "semmap/core/result.h"
#include "semmap/map/map_options.h"
#include "semmap/map/semantic_map.h"

namespace semmap {

/// A motion planner's questions to the map (issue 15): the state of a
/// point, the cell counts in a box, and the first occupied voxel along a
/// ray (what OctoMap's castRay offers).
///
/// Cells are the map's leaf-size voxels. A cell is occupied when its voxel's
/// occupancy probability exceeds the map's occupancy_threshold, free when
/// its voxel exists below it, and unknown when the tree has no voxel there.
/// What "unknown" means depends on the map's free-space mode, which every
/// answer carries:
///  - FreeSpaceMode::kFullRayCast: unknown is space no ray has crossed;
///    free and unknown are both meaningful (OctoMap's semantics).
///  - kClearSeenSurface: only voxels once seen as surface exist, so free
///    means "was surface, has been seen through since", and unknown covers
///    all other space, observed empty or not: never plan through unknown
///    space of such a map as if it were free.
///  - kOff: voxels only gain occupancy; known voxels are occupied.
///
/// Thread safety: const reads of the map; safe concurrently with other
/// reads, not with integration (SemanticMap's contract).

enum class CellState : std::uint8_t { kUnknown = 0, kFree = 1, kOccupied = 2 };
std::string_view toString(CellState state);  ///< "unknown" / "free" / "occupied"

struct PointState {
  CellState state = CellState::kUnknown;
  /// The voxel's occupancy probability; 0.5 (the prior of the hit/miss
  /// model) when unknown.
  float occupancy_probability = 0.5f;
  /// The map's free-space mode: how to read `state` (see above).
  FreeSpaceMode free_space_mode = FreeSpaceMode::kOff;
  /// Centre and edge of the node that answered: a pruned node stands for
  /// 8^k leaf cells with one payload and is larger than a voxel; for an
  /// unknown point, the leaf cell containing it.
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  double size_m = 0.0;
  /// Whether the voxel has class observations (voxels only crossed by rays
  /// have none); then `label` is its most probable class and
  /// `label_probability` that class's belief, else label = -1.
  bool has_observations = false;
  int label = -1;
  float label_probability = 0.0f;
};

/// The state of the cell containing p_W. kInvalidArgument for a non-finite
/// point or one outside the map's addressable cube (±2^15 voxels).
Result<PointState> queryPoint(const SemanticMap& map, const Eigen::Vector3d& p_W);

struct BoxCellCounts {
  /// Leaf-size cells whose centres lie in the box (bounds inclusive),
  /// clipped to the map's addressable cube; occupied + free + unknown =
  /// total.
  std::uint64_t total = 0;
  std::uint64_t occupied = 0;
  std::uint64_t free = 0;
  std::uint64_t unknown = 0;
  double cell_volume_m3 = 0.0;  ///< voxel_size_m³
  FreeSpaceMode free_space_mode = FreeSpaceMode::kOff;
};

/// Counts the cells of a world box by state. kInvalidArgument for a
/// non-finite or empty (min > max on an axis) box. Cost: the tree nodes
/// overlapping the box (a pruned node counts all its cells at once), not
/// the box's volume.
Result<BoxCellCounts> countCellsInBox(const SemanticMap& map, const Eigen::AlignedBox3d& box_W);

struct RayCastOptions {
  static constexpr double kDefaultMaxRangeM = 10.0;
  static constexpr double kMaxMaxRangeM = 1000.0;
  /// The ray stops there without a hit. In (0, 1000] metres.
  double max_range_m = kDefaultMaxRangeM;
  /// Whether an unknown cell ends the ray (OctoMap castRay's default,
  /// ignoreUnknownCells = false): the safe choice for a planner in a
  /// kFullRayCast map. In a kClearSeenSurface or kOff map almost all space is
  /// unknown, so a caller who wants the first surface sets this false.
  bool unknown_stops = true;
  Status validate() const;
};

enum class RayOutcome : std::uint8_t {
  kOccupied = 0,  ///< reached an occupied cell
  kUnknown = 1,   ///< reached an unknown cell (only with unknown_stops)
  kMaxRange = 2,  ///< travelled max_range_m through free (or ignored unknown) cells
  kLeftMap = 3,   ///< left the addressable cube first
};
std::string_view toString(
    RayOutcome outcome);  ///< "occupied" / "unknown" / "max_range" / "left_map"

struct RayCastResult {
  RayOutcome outcome = RayOutcome::kMaxRange;
  /// Distance along the ray where it enters the cell that stopped it (0
  /// when the origin's own cell did), or the distance travelled.
  double distance_m = 0.0;
  /// origin + distance · direction (unit).
  Eigen::Vector3d end_W = Eigen::Vector3d::Zero();
  /// Centre of the cell that stopped the ray (kOccupied, kUnknown).
  Eigen::Vector3d cell_center_W = Eigen::Vector3d::Zero();
  /// Occupancy probability of that cell (0.5 when unknown).
  float occupancy_probability = 0.5f;
  std::uint32_t cells_traversed = 0;  ///< cells visited, the stopping one included
  FreeSpaceMode free_space_mode = FreeSpaceMode::kOff;
};

/// Walks the leaf cells from origin_W along direction_W (any length > 0;
/// normalised here) with a 3-D DDA, the origin's cell first, and stops at
/// the first occupied cell (or unknown, with unknown_stops), at
/// max_range_m, or at the border of the map. kInvalidArgument for a
/// non-finite origin or direction, a zero direction, an origin outside the
/// map, or bad options. Cost: one tree search per cell
/// (max_range / voxel size · √3 cells at most).
Result<RayCastResult> castRay(const SemanticMap& map, const Eigen::Vector3d& origin_W,
                              const Eigen::Vector3d& direction_W,
                              const RayCastOptions& options = {});

}  // namespace semmap
