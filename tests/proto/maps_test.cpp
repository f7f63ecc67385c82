#include "convert/maps.h"

#include <gtest/gtest.h>

#include <limits>
#include <map>
#include <regex>
#include <string>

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
  EXPECT_EQ(o->observation_mode, *parseObservationMode("independent"));
  EXPECT_EQ(o->voxel_prior, *parseVoxelPrior("uniform"));
}

// Issue 21: the enumerations travel as proto enums; the string fields keep
// working (deprecated) and must agree with the enums when both are set.
TEST(ConvertMaps, EnumMapOptionsAreTakenAndMustAgreeWithTheStrings) {
  v1::MapOptions in;
  in.set_update_rule_value(v1::UPDATE_RULE_THESIS);
  in.set_observation_mode_value(v1::OBSERVATION_MODE_INDEPENDENT);
  in.set_voxel_prior_value(v1::VOXEL_PRIOR_UNIFORM);
  in.set_free_space_mode_value(v1::FREE_SPACE_FULL_RAY_CAST);
  auto o = mapOptionsFromProto(in, 4);
  ASSERT_OK(o.status());
  EXPECT_EQ(o->update_rule, UpdateRule::kThesis);
  EXPECT_EQ(o->observation_mode, ObservationMode::kIndependent);
  EXPECT_EQ(o->voxel_prior, VoxelPrior::kUniform);
  EXPECT_TRUE(o->free_space);
  EXPECT_EQ(o->free_space_mode, FreeSpaceMode::kFullRayCast);

  // Both forms, agreeing: fine. Disagreeing: the field is named.
  in.set_update_rule("thesis");
  in.set_free_space(true);
  in.set_free_space_mode("full_ray_cast");
  ASSERT_OK(mapOptionsFromProto(in, 4).status());
  in.set_update_rule("proper");
  Status s = mapOptionsFromProto(in, 4).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("update_rule_value"), std::string::npos) << s;
  in.clear_update_rule();
  in.set_free_space_mode_value(v1::FREE_SPACE_OFF);
  s = mapOptionsFromProto(in, 4).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("free_space_mode_value"), std::string::npos) << s;

  // FREE_SPACE_OFF alone turns free space off; UNSPECIFIED is unset.
  v1::MapOptions off;
  off.set_free_space_mode_value(v1::FREE_SPACE_OFF);
  off.set_update_rule_value(v1::UPDATE_RULE_UNSPECIFIED);
  o = mapOptionsFromProto(off, 4);
  ASSERT_OK(o.status());
  EXPECT_FALSE(o->free_space);
  EXPECT_EQ(o->update_rule, MapOptions().update_rule);
  v1::MapOptions unknown;
  unknown.set_voxel_prior_value(static_cast<v1::VoxelPrior>(7));
  EXPECT_EQ(mapOptionsFromProto(unknown, 4).status().code(), StatusCode::kInvalidArgument);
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

// Issue 21: the wire, the engine and the CLI use one name per map option,
// the proto field's. Every field set on the wire lands in the engine field
// of that name...
TEST(ConvertMaps, EveryMapOptionLandsInTheEngineFieldOfItsName) {
  v1::MapOptions in;
  in.set_voxel_size_m(0.03);
  in.set_min_range_m(0.4);
  in.set_max_range_m(2.5);
  in.set_pixel_stride(2);
  in.set_update_rule_value(v1::UPDATE_RULE_THESIS);
  in.set_observation_mode_value(v1::OBSERVATION_MODE_INDEPENDENT);
  in.set_log_belief_floor(-6.0);
  in.set_evidence_cap(9);
  in.set_voxel_prior_value(v1::VOXEL_PRIOR_UNIFORM);
  in.set_free_space_mode_value(v1::FREE_SPACE_FULL_RAY_CAST);
  in.set_full_ray_pixel_stride(3);
  auto o = mapOptionsFromProto(in, 4);
  ASSERT_OK(o.status());
  EXPECT_DOUBLE_EQ(o->voxel_size_m, 0.03);
  EXPECT_FLOAT_EQ(o->min_range_m, 0.4f);
  EXPECT_FLOAT_EQ(o->max_range_m, 2.5f);
  EXPECT_EQ(o->pixel_stride, 2);
  EXPECT_EQ(o->update_rule, UpdateRule::kThesis);
  EXPECT_EQ(o->observation_mode, ObservationMode::kIndependent);
  EXPECT_FLOAT_EQ(o->log_belief_floor, -6.0f);
  EXPECT_EQ(o->evidence_cap, 9);
  EXPECT_EQ(o->voxel_prior, VoxelPrior::kUniform);
  EXPECT_TRUE(o->free_space);
  EXPECT_EQ(o->free_space_mode, FreeSpaceMode::kFullRayCast);
  EXPECT_EQ(o->full_ray_pixel_stride, 3);
}

