#pragma once

/// @file
/// Map options, class tables and a session's floor on the wire <-> the
/// engine's MapOptions, ClassTable and FloorOptions. Unset optional fields keep the engine's
/// documented defaults; the result is checked by MapOptions::validate (kInvalidArgument, prefixed
/// "map_options").
///
/// Stateless free functions, thread safe, never throw.

#include <string_view>

#include <google/protobuf/repeated_ptr_field.h>

#include "semmap/core/class_table.h"
#include "semmap/core/result.h"
#include "semmap/forest/feature_image.h"
#include "semmap/map/map_options.h"
#include "semmap/v1/mapping_service.pb.h"
#include "semmap/v1/types.pb.h"

namespace semmap::convert {

/// `num_classes` is the model's, for MapOptions::validate.
Result<MapOptions> mapOptionsFromProto(const v1::MapOptions& in, int num_classes);
/// The map's free-space mode on the wire (QueryOccupancy, SessionInfo).
v1::FreeSpaceMode freeSpaceModeToProto(FreeSpaceMode mode);
/// The reverse; an unknown wire value reads as kOff.
FreeSpaceMode freeSpaceModeFromProto(v1::FreeSpaceMode mode);

void classTableToProto(const ClassTable& table,
                       google::protobuf::RepeatedPtrField<v1::ClassInfo>* out);
Result<ClassTable> classTableFromProto(const google::protobuf::RepeatedPtrField<v1::ClassInfo>& in);

/// A client's floor (CreateSession, ImportMap): up axis and floor height
/// where set, the estimate's defaults otherwise. kInvalidArgument naming
/// `field` for a zero or non-finite up axis, a non-finite height, or a
/// height without an up axis.
Result<FloorOptions> floorFromProto(const v1::FloorSpec& floor, std::string_view field);
/// Only what is set (a floor estimated per frame leaves the message empty).
void floorToProto(const FloorOptions& floor, v1::FloorSpec* out);

}  // namespace semmap::convert
