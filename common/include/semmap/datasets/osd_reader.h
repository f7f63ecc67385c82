#pragma once

#include <memory>
#include <string>

#include "semmap/core/class_table.h"
#include "semmap/datasets/frame_source.h"

namespace semmap {

/// OSD-style labelled single frames (../shared/data/osd): `NAME-color.png`,
/// `NAME-depth.png` (uint16, 1000 per metre unless options override),
/// optional `NAME-instance.png` (8/16-bit: 0 = no label, 1 = table,
/// k ≥ 2 = object instance k) and `objects.csv` (`frame,instance,class,
/// pixels`; class `box`, `cylinder` or `occluded`). No poses.
///
/// Labels follow DatasetOptions::scheme (SPEC §1, OSD README):
///   "shape"  (default) {0 background = table, 1 box, 2 cylinder}; frames
///            with an `occluded` object are dropped (droppedFrames()),
///   "object" {0 background = table, 1 object}; all frames.
/// Instance 0 → kIgnoreLabel, 1 → 0, k ≥ 2 → the class objects.csv gives
/// instance k of that frame (any object for "object", which therefore works
/// without objects.csv). Class tables from `classes-shape.txt` /
/// `classes-object.txt` when present, else osdClassTable(). Intrinsics
/// fx = fy = 525, cx = 319.5, cy = 239.5 for 640x480 (scaled to the image
/// size) unless `camera.txt` (camera_file.h) overrides them. Frames are in
/// natural order (learn2 before learn10); frame index for selection = the
/// position in that order over all frames, before the scheme drops any;
/// frame name = NAME; timestamp_s = the position among the opened frames.
Result<std::unique_ptr<FrameSource>> openOsdDataset(const std::string& dir,
                                                    const DatasetOptions& options);

/// The built-in class table of a scheme ("shape" or "object"), identical to
/// the shared data's classes-<scheme>.txt.
Result<ClassTable> osdClassTable(const std::string& scheme);

}  // namespace semmap
