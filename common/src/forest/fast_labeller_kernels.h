#pragma once

// Internal to the forest library: the SIMD tree walk of FastLabeller,
// compiled once per instruction set by Highway (fast_labeller_kernels.cpp)
// and chosen at run time.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "semmap/forest/fast_labeller.h"
#include "semmap/forest/feature_image.h"

namespace semmap::fastlabel {

/// One cell of the labeller's compact depth integral: the depth sum and
/// valid count of an IntegralCell (the same values) in 16 aligned bytes,
/// so one load reads both and never straddles a cache line, and a line
/// holds 4 cells instead of 2.7. Built per frame when the kernel reads it
/// (usesDepthCells).
struct alignas(16) DepthCell {
  double depth_m;
  std::uint32_t count;
  std::uint32_t unused;
};
static_assert(sizeof(DepthCell) == 16);

/// Read-only views of one frame's preprocessing, shared by all trees and
/// threads.
struct FrameView {
  int width = 0;
  int height = 0;
  const float* depth = nullptr;                 ///< FeatureImage::depth(), 0 = invalid
  const std::uint32_t* color = nullptr;         ///< per pixel L | a << 8 | b << 16
  const std::uint32_t* integral_u32 = nullptr;  ///< IntegralCell array as 6 words per cell
  const double* integral_f64 = nullptr;    ///< the same as 3 doubles per cell ([0] = depth sum)
  const DepthCell* depth_cells = nullptr;  ///< the integral's depth and count (usesDepthCells)
  const FeatureImage* image = nullptr;     ///< for the rare lanes the SIMD path hands back
  /// FeatureImage::geometry() per GeometryPlane (nullptr when absent).
  const float* geometry[kNumGeometryPlanes] = {};
};

/// The node-queue arrays of findLeaves, kept by the caller so that a
/// thread labelling frame after frame reuses them (they only grow).
struct QueueBuffers {
  std::vector<std::int32_t> ints;
  std::vector<float> floats;
};

/// For the n query pixels (xs[i], ys[i]) with valid depth and feature
/// scale scales[i], writes the global leaf row reached in tree t to
/// leaves[t·n + i]. `baseline` forces Highway's static (portable) target.
/// `scalar_gather` reads the probes with scalar loads instead of gather
/// instructions (identical values): AMD's Zen 1–3 microcode vpgatherdd
/// (Zen 1: about one 8-lane gather per 20 cycles), so there scalar loads
/// are faster.
void findLeaves(const CompiledForest& forest, const FrameView& frame, const std::int32_t* xs,
                const std::int32_t* ys, const float* scales, std::size_t n, std::uint32_t* leaves,
                QueueBuffers& queues, bool baseline, bool scalar_gather);

/// Whether findLeaves with these flags reads FrameView::depth_cells for
/// the depth-region probes (the AVX2 scalar-load path) on this CPU.
bool usesDepthCells(bool baseline, bool scalar_gather);

/// Whether scalar loads beat the gather instructions of the target
/// findLeaves runs on here: AMD CPUs without AVX-512 (Zen 1–3).
bool scalarGatherPreferred();

/// Highway's name of the target findLeaves runs on.
std::string targetName(bool baseline);

}  // namespace semmap::fastlabel
