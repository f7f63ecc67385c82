#pragma once

// Ground-truth objects as a list of named centroids, for comparing a map
// query's answers with the truth (semmap query --truth / --truth-data):
// read from an objects CSV (the synthetic generator's objects.csv), or
// derived from labelled, posed frames for data without an object list
// (the 7-Scenes kitchen). Errors name the option the input came from
// (--truth, --truth-data), as the CLI prints them.
//
// Units: metres, world frame W. Thread safe (pure functions).

#include <cstddef>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/result.h"
#include "semmap/datasets/frame_source.h"

namespace semmap {

/// One true object of a list.
struct ListedTruthObject {
  std::string id;          ///< the CSV's instance column, else its 1-based row
  std::string class_name;  ///< compared case-insensitively
  Eigen::Vector3d centroid_W = Eigen::Vector3d::Zero();
};

/// A CSV whose header names at least `class`, `cx`, `cy`, `cz` (and
/// optionally `instance`), in any order; blank lines are skipped.
Result<std::vector<ListedTruthObject>> readTruthObjectsCsv(const std::string& path);

/// How truthObjectsFromLabels clusters the labelled pixels.
struct LabelTruthOptions {
  double cell_m = 0.04;  ///< truth grid cell, metres
  int stride = 4;        ///< every stride-th pixel along both axes
  int min_frames = 3;    ///< a cell counts when seen in this many frames
  int count = 2;         ///< the `count` largest clusters are the objects; ≥ 1
};

/// The true objects of class `class_name` in labelled, posed frames: a
/// TruthObjectAccumulator without instances (26-connected components of the
/// class's cells), the `options.count` largest, with ids L1, L2, ...
/// Every source must have labels and the class.
Result<std::vector<ListedTruthObject>> truthObjectsFromLabels(
    const std::vector<std::unique_ptr<FrameSource>>& sources, const std::string& class_name,
    const LabelTruthOptions& options);

/// The listed object of class `class_name` nearest `centroid_W` and its
/// distance; {nullptr, +inf} when the list has none of that class.
std::pair<const ListedTruthObject*, double> nearestListedTruth(
    const std::vector<ListedTruthObject>& truth, std::string_view class_name,
    const Eigen::Vector3d& centroid_W);

}  // namespace semmap