// ...and a bad value of any field is refused with that field's name, whether
// the conversion or the engine's MapOptions::validate finds it (the engine
// once said max_depth_m for max_range_m and min_log_belief for
// log_belief_floor). A field added to the message needs a row here.
TEST(ConvertMaps, EveryBadMapOptionIsNamedAsTheProtoField) {
  using Setter = void (*)(v1::MapOptions&);
  const std::map<std::string, Setter> bad_value = {
      {"voxel_size_m", [](v1::MapOptions& m) { m.set_voxel_size_m(-1); }},
      {"max_range_m", [](v1::MapOptions& m) { m.set_max_range_m(500); }},
      {"pixel_stride", [](v1::MapOptions& m) { m.set_pixel_stride(65); }},
      {"update_rule", [](v1::MapOptions& m) { m.set_update_rule("magic"); }},
      {"observation_mode", [](v1::MapOptions& m) { m.set_observation_mode("magic"); }},
      {"log_belief_floor", [](v1::MapOptions& m) { m.set_log_belief_floor(5); }},
      // free_space alone cannot be wrong; against the enum it can.
      {"free_space",
       [](v1::MapOptions& m) {
         m.set_free_space(false);
         m.set_free_space_mode_value(v1::FREE_SPACE_FULL_RAY_CAST);
       }},
      {"min_range_m", [](v1::MapOptions& m) { m.set_min_range_m(-1); }},
      {"evidence_cap", [](v1::MapOptions& m) { m.set_evidence_cap(70000); }},
      {"voxel_prior", [](v1::MapOptions& m) { m.set_voxel_prior("magic"); }},
      {"free_space_mode", [](v1::MapOptions& m) { m.set_free_space_mode("magic"); }},
      {"full_ray_pixel_stride", [](v1::MapOptions& m) { m.set_full_ray_pixel_stride(0); }},
      {"update_rule_value",
       [](v1::MapOptions& m) { m.set_update_rule_value(static_cast<v1::UpdateRule>(7)); }},
      {"observation_mode_value",
       [](v1::MapOptions& m) {
         m.set_observation_mode_value(static_cast<v1::ObservationMode>(7));
       }},
      {"voxel_prior_value",
       [](v1::MapOptions& m) { m.set_voxel_prior_value(static_cast<v1::VoxelPrior>(7)); }},
      {"free_space_mode_value",
       [](v1::MapOptions& m) { m.set_free_space_mode_value(static_cast<v1::FreeSpaceMode>(7)); }},
  };
  const auto* descriptor = v1::MapOptions::descriptor();
  EXPECT_EQ(bad_value.size(), static_cast<std::size_t>(descriptor->field_count()));
  for (int i = 0; i < descriptor->field_count(); ++i) {
    const std::string field = descriptor->field(i)->name();
    SCOPED_TRACE(field);
    const auto it = bad_value.find(field);
    ASSERT_NE(it, bad_value.end()) << "no bad value for map_options." << field;
    v1::MapOptions in;
    it->second(in);
    const Status s = mapOptionsFromProto(in, 4).status();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s;
    // The name as a word: min_range_m must not pass for max_range_m.
    const std::regex word("(^|[^a-z_])" + field + "([^a-z_]|$)");
    EXPECT_TRUE(std::regex_search(s.message(), word)) << s;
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

// Issue 23: a session's floor on the wire.
TEST(ConvertMaps, FloorsRoundTripAndUnsetFieldsStayEstimated) {
  auto empty = floorFromProto(v1::FloorSpec(), "floor");
  ASSERT_OK(empty.status());
  EXPECT_FALSE(empty->up_W.has_value());
  EXPECT_FALSE(empty->floor_height_m.has_value());
  v1::FloorSpec none;
  floorToProto(*empty, &none);
  EXPECT_FALSE(none.has_up_w());
  EXPECT_FALSE(none.has_floor_height_m());

  FloorOptions given;
  given.up_W = Eigen::Vector3d(0.0, -2.0, 0.5);  // normalised on use, kept as sent
  given.floor_height_m = 0.0;                    // set, though zero: proto3 `optional` keeps it
  v1::FloorSpec wire;
  floorToProto(given, &wire);
  ASSERT_TRUE(wire.has_floor_height_m());
  auto back = floorFromProto(wire, "floor");
  ASSERT_OK(back.status());
  ASSERT_TRUE(back->up_W.has_value());
  EXPECT_EQ(*back->up_W, *given.up_W);
  ASSERT_TRUE(back->floor_height_m.has_value());
  EXPECT_EQ(*back->floor_height_m, 0.0);

  // An up axis alone: the height is estimated along it.
  v1::FloorSpec up_only;
  up_only.mutable_up_w()->set_z(1.0);
  auto u = floorFromProto(up_only, "floor");
  ASSERT_OK(u.status());
  EXPECT_FALSE(u->floor_height_m.has_value());
}

TEST(ConvertMaps, FloorsThatAreNotOneAreInvalidArgumentNamingTheField) {
  v1::FloorSpec zero;
  zero.mutable_up_w();  // present, all zero
  const Status z = floorFromProto(zero, "floor").status();
  EXPECT_STATUS_CODE(z, StatusCode::kInvalidArgument);
  EXPECT_NE(z.message().find("floor"), std::string::npos) << z;
  v1::FloorSpec nan;
  nan.mutable_up_w()->set_y(std::numeric_limits<double>::quiet_NaN());
  const Status n = floorFromProto(nan, "floor").status();
  EXPECT_STATUS_CODE(n, StatusCode::kInvalidArgument);
  EXPECT_NE(n.message().find("floor.up_w"), std::string::npos) << n;
  v1::FloorSpec height_only;
  height_only.set_floor_height_m(0.3);
  EXPECT_STATUS_CODE(floorFromProto(height_only, "floor").status(), StatusCode::kInvalidArgument);
  v1::FloorSpec inf;
  inf.mutable_up_w()->set_z(1.0);
  inf.set_floor_height_m(std::numeric_limits<double>::infinity());
  EXPECT_STATUS_CODE(floorFromProto(inf, "floor").status(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap::convert
