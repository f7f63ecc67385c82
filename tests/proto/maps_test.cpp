#include "convert/maps.h"

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap::convert {
namespace {

TEST(ConvertMaps, ClassTablesRoundTrip) {
  auto table = ClassTable::create({{0, "background", {1, 2, 3}}, {1, "mug", {200, 10, 10}}});
  ASSERT_OK(table.status());
  google::protobuf::RepeatedPtrField<v1::ClassInfo> wire;
  classTableToProto(*table, &wire);
  auto back = classTableFromProto(wire);
  ASSERT_OK(back.status());
  EXPECT_EQ(*back, *table);
}

TEST(ConvertMaps, UnsetMapOptionsKeepTheEngineDefaults) {
  auto o = mapOptionsFromProto(v1::MapOptions(), 4);
  ASSERT_OK(o.status());
  const MapOptions defaults;
  EXPECT_EQ(o->voxel_size_m, defaults.voxel_size_m);
  EXPECT_EQ(o->pixel_stride, defaults.pixel_stride);
  EXPECT_EQ(o->update_rule, defaults.update_rule);
  EXPECT_EQ(o->free_space, defaults.free_space);
}

TEST(ConvertMaps, SetMapOptionsAreTaken) {
  v1::MapOptions in;
  in.set_voxel_size_m(0.04);
  in.set_pixel_stride(3);
  in.set_update_rule("thesis");
  in.set_observation_mode("independent");
  in.set_voxel_prior("uniform");
  auto o = mapOptionsFromProto(in, 4);
  ASSERT_OK(o.status());
  EXPECT_EQ(o->voxel_size_m, 0.04);
  EXPECT_EQ(o->pixel_stride, 3);
  EXPECT_EQ(o->update_rule, *parseUpdateRule("thesis"));
  EXPECT_EQ(o->observation_model, *parseObservationModel("independent"));
  EXPECT_EQ(o->voxel_prior, *parseVoxelPrior("uniform"));
}

TEST(ConvertMaps, BadMapOptionsNameTheField) {
  auto bad = [](auto mutate) {
    v1::MapOptions in;
    mutate(in);
    return mapOptionsFromProto(in, 4).status();
  };
  for (const Status& s : {bad([](v1::MapOptions& m) { m.set_pixel_stride(65); }),
                          bad([](v1::MapOptions& m) { m.set_update_rule("magic"); }),
                          bad([](v1::MapOptions& m) { m.set_observation_mode("magic"); }),
                          bad([](v1::MapOptions& m) { m.set_voxel_prior("magic"); }),
                          bad([](v1::MapOptions& m) { m.set_voxel_size_m(-1); })}) {
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s;
    EXPECT_NE(s.message().find("map_options"), std::string::npos) << s;
  }
}

TEST(ConvertMaps, FreeSpaceModesAreNamed) {
  v1::MapOptions in;
  in.set_free_space(true);
  in.set_free_space_mode("full_ray_cast");
  in.set_full_ray_pixel_stride(2);
  auto o = mapOptionsFromProto(in, 4);
  ASSERT_OK(o.status());
  EXPECT_EQ(o->activeFreeSpaceMode(), FreeSpaceMode::kFullRayCast);
  EXPECT_EQ(o->full_ray_pixel_stride, 2);
  in.set_free_space_mode("clear_seen_surface");
  o = mapOptionsFromProto(in, 4);
  ASSERT_OK(o.status());
  EXPECT_EQ(o->activeFreeSpaceMode(), FreeSpaceMode::kClearSeenSurface);
  for (const char* bad : {"off", "full", ""}) {
    in.set_free_space_mode(bad);
    SCOPED_TRACE(bad);
    EXPECT_STATUS_CODE(mapOptionsFromProto(in, 4).status(), StatusCode::kInvalidArgument);
  }
  in.set_free_space_mode("full_ray_cast");
  in.set_full_ray_pixel_stride(0);
  EXPECT_STATUS_CODE(mapOptionsFromProto(in, 4).status(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap::convert
