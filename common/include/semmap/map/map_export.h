#pragma once

#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/core/result.h"
#include "semmap/map/map_index.h"
#include "semmap/map/map_query.h"

namespace semmap {

/// PLY encodings (Paul Bourke's / Stanford's PLY 1.0 specification).
enum class PlyEncoding { kBinaryLittleEndian, kAscii };

struct PlyExportOptions {
  PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian;
  /// Only voxels whose argmax belief is at least this (in [0, 1]).
  float min_belief = 0.0f;
  /// One `property float prob_<class index>` per class of the map: the
  /// voxel's normalised class probabilities (they sum to 1).
  bool class_probabilities = true;
  Status validate() const;
};

/// The PLY text/binary of the index's voxels: header
///   ply / format binary_little_endian 1.0 (or ascii 1.0) /
///   comment semmap … / element vertex N /
///   property float x, y, z (voxel centre, metres, world frame) /
///   property uchar red, green, blue (argmax class colour) /
///   property ushort label (argmax class index) /
///   property float confidence (its probability) /
///   property float prob_0 … prob_<C-1> (every class's probability, unless
///   class_probabilities is off) / end_header
/// then N vertices in voxel-index order. MeshLab, CloudCompare and Open3D
/// read x y z and red green blue; Open3D's tensor reader
/// (open3d.t.io.read_point_cloud) and PCL (a point type with those fields)
/// also read the scalar properties by name. Classes are listed in
/// `comment class <index> <name>` lines.
Result<std::string> plyBytes(const MapIndex& index, const PlyExportOptions& options = {});
/// Writes plyBytes() to `path`; kInternal naming the file on failure.
Status writePly(const MapIndex& index, const std::string& path,
                const PlyExportOptions& options = {});

struct VoxelArraysOptions {
  /// Only voxels whose argmax belief is at least this (in [0, 1]).
  float min_belief = 0.0f;
  Status validate() const;
};

/// The index's voxels as a NumPy .npz archive (an uncompressed ZIP of .npy
/// 1.0 arrays, little-endian; `numpy.load(path)` opens it, and any ZIP
/// reader lists it). N voxels in voxel-index order, C classes:
///   center_W       float32 (N, 3)  voxel centre, metres, world frame
///   key            uint16  (N, 3)  OctoMap leaf key
///   label          uint16  (N,)    argmax class index
///   confidence     float32 (N,)    its probability
///   probabilities  float32 (N, C)  every class's probability (rows sum to 1)
///   observations   uint16  (N,)    class observations fused into the voxel
///   class_names    <U      (C,)    class names by index
///   class_rgb      uint8   (C, 3)  class colours
///   voxel_size_m   float64 ()      leaf edge length
/// docs/map.md shows how to load it. Byte-identical for the same map.
/// kInvalidArgument for bad options; kResourceExhausted when the archive
/// would pass 4 GiB (the ZIP format without its 64-bit extension).
Result<std::string> voxelArraysNpzBytes(const MapIndex& index,
                                        const VoxelArraysOptions& options = {});
/// Writes voxelArraysNpzBytes() to `path`; kInternal naming the file on
/// failure.
Status writeVoxelArraysNpz(const MapIndex& index, const std::string& path,
                           const VoxelArraysOptions& options = {});

/// A JSON document {"voxel_size_m", "classes": [{"index", "name", "rgb"}],
/// "objects": [{"rank", "class_id", "class", "centroid_W", "box_min_W",
/// "box_max_W", "voxel_count", "volume_m3", "mean_belief", "max_belief",
/// "score"}]} (RFC 8259; numbers with 6 decimals, so byte-identical for
/// the same objects). Objects keep their order (findObjects: best first).
std::string objectsToJson(const std::vector<MapObject>& objects, const ClassTable& classes,
                          double voxel_size_m);
Status writeObjectsJson(const std::vector<MapObject>& objects, const ClassTable& classes,
                        double voxel_size_m, const std::string& path);

struct TopDownOptions {
  static constexpr double kDefaultPixelsPerM = 200.0;
  static constexpr int kMaxSidePx = 8192;

  double pixels_per_m = kDefaultPixelsPerM;  ///< in (0, 2000]
  int margin_px = 20;                        ///< in 0..1000
  /// Shade each cell by the height of its top voxel (brighter = higher) so
  /// the table stands out from the floor.
  bool shade_height = true;
  /// Draw each object's box (x-y extent) in its class colour, and its class
  /// name and rank.
  bool draw_objects = true;
  /// Voxels whose centre is above this height (world z, metres) are left
  /// out, so a ceiling does not hide the room; +inf keeps everything.
  double max_z_m = std::numeric_limits<double>::infinity();
  Status validate() const;
};

/// A picture of the map seen from above (world z up; image right = +x,
/// image up = +y): each (x, y) cell shows the class colour of the highest
/// occupied voxel, with the object boxes drawn and named. RGB, CV_8UC3.
/// kInvalidArgument for bad options or an image larger than kMaxSidePx;
/// kFailedPrecondition for an empty index.
Result<cv::Mat> renderTopDown(const MapIndex& index, const std::vector<MapObject>& objects,
                              const TopDownOptions& options = {});
/// renderTopDown() written as PNG; kInternal naming the file on failure.
Status writeTopDownPng(const MapIndex& index, const std::vector<MapObject>& objects,
                       const std::string& path, const TopDownOptions& options = {});

}  // namespace semmap
