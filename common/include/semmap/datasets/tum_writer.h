#pragma once

#include <fstream>
#include <memory>
#include <optional>
#include <string>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"

namespace semmap {

/// Writes a sequence in the TUM RGB-D layout with our label extension
/// (SPEC §1): rgb/ and depth/ PNGs (depth uint16 at 5000 per metre), rgb.txt,
/// depth.txt, groundtruth.txt (`timestamp tx ty tz qx qy qz qw`, T_W_C),
/// label/ and instance/ PNGs listed in label.txt / instance.txt with the
/// depth timestamps, camera.txt (camera_file.h: `width height fx fy cx cy
/// k1 k2 p1 p2 k3`, since TUM itself fixes intrinsics per sensor) and
/// classes.txt. openTumDataset() (tum_reader.h) reads all of it back.
/// Files are named by timestamp (`%.6f.png`). Not thread safe.
class TumWriter {
 public:
  /// Creates `dir` (and parents); kInvalidArgument if it exists and is not
  /// empty unless `overwrite`.
  static Result<std::unique_ptr<TumWriter>> open(const std::string& dir,
                                                 std::optional<ClassTable> classes,
                                                 bool overwrite = false);
  ~TumWriter();

  /// Appends one frame. The first frame fixes the camera; later frames must
  /// match it. Colour is required; timestamps must increase by at least
  /// 1 µs (files are named by the printed stamp). Labels/instances are written when present (and
  /// the class table is set). Frames without a pose get no groundtruth line.
  Status write(const RgbdFrame& frame);
  /// Flushes the index files; called by the destructor too, but call it to
  /// see errors.
  Status close();

  const std::string& dir() const { return dir_; }
  std::size_t framesWritten() const { return frames_; }

 private:
  TumWriter() = default;
  std::string dir_;
  std::optional<ClassTable> classes_;
  std::optional<PinholeCamera> camera_;
  std::ofstream rgb_txt_, depth_txt_, gt_txt_, label_txt_, instance_txt_;
  std::size_t frames_ = 0;
  double last_timestamp_s_ = 0.0;
  std::string last_stamp_;  ///< as printed in the file names
  bool closed_ = false;
};

/// The depth scale TUM files use.
inline constexpr double kTumDepthUnitsPerM = 5000.0;

}  // namespace semmap
