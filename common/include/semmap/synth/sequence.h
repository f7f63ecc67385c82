#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/synth/render.h"
#include "semmap/synth/scene.h"
#include "semmap/synth/trajectory.h"

namespace semmap::synth {

/// A translation of one object before rendering (`--move-object`).
struct ObjectMove {
  int instance_id = 0;
  Eigen::Vector3d delta_W = Eigen::Vector3d::Zero();
};
/// Parses "INSTANCE:dx,dy,dz" (metres). kInvalidArgument naming the text.
Result<ObjectMove> parseObjectMove(const std::string& text);

/// Everything that defines a synthetic sequence besides the seed.
struct SequenceOptions {
  static constexpr double kDefaultStartTimeS = 1000.0;

  SceneOptions scene;
  TrajectoryOptions trajectory;
  int width_px = 640;  ///< Kinect intrinsics scaled to this size
  int height_px = 480;
  SensorNoise noise;
  RenderOptions render;
  /// Objects moved (after generation, in order) before rendering; a second
  /// sequence with the same seed and a move shows the same scene with that
  /// one object displaced.
  std::vector<ObjectMove> moves;
  /// Frame i has timestamp start_time_s + i / frame_rate_hz.
  double frame_rate_hz = 30.0;
  double start_time_s = kDefaultStartTimeS;

  Status validate() const;
};

/// A scene, camera and trajectory; frames are rendered on demand. Value type;
/// render() is const and thread safe.
struct SyntheticSequence {
  std::uint64_t seed = 0;
  SequenceOptions options;
  Scene scene;
  PinholeCamera camera;
  std::vector<Eigen::Isometry3d> T_W_C;  ///< one per frame

  std::size_t size() const { return T_W_C.size(); }
  /// Frame `index` (< size()), named "synth-%06d", with its timestamp.
  /// The noise seed is a hash of (seed, index), so frames are independent.
  Result<RgbdFrame> render(std::size_t index) const;
  std::vector<GroundTruthObject> groundTruth() const { return groundTruthObjects(scene); }
};

/// Generates the scene from `seed`, applies options.moves, builds the
/// camera and the trajectory (handheld wobble from the same seed).
Result<SyntheticSequence> makeSequence(const SequenceOptions& options, std::uint64_t seed);

/// Renders every frame (each with options.render's threads).
Result<std::vector<RgbdFrame>> renderAll(const SyntheticSequence& sequence);

/// A FrameSource over a sequence (format "synth"), so training and
/// evaluation code reads synthetic frames like any dataset. The class table
/// is classTable(); every frame has a pose.
std::unique_ptr<FrameSource> makeFrameSource(SyntheticSequence sequence);

struct WriteSummary {
  std::size_t frames = 0;
  double valid_depth_fraction = 0.0;  ///< over all pixels of all frames
  double render_s = 0.0;              ///< ray casting, summed over frames (on its own thread)
  double write_s = 0.0;               ///< encoding and writing; overlaps render_s
};

/// Writes the TUM layout with labels (TumWriter: rgb/ depth/ label/
/// instance/ + index files, groundtruth.txt, camera.txt, classes.txt) plus
/// objects.json and objects.csv beside them. Byte-identical output for the
/// same sequence. `dir` must not exist or be empty unless `overwrite`.
/// Renders on a second thread, at most two frames ahead of the writer.
Result<WriteSummary> writeSequence(const SyntheticSequence& sequence, const std::string& dir,
                                   bool overwrite = false);

}  // namespace semmap::synth
