#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace semmap {

/// What one frame does to a SemanticMap, computed from the frame alone
/// (SemanticMap::prepareUpdate) and applied to the tree separately
/// (SemanticMap::applyUpdate); integrate() is exactly the two in sequence.
///
/// Why it exists: it is the unit of the session journal. Replaying the
/// journal's updates with applyUpdate onto the map they were prepared for
/// (same options, same class count) restores that map voxel for voxel,
/// with no labeller and no images. applyUpdate reads nothing but this
/// struct and the map's options and tree, and it does only integer and
/// float arithmetic in a fixed order, so a replay is bit-identical to the
/// live integration.
///
/// Compactness (a 640×480 kitchen frame at 2 cm has ~10–40 k distinct
/// voxels): keys are ascending Morton codes, so their deltas are small; the
/// per-voxel evidence is quantised to 16 bits per class and the frame's
/// mean point to 16 bits per axis. A serialiser should delta-code
/// `voxel_morton` and `free_cells`, then compress the columns.
///
/// Invariants (applyUpdate checks them and returns kInvalidArgument when
/// one fails, leaving the map unchanged, so a corrupt journal cannot crash
/// the map):
///  - num_classes equals the map's class count;
///  - log_offset and log_voxel_prior have num_classes finite entries, and
///    log_voxel_prior entries are ≤ 0;
///  - evidence_log_floor is finite and < 0;
///  - voxel_morton is strictly ascending, each code < 2^48 (a 16-level
///    OctoMap key interleaved: bit 3i = x bit i, 3i+1 = y, 3i+2 = z, so the
///    3-bit group at level b is OctoMap's child index there);
///  - voxel_pixels has one entry per voxel, each ≥ 1;
///  - voxel_evidence has num_classes entries per voxel (voxel-major);
///  - voxel_mean has 3 entries per voxel (x, y, z);
///  - free_level ≤ 15, and free_cells is strictly ascending with the low
///    3·free_level bits of every code zero (the Morton code of the cell's
///    first leaf);
///  - under kFullRayCast: free_level is 0 and no free cell is also a
///    surface voxel of the update (occupied wins; prepareUpdate removes
///    them).
/// An update is tied to the options of the map it was prepared for
/// (observation model, evidence cap, occupancy parameters are the map's,
/// not the update's); journal and map travel together.
struct MapFrameUpdate {
  /// How free space is applied (MapOptions::free_space_mode; the values
  /// are FreeSpaceMode's). A journal written before kFullRayCast existed
  /// holds only the first two.
  enum class FreeSpace : std::uint8_t {
    kNone = 0,
    /// Each cell's existing leaves get one miss unless they are surface
    /// voxels of this frame; unknown space stays unknown.
    kClearSeenSurface = 1,
    /// Each cell is one leaf; it gets one miss and is created (free, no
    /// class observations) where the tree has no voxel. A pruned node
    /// coarser than a leaf is split first unless the miss cannot change it
    /// (already at the lower clamp); nodes whose eight children end up
    /// equal are pruned, as OctoMap's non-lazy updateNode does.
    kFullRayCast = 2,
  };

  int num_classes = 0;
  /// What each observation adds besides its log-likelihood, per class:
  /// −log π(c) under the proper rule (π this frame's labeller prior,
  /// normalised), 0 under the thesis rule.
  std::vector<float> log_offset;
  /// log Bel0 of the voxels this frame creates (normalised, floored), and
  /// the reference the evidence cap measures from.
  std::vector<float> log_voxel_prior;
  /// log of MapOptions::min_observation_probability: the lowest evidence
  /// value, and the origin of the evidence quantisation.
  float evidence_log_floor = 0.0f;

  // --- surface voxels, one entry per distinct voxel, ascending Morton -----
  std::vector<std::uint64_t> voxel_morton;
  /// Pixels of this frame that fell into the voxel.
  std::vector<std::uint32_t> voxel_pixels;
  /// Per voxel and class, the mean log-likelihood x(c) of one observation,
  /// quantised: x = evidence_log_floor + q · (−evidence_log_floor / 65535)
  /// (in float). Under ObservationMode::kPerFrameAverage x is the log of the
  /// pixels' mean distribution (floored at the minimum observation
  /// probability), applied as one observation; under kIndependent it is
  /// the mean over the pixels of their floored log probabilities, applied
  /// as voxel_pixels observations. Steps are |log p_min| / 65535 nats
  /// (1.4·10⁻⁴ at the default 10⁻⁴), well below the stored beliefs' 1/1024.
  std::vector<std::uint16_t> voxel_evidence;
  /// Per voxel, the mean of the frame's points inside it along x, y, z as
  /// offsets from the voxel's minimum corner: q stands for (q + 0.5)/65536
  /// voxel.
  std::vector<std::uint16_t> voxel_mean;

  // --- free space ----------------------------------------------------------
  FreeSpace free_space = FreeSpace::kNone;
  /// Cells are 2^free_level leaves wide.
  std::uint8_t free_level = 0;
  /// Morton codes of each distinct cell's first leaf, ascending.
  std::vector<std::uint64_t> free_cells;

  // --- the view (issue 22) -------------------------------------------------
  /// Whether the update records where the camera was: false for updates
  /// decoded from a version-1 journal; applyUpdate then leaves the map's
  /// block views alone.
  bool has_view = false;
  /// Camera centre in the world frame, metres (T_W_C's translation).
  float sensor_origin_W[3] = {0.0f, 0.0f, 0.0f};
  /// The frame's timestamp, seconds (RgbdFrame::timestamp_s).
  double timestamp_s = 0.0;

  std::size_t voxelCount() const { return voxel_morton.size(); }
  /// Removes all entries, keeping the capacity (steady-state integration
  /// allocates nothing).
  void clear();
  /// Heap bytes held (capacity).
  std::size_t memoryBytes() const;
};

}  // namespace semmap
