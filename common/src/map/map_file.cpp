#include "semmap/map/map_file.h"

#include <algorithm>
#include <exception>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "semmap/map/map_export.h"
#include "semmap/map/map_query.h"

namespace semmap {
namespace {

Status writeAll(std::ostream& out, const std::string& bytes) {
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) return internalError("writing the map file failed");
  return okStatus();
}

// The objects of every non-background class, best first.
Result<std::vector<MapObject>> allObjects(const MapIndex& index) {
  std::vector<MapObject> objects;
  const ClassTable& classes = index.map().classTable();
  for (int c = 1; c < classes.size(); ++c) {
    SEMMAP_ASSIGN_OR_RETURN(std::vector<MapObject> of_class,
                            findObjects(index, static_cast<ClassId>(c)));
    objects.insert(objects.end(), of_class.begin(), of_class.end());
  }
  std::stable_sort(objects.begin(), objects.end(),
                   [](const MapObject& a, const MapObject& b) { return a.score > b.score; });
  return objects;
}

Status writeTopDown(const MapIndex& index, const std::vector<MapObject>& objects,
                    std::ostream& out) {
  SEMMAP_ASSIGN_OR_RETURN(const cv::Mat rgb, renderTopDown(index, objects));
  std::vector<uchar> png;
  try {
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imencode(".png", bgr, png)) return internalError("export: PNG encoding failed");
  } catch (const std::exception& e) {
    return internalError(std::string("export: PNG encoding failed: ") + e.what());
  }
  out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  if (!out) return internalError("writing the map file failed");
  return okStatus();
}

}  // namespace

std::optional<MapFileFormat> parseMapFileFormat(std::string_view name) {
  for (const MapFileFormat f : kAllMapFileFormats) {
    if (name == toString(f)) return f;
  }
  return std::nullopt;
}

std::string_view toString(MapFileFormat format) {
  switch (format) {
    case MapFileFormat::kSmap:
      return "smap";
    case MapFileFormat::kColorOctomap:
      return "ot";
    case MapFileFormat::kBinaryOctomap:
      return "bt";
    case MapFileFormat::kSemanticOctomap:
      return "semantic-ot";
    case MapFileFormat::kPly:
      return "ply";
    case MapFileFormat::kVoxelArraysNpz:
      return "npz";
    case MapFileFormat::kObjectsJson:
      return "json";
    case MapFileFormat::kTopDownPng:
      return "png";
  }
  return "unknown";
}

std::string mapFileFormatList() {
  std::string out;
  for (const MapFileFormat f : kAllMapFileFormats) {
    if (!out.empty()) out += ", ";
    out += toString(f);
  }
  return out;
}

bool needsIndex(MapFileFormat format) {
  switch (format) {
    case MapFileFormat::kSmap:
    case MapFileFormat::kColorOctomap:
    case MapFileFormat::kBinaryOctomap:
    case MapFileFormat::kSemanticOctomap:
      return false;
    default:
      return true;
  }
}

Status writeMapFile(const SemanticMap& map, MapFileFormat format, std::ostream& out) {
  switch (format) {
    case MapFileFormat::kSmap:
      return writeAll(out, map.serialize());
    case MapFileFormat::kColorOctomap:
      return map.writeOctovisColorTree(out);
    case MapFileFormat::kBinaryOctomap:
      return map.writeOccupancyBinaryTree(out);
    case MapFileFormat::kSemanticOctomap:
      return map.writeOctomapTree(out);
    default:
      return invalidArgumentError("map file format " + std::string(toString(format)) +
                                  " is drawn from a map index");
  }
}

Status writeMapFile(const MapIndex& index, MapFileFormat format, std::ostream& out) {
  if (!needsIndex(format)) return writeMapFile(index.map(), format, out);
  if (format == MapFileFormat::kPly) {
    SEMMAP_ASSIGN_OR_RETURN(const std::string bytes, plyBytes(index));
    return writeAll(out, bytes);
  }
  if (format == MapFileFormat::kVoxelArraysNpz) {
    SEMMAP_ASSIGN_OR_RETURN(const std::string bytes, voxelArraysNpzBytes(index));
    return writeAll(out, bytes);
  }
  SEMMAP_ASSIGN_OR_RETURN(const std::vector<MapObject> objects, allObjects(index));
  if (format == MapFileFormat::kObjectsJson) {
    return writeAll(out, objectsToJson(objects, index.map().classTable(), index.voxelSizeM()));
  }
  return writeTopDown(index, objects, out);
}

}  // namespace semmap
