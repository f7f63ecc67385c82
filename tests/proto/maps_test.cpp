#include "convert/maps.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace semmap::convert
