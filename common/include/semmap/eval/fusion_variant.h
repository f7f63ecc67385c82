#pragma once

// Map variants of the 3D evaluation (SPEC §6, thesis Tables 5.1-5.6): one
// fusion configuration (update rule × observation model × evidence cap ×
// voxel prior) with the pose noise its frames are fused under. Parsed from
// the text `semmap eval3d --variants` takes. Thread safe (value types and
// pure functions).

#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/eval/pose_noise.h"
#include "semmap/map/map_options.h"

namespace semmap {

/// One map configuration evaluated against the same 2D labels. Unset parts
/// take the MapOptions defaults.
struct FusionVariant {
  std::string name;  ///< the text it was parsed from
  UpdateRule rule = UpdateRule::kProper;
  ObservationMode model = ObservationMode::kPerFrameAverage;
  int evidence_cap = MapOptions::kDefaultEvidenceCap;
  VoxelPrior voxel_prior = MapOptions{}.voxel_prior;
  PoseNoise pose_noise;

  /// `base` with this variant's fusion settings (rule, model, cap, prior);
  /// the rest (voxel size, range, free space) stays as given.
  MapOptions applyTo(MapOptions base) const;
};

/// The grammar, for help texts and errors.
inline constexpr const char* kFusionVariantForm =
    "rule:model[:mm:deg][:cap=K][:prior=uniform|labeller]";

/// "rule:model[:mm:deg][:cap=K][:prior=P]", e.g. "proper:average",
/// "thesis:independent:5:1" (5 mm, 1 degree of pose noise) or
/// "proper:average:cap=0:prior=uniform" (the map before the evidence cap).
/// The cap is range-checked by MapOptions::validate when the map is made;
/// pose noise must lie in [0, 1000] mm × [0, 90] deg. Errors are
/// INVALID_ARGUMENT and name `--variants`.
Result<FusionVariant> parseFusionVariant(const std::string& text);

/// A comma-separated list of variants (blanks around each are trimmed); at
/// least one.
Result<std::vector<FusionVariant>> parseFusionVariants(std::string_view list);

}  // namespace semmap
