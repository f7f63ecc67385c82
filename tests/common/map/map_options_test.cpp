#include "semmap/map/map_options.h"

#include <gtest/gtest.h>

#include "map_test_util.h"
#include "semmap/map/semantic_map.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

TEST(MapOptions, DefaultsAreValid) {
  EXPECT_OK(MapOptions{}.validate());
  EXPECT_OK(MapOptions{}.validate(5));
  EXPECT_DOUBLE_EQ(MapOptions{}.voxel_size_m, 0.02);
}

TEST(MapOptions, VoxelSizesFromOneToTenCentimetresWork) {
  for (const double size : {0.01, 0.02, 0.05, 0.1}) {
    MapOptions options;
    options.voxel_size_m = size;
    EXPECT_OK(options.validate());
    auto map = SemanticMap::create(options, testing::mapTestClasses());
    ASSERT_TRUE(map.isOk()) << map.status();
    EXPECT_DOUBLE_EQ(map->tree().getResolution(), size);
  }
}

struct InvalidCase {
  const char* name;
  void (*mutate)(MapOptions&);
  const char* field;
};

class MapOptionsInvalid : public ::testing::TestWithParam<InvalidCase> {};

TEST_P(MapOptionsInvalid, IsRejectedNamingTheField) {
  MapOptions options;
  GetParam().mutate(options);
  const Status status = options.validate(3);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << status;
  EXPECT_NE(status.message().find(GetParam().field), std::string::npos) << status;
}

INSTANTIATE_TEST_SUITE_P(
    Fields, MapOptionsInvalid,
    ::testing::Values(
        InvalidCase{"zero_voxel", [](MapOptions& o) { o.voxel_size_m = 0.0; }, "voxel_size_m"},
        InvalidCase{"huge_voxel", [](MapOptions& o) { o.voxel_size_m = 2.0; }, "voxel_size_m"},
        InvalidCase{"nan_voxel", [](MapOptions& o) { o.voxel_size_m = std::nan(""); },
                    "voxel_size_m"},
        InvalidCase{"inverted_depth",
                    [](MapOptions& o) {
                      o.min_range_m = 3.0f;
                      o.max_range_m = 1.0f;
                    },
                    "max_range_m"},
        InvalidCase{"negative_min_depth", [](MapOptions& o) { o.min_range_m = -1.0f; },
                    "min_range_m"},
        InvalidCase{"stride", [](MapOptions& o) { o.pixel_stride = 0; }, "pixel_stride"},
        InvalidCase{"floor_too_low", [](MapOptions& o) { o.log_belief_floor = -40.0f; },
                    "log_belief_floor"},
        InvalidCase{"floor_positive", [](MapOptions& o) { o.log_belief_floor = 0.5f; },
                    "log_belief_floor"},
        InvalidCase{"min_probability", [](MapOptions& o) { o.min_observation_probability = 0.0f; },
                    "min_observation_probability"},
        InvalidCase{"prior_size",
                    [](MapOptions& o) {
                      o.map_prior = {0.5f, 0.5f};
                    },
                    "map_prior"},
        InvalidCase{"prior_negative",
                    [](MapOptions& o) {
                      o.map_prior = {0.5f, -0.1f, 0.6f};
                    },
                    "map_prior[1]"},
        InvalidCase{"prob_hit", [](MapOptions& o) { o.prob_hit = 0.4f; }, "prob_hit"},
        InvalidCase{"prob_miss", [](MapOptions& o) { o.prob_miss = 0.6f; }, "prob_miss"},
        InvalidCase{"clamp_max", [](MapOptions& o) { o.clamp_max = 1.0f; }, "clamp_max"},
        InvalidCase{"threshold", [](MapOptions& o) { o.occupancy_threshold = 0.05f; },
                    "occupancy_threshold"},
        InvalidCase{"free_stride", [](MapOptions& o) { o.free_space_pixel_stride = 0; },
                    "free_space_pixel_stride"},
        InvalidCase{"free_level", [](MapOptions& o) { o.free_space_level = 5; },
                    "free_space_level"},
        InvalidCase{"free_margin", [](MapOptions& o) { o.free_space_margin_m = -0.1f; },
                    "free_space_margin_m"},
        InvalidCase{"threads", [](MapOptions& o) { o.num_threads = -1; }, "num_threads"},
        InvalidCase{"cap_negative", [](MapOptions& o) { o.evidence_cap = -1; }, "evidence_cap"},
        InvalidCase{"cap_too_large", [](MapOptions& o) { o.evidence_cap = 65536; }, "evidence_cap"},
        InvalidCase{"voxel_prior",
                    [](MapOptions& o) { o.voxel_prior = static_cast<VoxelPrior>(7); },
                    "voxel_prior"},
        InvalidCase{"free_space_mode_off",
                    [](MapOptions& o) { o.free_space_mode = FreeSpaceMode::kOff; },
                    "free_space_mode"},
        InvalidCase{"free_space_mode_unknown",
                    [](MapOptions& o) { o.free_space_mode = static_cast<FreeSpaceMode>(9); },
                    "free_space_mode"},
        InvalidCase{"full_ray_stride", [](MapOptions& o) { o.full_ray_pixel_stride = 0; },
                    "full_ray_pixel_stride"}),
    [](const ::testing::TestParamInfo<InvalidCase>& info) { return std::string(info.param.name); });

