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
  if (name == "smap") return MapFileFormat::kSmap;
  if (name == "ot") return MapFileFormat::kOctomap;
  if (name == "ply") return MapFileFormat::kPly;
  if (name == "json") return MapFileFormat::kObjectsJson;
  if (name == "png") return MapFileFormat::kTopDownPng;
  return std::nullopt;
}

std::string_view toString(MapFileFormat format) {
  switch (format) {
    case MapFileFormat::kSmap:
      return "smap";
    case MapFileFormat::kOctomap:
      return "ot";
    case MapFileFormat::kPly:
      return "ply";
    case MapFileFormat::kObjectsJson:
      return "json";
    case MapFileFormat::kTopDownPng:
      return "png";
  }
  return "unknown";
}

bool needsIndex(MapFileFormat format) {
  return format != MapFileFormat::kSmap && format != MapFileFormat::kOctomap;
}

Status writeMapFile(const SemanticMap& map, MapFileFormat format, std::ostream& out) {
  switch (format) {
    case MapFileFormat::kSmap:
      return writeAll(out, map.serialize());
    case MapFileFormat::kOctomap:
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
  SEMMAP_ASSIGN_OR_RETURN(const std::vector<MapObject> objects, allObjects(index));
  if (format == MapFileFormat::kObjectsJson) {
    return writeAll(out, objectsToJson(objects, index.map().classTable(), index.voxelSizeM()));
  }
  return writeTopDown(index, objects, out);
}

}  // namespace semmap
