#pragma once

/// @file
/// The engine's one label→fuse path, called by every front end (the
/// server's sessions, `semmap eval3d`, `semmap map fuse`). Anchor: nvblox's
/// Mapper, which owns the integrators of a map.

#include <memory>

#include "semmap/camera/class_probability_image.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/map/semantic_map.h"

namespace semmap {

/// Owns one SemanticMap and labels frames for it with a shared FastLabeller,
/// in two stages with separate state, so that the label stage of frame N+1
/// can run while the fuse stage of frame N does:
///
///   label(frame)            -> ClassProbabilityImage (reads the labeller only)
///   fuse(frame, labelling)  -> the map takes the labelling in (SPEC §5)
///
/// The labelling is the labeller's output as it is (argmax, confidence and
/// the forest's prior included), so a front end may also encode it for a
/// client without a conversion.
///
/// Threads: label() is const and touches no map state; it may run from any
/// number of threads, also while fuse() runs. fuse() and map() mutate the
/// map: one caller at a time, and no reader of map() meanwhile (the owner
/// serialises, e.g. the server's per-session lock). Move-only, as the map.
class Mapper {
 public:
  /// `labeller` may be null: the mapper then fuses labellings made
  /// elsewhere (ground truth, another labeller) and label() fails. A
  /// labeller whose forest's classes differ from the map's is a programmer
  /// error (checked): callers compare class tables from input first.
  explicit Mapper(SemanticMap map, std::shared_ptr<const FastLabeller> labeller = nullptr);

  Mapper(Mapper&&) noexcept = default;
  Mapper& operator=(Mapper&&) noexcept = default;
  Mapper(const Mapper&) = delete;
  Mapper& operator=(const Mapper&) = delete;

  /// Stage 1 with the labeller's own options. kFailedPrecondition without a
  /// labeller; kInvalidArgument when the frame lacks colour or depth.
  Result<ClassProbabilityImage> label(const RgbdFrame& frame) const;
  /// The same with other options for this call only (a session's stride,
  /// a caller's share of threads); kInvalidArgument when they are invalid.
  Result<ClassProbabilityImage> label(const RgbdFrame& frame,
                                      const FastLabellerOptions& options) const;

  /// Gives a labelling this mapper's label() made back to the labeller's
  /// pool once the caller is done with it (fused and encoded), so the next
  /// frame writes into its buffers instead of faulting in 10 MB of fresh
  /// pages. Optional; safe from any thread. Without a labeller it only
  /// drops the labelling.
  void recycle(ClassProbabilityImage&& labelling) const;
  /// Stage 2: SemanticMap::integrate with its contract (the frame needs
  /// depth_m, camera and T_W_C; errors leave the map unchanged).
  Status fuse(const RgbdFrame& frame, const ClassProbabilityImage& labelling,
              IntegrationStats* stats = nullptr);

  /// Null when the mapper only fuses.
  const FastLabeller* labeller() const { return labeller_.get(); }
  const SemanticMap& map() const { return map_; }
  /// For loading, clearing or saving by the owner; not during fuse().
  SemanticMap& map() { return map_; }

 private:
  SemanticMap map_;
  std::shared_ptr<const FastLabeller> labeller_;
};

}  // namespace semmap
