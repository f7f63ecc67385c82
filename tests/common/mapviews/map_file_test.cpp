#include "semmap/map/map_file.h"

#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "semmap/map/map_export.h"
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
  for (const MapFileFormat f : {MapFileFormat::kSmap, MapFileFormat::kOctomap, MapFileFormat::kPly,
                                MapFileFormat::kObjectsJson, MapFileFormat::kTopDownPng}) {
    EXPECT_EQ(parseMapFileFormat(toString(f)), f);
  }
  EXPECT_FALSE(parseMapFileFormat("xyz").has_value());
  EXPECT_FALSE(parseMapFileFormat("").has_value());
  EXPECT_FALSE(needsIndex(MapFileFormat::kSmap));
  EXPECT_FALSE(needsIndex(MapFileFormat::kOctomap));
  EXPECT_TRUE(needsIndex(MapFileFormat::kPly));
}

TEST(MapFileTest, OctomapStreamEqualsTheFile) {
  const auto& scene = fusedScene();
  TempDir dir;
  const std::string path = dir.file("map.ot");
  ASSERT_OK(scene.map.writeOctomapTree(path));
  std::ostringstream streamed;
  ASSERT_OK(writeMapFile(scene.map, MapFileFormat::kOctomap, streamed));
  EXPECT_FALSE(streamed.str().empty());
  EXPECT_EQ(streamed.str(), fileBytes(path));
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
