#pragma once

#include <cstdint>
#include <string_view>

#include <Eigen/Geometry>

#include "semmap/camera/pinhole_camera.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"
#include "semmap/synth/scene.h"

namespace semmap::synth {

/// How depth is quantised after noise.
enum class DepthQuantisation : std::uint8_t {
  kNone,        ///< exact floats
  kMillimetre,  ///< round to 1 mm
  /// Structured-light disparity: d = fb / z rounded to 1/subpixel px, then
  /// z = fb / d; the step grows like z² / (fb · subpixel) (≈ 1.3 cm at 2 m
  /// with the defaults).
  kDisparity,
};
std::string_view quantisationName(DepthQuantisation q);

/// What label and instance images hold where depth is invalid.
enum class InvalidDepthLabels : std::uint8_t {
  /// kIgnoreLabel and instance 0, as in the real data: training, fusion and
  /// evaluation only use pixels with valid depth, and a label on a pixel
  /// without depth cannot be checked against the map.
  kIgnore,
  /// Keep the true class / instance of the surface the ray hit.
  kKeep,
};

/// Kinect-like sensor model. Every effect can be switched off; exact() turns
/// all of them off (exact depth z along the optical axis, noise-free colour).
/// Depth noise: z + σ(z)·N(0, 1), σ(z) = sigma_const_m + sigma_quad_per_m·z²
/// (Nguyen et al. 2012 fit the Kinect v1 with ≈ 0.0012 + 0.0019 (z − 0.4)²;
/// the simpler quadratic keeps one parameter per term). Then quantisation,
/// then invalidation, in this order:
///  - outside [min_range_m, max_range_m] (on the noisy value);
///  - depth discontinuities: a pixel whose exact depth is more than
///    edge_jump_fraction·z behind one of its 4 neighbours (the far side of
///    an occluding edge, where the projector shadow falls) drops out with
///    probability edge_dropout_prob;
///  - grazing surfaces: angle between ray and normal above
///    max_incidence_deg;
///  - dark surfaces: albedo luminance below dark_albedo drops out with
///    probability dark_dropout_prob (IR absorbed).
/// Colour gets zero-mean noise of std color_noise_sigma per channel, in 8-bit
/// levels (Irwin–Hall approximation of a Gaussian, cut at ±3.5σ).
/// All random draws are hashes of (seed, pixel, effect), so a frame is
/// identical for any thread count.
struct SensorNoise {
  static constexpr double kDefaultSigmaConstM = 0.0012;
  static constexpr double kDefaultSigmaQuadPerM = 0.0019;

  bool depth_noise = true;
  double sigma_const_m = kDefaultSigmaConstM;
  double sigma_quad_per_m = kDefaultSigmaQuadPerM;  ///< σ term per z², 1/m
  DepthQuantisation quantisation = DepthQuantisation::kDisparity;
  double focal_baseline_px_m = 525.0 * 0.075;  ///< Kinect v1
  int disparity_subpixel = 8;
  double min_range_m = 0.4;
  double max_range_m = 4.5;
  bool edge_dropout = true;
  double edge_jump_fraction = 0.04;
  double edge_dropout_prob = 0.75;
  bool grazing_dropout = true;
  double max_incidence_deg = 78.0;
  bool dark_dropout = true;
  double dark_albedo = 0.06;
  double dark_dropout_prob = 0.9;
  double color_noise_sigma = 2.0;
  InvalidDepthLabels invalid_labels = InvalidDepthLabels::kIgnore;

  /// The Kinect-like defaults above.
  static SensorNoise kinect() { return {}; }
  /// No noise, no quantisation, no dropout; range [0.01, 100] m, so every
  /// pixel whose ray hits a surface has its exact depth and true label.
  static SensorNoise exact();

  /// σ(z) in metres.
  double depthSigmaM(double z_m) const { return sigma_const_m + sigma_quad_per_m * z_m * z_m; }

  Status validate() const;
};

struct RenderOptions {
  /// Threads for the row-parallel ray casting; 0 = all cores. Output does
  /// not depend on it.
  int num_threads = 0;
  Status validate() const;
};

/// Renders one frame of `scene` from camera pose T_W_C (camera → world,
/// camera x right, y down, z forward) by analytic ray casting of the
/// primitives (planes, boxes, cylinders, spheres; torus handles by sphere
/// tracing to 1e-6 m). Lighting: ambient 0.35 plus a directional light of
/// strength 0.65 from above (direction (0.3, 0.2, 1) normalised), Lambertian.
/// The frame gets color (RGB), depth_m, labels (ClassId; kIgnoreLabel where
/// no surface was hit, and per `noise.invalid_labels` where depth is
/// invalid), instances (0 = background or none), camera and T_W_C; name and
/// timestamp are left for the caller. `noise_seed` drives all random
/// effects. Thread safe; each calling thread keeps a scratch buffer of
/// 17 bytes per pixel between calls (no allocation per frame).
/// kInvalidArgument for invalid options or scene, a non-finite pose or a
/// camera outside the room.
Result<RgbdFrame> renderFrame(const Scene& scene, const PinholeCamera& camera,
                              const Eigen::Isometry3d& T_W_C, const SensorNoise& noise,
                              std::uint64_t noise_seed, const RenderOptions& options = {});

/// Kinect v1 intrinsics (640×480, fx = fy = 525, cx = 319.5, cy = 239.5)
/// scaled to width×height (tests use 160×120).
Result<PinholeCamera> kinectCamera(int width_px = 640, int height_px = 480);

}  // namespace semmap::synth
