// Writes a small fused map in the export formats a user hands to other tools
// (ot, bt, semantic-ot: the bytes ExportMap and `semmap export` serve, from
// writeMapFile) and what read_exports_stock should find in them: one line
// "resolution occupied_voxels" and then "kx ky kz r g b" per occupied voxel.
#include <cstdio>
#include <fstream>
#include <string>

#include "map_test_scene.h"
#include "map_test_util.h"
#include "semmap/map/map_file.h"
#include "semmap/map/map_index.h"
#include "semmap/map/semantic_map.h"

int main(int argc, char** argv) {
  using namespace semmap;
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s OUT_PREFIX OUT.expect\n", argv[0]);
    return 2;
  }
  testing::MapScene scene;
  scene.boxes.push_back({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.3, 0.3, 0.3), 2});
  MapOptions options;
  options.voxel_size_m = 0.05;
  options.map_prior = {0.5f, 0.3f, 0.2f};
  auto map = SemanticMap::create(options, testing::mapTestClasses(3), {"test-forest", "v1"});
  if (!map.isOk()) return 1;
  for (const auto& T_W_C : testing::orbitPoses({0.15, 0.15, 0.1}, 1.0, 0.7, 3)) {
    const auto view = testing::renderScene(scene, testing::smallCamera(32, 24, 25.0), T_W_C);
    if (!map->integrate(view.frame, testing::softFromLabels(view.frame.labels, 3, 0.7f)).isOk())
      return 1;
  }
  const std::string prefix = argv[1];
  for (const MapFileFormat format : {MapFileFormat::kColorOctomap, MapFileFormat::kBinaryOctomap,
                                     MapFileFormat::kSemanticOctomap}) {
    const std::string name = std::string(toString(format));
    std::ofstream out(prefix + "." + name, std::ios::binary | std::ios::trunc);
    if (const Status s = writeMapFile(*map, format, out); !s.isOk()) {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), s.toString().c_str());
      return 1;
    }
  }
  // Occupied leaf voxels with their argmax colour (MapIndex also holds
  // voxels of pruned leaves expanded to leaf size).
  std::ofstream expect(argv[2]);
  std::size_t occupied = 0;
  map->forEachLeaf([&](const octomap::OcTreeKey&, unsigned depth, const SemanticOcTreeNode& node) {
    occupied += map->isOccupied(node) ? static_cast<std::size_t>(1) << (3 * (16 - depth)) : 0;
  });
  expect << options.voxel_size_m << " " << occupied << "\n";
  const MapIndex index = MapIndex::build(*map);
  for (const IndexedVoxel& v : index.voxels()) {
    if (!map->isOccupied(*v.node)) continue;
    const auto rgb = map->classTable().color(v.label);
    expect << v.key[0] << " " << v.key[1] << " " << v.key[2] << " " << int{rgb[0]} << " "
           << int{rgb[1]} << " " << int{rgb[2]} << "\n";
  }
  return expect ? 0 : 1;
}
