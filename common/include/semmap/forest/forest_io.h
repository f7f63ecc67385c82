#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/forest/random_forest.h"

namespace semmap {

/// The model file format (little-endian, version kForestFormatVersion):
///
///   "SMFOREST"        8-byte magic
///   u32 version       kForestFormatVersion
///   u64 payload_size  bytes that follow before the checksum
///   payload           see forest_io.cpp: class table, π, FeatureParams,
///                     TreeTrainingParams, TrainingStats, the trees
///   u64 checksum      FNV-1a 64 over the payload
///
/// Version 2 (issue 21) leaves the training time out, so two trainings
/// with the same data, options and seed write byte-identical files
/// (`cmp` checks determinism); version 1 files, which carry it after the
/// sample count, still load (TrainingStats::training_time_s from the file;
/// a version 2 file loads it as NaN: not recorded).
///
/// Version 3 (issue 23) adds the geometric feature kinds 4–7 and the
/// feature families' bits 4–32, and stores the normal options
/// (FeatureParams::normals) after max_region. Version 1 and 2 files, whose
/// nodes hold only kinds 0–3, load with the default normal options and
/// label exactly as before.
///
/// Every count is bounded before anything is allocated (classes ≤
/// kMaxClasses, trees ≤ TreeTrainingParams::kMaxTrees, nodes ≤
/// RandomForest::kMaxNodesPerTree and ≤ the bytes left), and the decoded
/// forest goes through RandomForest::create(), so hostile files end in a
/// Status, never in a crash, a huge allocation or a loop.
inline constexpr std::uint32_t kForestFormatVersion = 3;
/// The oldest version deserializeForest reads.
inline constexpr std::uint32_t kOldestForestFormatVersion = 1;

/// Serialises a forest to bytes / a file. Exact: load(save(f)) == f.
std::vector<std::uint8_t> serializeForest(const RandomForest& forest);
Status saveForest(const RandomForest& forest, const std::string& path);

/// Parses bytes (`source` names them in messages). kDataLoss for truncated
/// or corrupted data (bad magic, checksum, sizes), kInvalidArgument for an
/// unsupported version or a payload that decodes but is not a valid forest.
Result<RandomForest> deserializeForest(const std::vector<std::uint8_t>& bytes,
                                       const std::string& source = "model");
/// Reads a model file; kNotFound when it cannot be opened.
Result<std::shared_ptr<const RandomForest>> loadForest(const std::string& path);

}  // namespace semmap
