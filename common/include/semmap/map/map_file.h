#pragma once

/// @file
/// A map in each of the file formats it can be handed out in (ExportMap,
/// `semmap map export`), written to any std::ostream:
///
///   smap  the engine's own file (SemanticMap::serialize; loads back fully)
///   ot    OctoMap .ot of the SemanticOcTree (octovis and OctoMap tools)
///   ply   the voxels as a coloured point cloud (plyBytes)
///   json  the objects of every non-background class, best first
///   png   the top-down picture with those objects drawn
///
/// smap and ot need only the map; ply, json and png are drawn from a
/// MapIndex. Thread safety is the caller's: the map (or index) must not
/// change while it is written.

#include <optional>
#include <ostream>
#include <string_view>

#include "semmap/core/status.h"
#include "semmap/map/map_index.h"
#include "semmap/map/semantic_map.h"

namespace semmap {

enum class MapFileFormat { kSmap, kOctomap, kPly, kObjectsJson, kTopDownPng };

/// "smap", "ot", "ply", "json", "png"; nullopt for anything else.
std::optional<MapFileFormat> parseMapFileFormat(std::string_view name);
/// The name parseMapFileFormat accepts.
std::string_view toString(MapFileFormat format);
/// ply, json and png are drawn from a MapIndex.
bool needsIndex(MapFileFormat format);

/// smap or ot; kInvalidArgument for the formats that need an index,
/// kInternal when writing fails.
Status writeMapFile(const SemanticMap& map, MapFileFormat format, std::ostream& out);
/// Any format (smap and ot from the index's map).
Status writeMapFile(const MapIndex& index, MapFileFormat format, std::ostream& out);

}  // namespace semmap
