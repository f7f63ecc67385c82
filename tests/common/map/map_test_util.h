#pragma once

#include <string>
#include <vector>

#include <octomap/OcTree.h>

#include "semmap/core/check.h"
#include "semmap/core/class_table.h"
#include "semmap/map/semantic_map.h"

namespace semmap::testing {

/// background, floor, box, mug, ... with distinct colours; n ≤ kMaxMapClasses (32).
inline ClassTable mapTestClasses(int n = 3) {
  static const char* kNames[] = {
      "background", "floor", "box", "mug", "chair", "table", "book", "cup", "c8",  "c9",  "c10",
      "c11",        "c12",   "c13", "c14", "c15",   "c16",   "c17",  "c18", "c19", "c20", "c21",
      "c22",        "c23",   "c24", "c25", "c26",   "c27",   "c28",  "c29", "c30", "c31"};
  static_assert(std::size(kNames) == kMaxMapClasses);
  SEMMAP_CHECK(n >= 1 && n <= kMaxMapClasses);
  std::vector<ClassInfo> classes;
  for (int c = 0; c < n; ++c) {
    classes.push_back(
        {static_cast<ClassId>(c),
         kNames[c],
         {static_cast<std::uint8_t>(40 * c % 256), static_cast<std::uint8_t>(255 - 30 * c),
          static_cast<std::uint8_t>(90 + 10 * c)}});
  }
  auto table = ClassTable::create(classes);
  SEMMAP_CHECK(table.isOk()) << table.status().toString();
  return *table;
}

/// A stock OcTree of the map's resolution: OctoMap's own key arithmetic
/// (coordToKey, keyToCoord) for checking the map's keys against.
inline octomap::OcTree keyProbe(const SemanticMap& map) {
  return octomap::OcTree(map.voxelSizeM());
}

/// One leaf of a map, as OctoMap's leaf iterator gives it.
struct MapLeaf {
  octomap::OcTreeKey key;
  unsigned depth = 16;
  octomap::point3d center;  ///< metres
  const SemanticOcTreeNode* node = nullptr;
};

/// Every leaf of the map (pruned leaves once, at their depth).
inline std::vector<MapLeaf> mapLeaves(const SemanticMap& map) {
  const octomap::OcTree probe = keyProbe(map);
  std::vector<MapLeaf> leaves;
  map.forEachLeaf(
      [&](const octomap::OcTreeKey& key, unsigned depth, const SemanticOcTreeNode& node) {
        leaves.push_back({key, depth, probe.keyToCoord(key, depth), &node});
      });
  return leaves;
}

}  // namespace semmap::testing
