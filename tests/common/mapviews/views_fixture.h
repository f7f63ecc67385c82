#pragma once

// A noise-free synthetic scene fused into a map once per test binary, from
// ground-truth labels turned soft, shared by the view, query and export
// tests.

#include <optional>
#include <vector>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/map/map_index.h"
#include "semmap/map/semantic_map.h"
#include "semmap/synth/sequence.h"

namespace semmap::testing {

struct FusedScene {
  synth::SyntheticSequence sequence;
  std::vector<RgbdFrame> frames;
  SemanticMap map;
  std::optional<MapIndex> index;  ///< built from `map` after it reached its final place
};

/// 160×120 exact-depth orbit of 24 frames around a 6-object table, fused at
/// 2 cm with p(true class) = 0.8. Built on first use.
const FusedScene& fusedScene();

/// The same scene and orbit at 320×240 (the rendering tests' resolution:
/// at 160×120 a 2 cm voxel is under 2 pixels wide, which hides splat
/// errors). Built on first use.
const FusedScene& fusedRenderScene();

/// Ground-truth labels of a frame as a soft distribution image.
ClassProbabilityImage softTruth(const RgbdFrame& frame, int num_classes, float p_true);

}  // namespace semmap::testing
