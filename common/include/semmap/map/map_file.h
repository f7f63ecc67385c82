#pragma once

/// @file
/// A map in each of the file formats it can be handed out in (ExportMap,
/// `semmap map export`), written to any std::ostream:
///
///   smap         the engine's own file (SemanticMap::serialize; loads back fully)
///   ot           OctoMap ColorOcTree .ot of the occupied voxels, coloured by
///                their argmax class (octovis and any program linking stock
///                liboctomap open it with AbstractOcTree::read)
///   bt           OctoMap binary .bt of the occupied voxels (OcTree::readBinary)
///   semantic-ot  OctoMap .ot of the full semantic tree (SemanticOcTree8_v2 for
///                a 5-class map: the node size's type; per-class beliefs;
///                only programs that link the semmap map library can read it:
///                stock OctoMap refuses the unknown tree type)
///   ply          the voxels as a coloured point cloud with per-class
///                probabilities (plyBytes)
///   npz          the voxels as NumPy arrays with per-class probabilities
///                (voxelArraysNpzBytes; numpy.load reads it)
///   json         the objects of every non-background class, best first
///   png          the top-down picture with those objects drawn
///
/// smap, ot, bt and semantic-ot need only the map; ply, npz, json and png
/// are drawn from a MapIndex. Thread safety is the caller's: the map (or index) must not
/// change while it is written.

#include <optional>
#include <ostream>
#include <string>
#include <string_view>

#include "semmap/core/status.h"
#include "semmap/map/map_index.h"
#include "semmap/map/semantic_map.h"

namespace semmap {

enum class MapFileFormat {
  kSmap,
  kColorOctomap,     ///< "ot"
  kBinaryOctomap,    ///< "bt"
  kSemanticOctomap,  ///< "semantic-ot"
  kPly,
  kVoxelArraysNpz,  ///< "npz"
  kObjectsJson,
  kTopDownPng,
};

/// Every format, in the order above (help texts, error messages).
inline constexpr MapFileFormat kAllMapFileFormats[] = {
    MapFileFormat::kSmap,          MapFileFormat::kColorOctomap,
    MapFileFormat::kBinaryOctomap, MapFileFormat::kSemanticOctomap,
    MapFileFormat::kPly,           MapFileFormat::kVoxelArraysNpz,
    MapFileFormat::kObjectsJson,   MapFileFormat::kTopDownPng};

/// "smap", "ot", "bt", "semantic-ot", "ply", "npz", "json", "png"; nullopt
/// for anything else.
std::optional<MapFileFormat> parseMapFileFormat(std::string_view name);
/// The name parseMapFileFormat accepts.
std::string_view toString(MapFileFormat format);
/// The names of every format joined by ", " (for help and error texts).
std::string mapFileFormatList();
/// ply, npz, json and png are drawn from a MapIndex.
bool needsIndex(MapFileFormat format);

/// smap, ot, bt or semantic-ot; kInvalidArgument for the formats that need an index,
/// kInternal when writing fails.
Status writeMapFile(const SemanticMap& map, MapFileFormat format, std::ostream& out);
/// Any format (smap, ot, bt and semantic-ot from the index's map).
Status writeMapFile(const MapIndex& index, MapFileFormat format, std::ostream& out);

}  // namespace semmap
