#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/datasets/frame_source.h"

namespace semmap {

/// The `frame-NNNNNN` layout of 7-Scenes, 3DMatch and SUN3D:
/// `frame-NNNNNN.depth.png` (uint16, 1000 per metre unless options
/// override), `frame-NNNNNN.color.png` or `.color.jpg`,
/// `frame-NNNNNN.pose.txt` (4×4 camera-to-world T_W_C, row-major, metres;
/// when any frame has one, every frame needs one) and
/// `camera-intrinsics.txt` (3×3 K; the image size is the first depth
/// image's) in the folder or, as 3DMatch keeps it, in its parent: a scene
/// root with the intrinsics and the frames in `seq-NN/` folders. Labels:
/// DatasetOptions::labels_dir, or `<dir>-labels` beside the dataset when it exists, holding
/// `frame-NNNNNN.label.png` (in the depth pixel grid) and `classes.txt`; a frame without a label
/// file has no labels. Frame index for selection = NNNNNN; frame name = "frame-NNNNNN"; timestamp_s
/// = NNNNNN (the layout has no clock). Colour and depth must have the same size; whether they are
/// registered is a property of the data (7-Scenes colour is not) that the reader leaves alone.
Result<std::unique_ptr<FrameSource>> openFramesDataset(const std::string& dir,
                                                       const DatasetOptions& options);

/// The sequence folders of a 3DMatch-style scene root: subfolders (in
/// natural order) holding frame-NNNNNN.depth.png files, when `dir` itself
/// holds none. Empty for anything else. openDataset() opens a root with one
/// sequence as that sequence and refuses one with several, listing them;
/// the CLI's repeatable --data opens every sequence of a root, one source
/// per folder (pass a sequence folder to select it).
std::vector<std::string> sceneSequenceFolders(const std::string& dir);

/// A `frame-NNNNNN.pose.txt` file's contents: 16 numbers, the row-major 4×4
/// T_W_C in metres, through poseFromMatrix (pose.h). `source` names the
/// file in messages; the reader above calls this on every pose file.
Result<Eigen::Isometry3d> parsePoseMatrix(std::string_view text, std::string_view source);

}  // namespace semmap
