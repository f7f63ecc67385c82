#include "semmap/map/map_file.h"

#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "semmap/map/map_export.h"
#include "semmap/map/semantic_octree.h"
#include "testing/test_util.h"
#include "views_fixture.h"

namespace semmap::testing {
namespace {

std::string fileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

TEST(MapFileTest, FormatNamesRoundTrip) {
  for (const MapFileFormat f : kAllMapFileFormats) {
    EXPECT_EQ(parseMapFileFormat(toString(f)), f);
  }
  // "ot" is the ColorOcTree stock OctoMap opens; the semantic tree has its
  // own name (issue 21).
  EXPECT_EQ(parseMapFileFormat("ot"), MapFileFormat::kColorOctomap);
  EXPECT_EQ(parseMapFileFormat("bt"), MapFileFormat::kBinaryOctomap);
  EXPECT_EQ(parseMapFileFormat("semantic-ot"), MapFileFormat::kSemanticOctomap);
  EXPECT_EQ(parseMapFileFormat("npz"), MapFileFormat::kVoxelArraysNpz);
  EXPECT_EQ(mapFileFormatList(), "smap, ot, bt, semantic-ot, ply, npz, json, png");
  EXPECT_FALSE(parseMapFileFormat("xyz").has_value());
  EXPECT_FALSE(parseMapFileFormat("").has_value());
  EXPECT_FALSE(needsIndex(MapFileFormat::kSmap));
  EXPECT_FALSE(needsIndex(MapFileFormat::kColorOctomap));
  EXPECT_FALSE(needsIndex(MapFileFormat::kBinaryOctomap));
  EXPECT_FALSE(needsIndex(MapFileFormat::kSemanticOctomap));
  EXPECT_TRUE(needsIndex(MapFileFormat::kPly));
  EXPECT_TRUE(needsIndex(MapFileFormat::kVoxelArraysNpz));
}

TEST(MapFileTest, OctomapStreamEqualsTheFile) {
  const auto& scene = fusedScene();
  TempDir dir;
  const std::string path = dir.file("map.ot");
  ASSERT_OK(scene.map.writeOctomapTree(path));
  std::ostringstream streamed;
  ASSERT_OK(writeMapFile(scene.map, MapFileFormat::kSemanticOctomap, streamed));
  EXPECT_FALSE(streamed.str().empty());
  EXPECT_EQ(streamed.str(), fileBytes(path));
  EXPECT_NE(streamed.str().find("\nid " +
                                std::string(semanticTreeTypeName(scene.map.beliefSlots())) + "\n"),
            std::string::npos);

  ASSERT_OK(scene.map.writeOctovisColorTree(dir.file("color.ot")));
  std::ostringstream color;
  ASSERT_OK(writeMapFile(scene.map, MapFileFormat::kColorOctomap, color));
  EXPECT_EQ(color.str(), fileBytes(dir.file("color.ot")));
  EXPECT_EQ(color.str().rfind("# Octomap OcTree file", 0), 0u);
  EXPECT_NE(color.str().find("\nid ColorOcTree\n"), std::string::npos);

  ASSERT_OK(scene.map.writeOccupancyBinaryTree(dir.file("occupancy.bt")));
  std::ostringstream binary;
  ASSERT_OK(writeMapFile(scene.map, MapFileFormat::kBinaryOctomap, binary));
  EXPECT_EQ(binary.str(), fileBytes(dir.file("occupancy.bt")));
  EXPECT_EQ(binary.str().rfind("# Octomap OcTree binary file", 0), 0u);
}

TEST(MapFileTest, EveryFormatIsWhatItsWriterWrites) {
  const auto& scene = fusedScene();
  std::ostringstream smap;
  ASSERT_OK(writeMapFile(*scene.index, MapFileFormat::kSmap, smap));
  EXPECT_EQ(smap.str(), scene.map.serialize());
  std::ostringstream ply;
  ASSERT_OK(writeMapFile(*scene.index, MapFileFormat::kPly, ply));
  auto expected_ply = plyBytes(*scene.index);
  ASSERT_OK(expected_ply.status());
  EXPECT_EQ(ply.str(), *expected_ply);
  std::ostringstream npz;
  ASSERT_OK(writeMapFile(*scene.index, MapFileFormat::kVoxelArraysNpz, npz));
  auto expected_npz = voxelArraysNpzBytes(*scene.index);
  ASSERT_OK(expected_npz.status());
  EXPECT_EQ(npz.str(), *expected_npz);
  std::ostringstream json;
  ASSERT_OK(writeMapFile(*scene.index, MapFileFormat::kObjectsJson, json));
  EXPECT_NE(json.str().find("\"objects\""), std::string::npos);
  std::ostringstream png;
  ASSERT_OK(writeMapFile(*scene.index, MapFileFormat::kTopDownPng, png));
  EXPECT_EQ(png.str().substr(1, 3), "PNG");
  std::ostringstream none;
  EXPECT_STATUS_CODE(writeMapFile(scene.map, MapFileFormat::kPly, none),
                     StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap::testing
