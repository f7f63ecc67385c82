#pragma once

#include <memory>
#include <string>

#include "semmap/datasets/frame_source.h"

namespace semmap {

/// The `frame-NNNNNN` layout of 7-Scenes, 3DMatch and SUN3D:
/// `frame-NNNNNN.depth.png` (uint16, 1000 per metre unless options
/// override), `frame-NNNNNN.color.png` or `.color.jpg`,
/// `frame-NNNNNN.pose.txt` (4×4 camera-to-world T_W_C, row-major, metres;
/// when any frame has one, every frame needs one) and
/// `camera-intrinsics.txt` (3×3 K; the image size is the first depth
/// image's). Labels: DatasetOptions::labels_dir, or `<dir>-labels` beside the
/// dataset when it exists, holding `frame-NNNNNN.label.png` (in the depth
/// pixel grid) and `classes.txt`; a frame without a label file has no
/// labels. Frame index for selection = NNNNNN; frame name = "frame-NNNNNN";
/// timestamp_s = NNNNNN (the layout has no clock).
/// Colour and depth must have the same size; whether they are registered is
/// a property of the data (7-Scenes colour is not) that the reader leaves
/// alone.
Result<std::unique_ptr<FrameSource>> openFramesDataset(const std::string& dir,
                                                       const DatasetOptions& options);

}  // namespace semmap
