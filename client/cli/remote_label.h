#pragma once

// `semmap label --server ADDR`: the remote branch of the offline label
// command. The frames are labelled by the server's LabelBatch call (all its
// cores) and written by the offline command's own writer, so both produce
// the same files.

#include <string>

#include "semmap/args/arg_parser.h"
#include "semmap/camera/class_probability_image.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"

namespace semmap::cli {

/// Writes one frame's outputs into `dir` (cmd_label.cpp's writer).
using LabelOutputWriter = Status (*)(const std::string& dir, const RgbdFrame& frame,
                                     const ClassProbabilityImage& out, const ClassTable& classes);

/// Declares --server (no default: its presence selects the remote branch),
/// --deadline and --batch.
inline void addRemoteLabelOptions(ArgParser& p) {
  p.option("server", "ADDR",
           "label on this semmap-server (LabelBatch); --model is then the server's model name");
  p.option("deadline", "S", "with --server: deadline of each batch call in seconds", "120");
  p.option("batch", "N", "with --server: frames per LabelBatch call", "16");
}

/// Runs the remote branch; returns the exit code. Defined in cmd_remote.cpp.
int runRemoteLabel(const ArgParser& p, const std::string& out_dir, LabelOutputWriter write);

}  // namespace semmap::cli
