#pragma once

/// @file
/// The one translation layer between the wire types (semmap.v1 protobuf and
/// grpc::Status) and engine types, one header per topic (the shape of
/// voxblox_ros/conversions.h):
///
///   geometry.h    camera intrinsics, poses, points
///   frames.h      images, RGB-D frames, per-frame error replies
///   labellings.h  per-pixel labellings in their three forms
///   maps.h        map options, class tables
///   queries.h     object queries, beliefs, histograms, BackProject views
///   status.h      Status <-> grpc::Status and in-message codes
///
/// Include the topic you use; this header includes them all for the CLI.
/// Nothing outside proto/, server/, client/, tests/ and bench/ sees these.

#include "convert/frames.h"
#include "convert/geometry.h"
#include "convert/labellings.h"
#include "convert/maps.h"
#include "convert/queries.h"
#include "convert/status.h"