TEST(MapOptions, EnumsRoundTripThroughStrings) {
  for (const UpdateRule rule : {UpdateRule::kProper, UpdateRule::kThesis}) {
    EXPECT_EQ(parseUpdateRule(toString(rule)), rule);
  }
  for (const ObservationMode model :
       {ObservationMode::kIndependent, ObservationMode::kPerFrameAverage}) {
    EXPECT_EQ(parseObservationMode(toString(model)), model);
  }
  for (const VoxelPrior prior : {VoxelPrior::kUniform, VoxelPrior::kLabeller}) {
    EXPECT_EQ(parseVoxelPrior(toString(prior)), prior);
  }
  for (const FreeSpaceMode mode :
       {FreeSpaceMode::kOff, FreeSpaceMode::kClearSeenSurface, FreeSpaceMode::kFullRayCast}) {
    EXPECT_EQ(parseFreeSpaceMode(toString(mode)), mode);
  }
  EXPECT_FALSE(parseFreeSpaceMode("full").has_value());
  MapOptions o;
  EXPECT_EQ(o.activeFreeSpaceMode(), FreeSpaceMode::kOff);
  o.free_space = true;
  EXPECT_EQ(o.activeFreeSpaceMode(), FreeSpaceMode::kClearSeenSurface);
  o.free_space_mode = FreeSpaceMode::kFullRayCast;
  EXPECT_EQ(o.activeFreeSpaceMode(), FreeSpaceMode::kFullRayCast);
  EXPECT_FALSE(parseVoxelPrior("dataset").has_value());
  EXPECT_FALSE(parseUpdateRule("bayes").has_value());
  EXPECT_FALSE(parseObservationMode("").has_value());
}

TEST(SemanticMapCreate, RejectsBadClassTablesAndOptions) {
  EXPECT_STATUS_CODE(SemanticMap::create({}, ClassTable{}).status(), StatusCode::kInvalidArgument);
  // Up to kMaxMapClasses = 32 classes (the largest node size), not 33.
  EXPECT_STATUS_CODE(SemanticMap::create({}, testing::mapTestClasses(32)).status(),
                     StatusCode::kOk);
  std::vector<ClassInfo> many;
  for (int c = 0; c < 33; ++c) {
    std::string name = "c";
    name += std::to_string(c);
    many.push_back({static_cast<ClassId>(c), name, {0, 0, 0}});
  }
  auto table = ClassTable::create(many);
  ASSERT_TRUE(table.isOk());
  EXPECT_STATUS_CODE(SemanticMap::create({}, *table).status(), StatusCode::kInvalidArgument);
  MapOptions bad;
  bad.map_prior = {1.0f};
  EXPECT_STATUS_CODE(SemanticMap::create(bad, testing::mapTestClasses(3)).status(),
                     StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap
