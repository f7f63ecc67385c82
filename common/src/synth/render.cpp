#include "semmap/synth/render.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "random.h"
#include "ray_cast.h"
#include "semmap/core/parallel.h"

namespace semmap::synth {
namespace {

using Eigen::Vector3d;
using internal::unitFromHash;

constexpr double kAmbient = 0.35;
constexpr double kDiffuse = 0.65;

// Stream ids so each random effect of a pixel draws independent numbers.
constexpr std::uint64_t kDepthPairSalt = 0x64657074685F6E6Full;  // "depth_no"
enum Stream : std::uint64_t {
  kEdgeDropout = 1,
  kDarkDropout,
  kColorNoise0,  // + channel
};

enum PixelFlag : std::uint8_t { kGrazing = 1, kDark = 2 };

struct Scratch {
  std::vector<float> exact_depth;
  std::vector<std::array<float, 3>> shaded;
  std::vector<std::uint8_t> flags;
};

double valueNoise(const Vector3d& p, std::uint32_t seed) {
  const Eigen::Vector3d f = p.array().floor();
  const Eigen::Vector3d r = p - f;
  const Eigen::Vector3d w = r.array() * r.array() * (3.0 - 2.0 * r.array());  // smoothstep
  const auto lattice = [&](int dx, int dy, int dz) {
    const auto ix = static_cast<std::uint64_t>(static_cast<std::int64_t>(f.x()) + dx);
    const auto iy = static_cast<std::uint64_t>(static_cast<std::int64_t>(f.y()) + dy);
    const auto iz = static_cast<std::uint64_t>(static_cast<std::int64_t>(f.z()) + dz);
    return unitFromHash(internal::splitMix64(seed ^ (ix * 0x9E3779B97F4A7C15ull) ^
                                             (iy * 0xC2B2AE3D27D4EB4Full) ^
                                             (iz * 0x165667B19E3779F9ull)));
  };
  double acc = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = (corner >> 2) & 1;
    const double weight =
        (dx ? w.x() : 1.0 - w.x()) * (dy ? w.y() : 1.0 - w.y()) * (dz ? w.z() : 1.0 - w.z());
    acc += weight * lattice(dx, dy, dz);
  }
  return acc;
}

std::array<float, 3> albedoAt(const Material& m, const Vector3d& p) {
  double mix = 0.0;
  switch (m.texture) {
    case TextureKind::kUniform:
      return m.albedo_a;
    case TextureKind::kStripes: {
      const double x = p[std::clamp(m.axis, 0, 2)] / m.scale_m;
      mix = (x - std::floor(x)) < 0.5 ? 0.0 : 1.0;
      break;
    }
    case TextureKind::kChecker: {
      const auto cell = (p / m.scale_m).array().floor();
      const long long parity = static_cast<long long>(cell.x()) + static_cast<long long>(cell.y()) +
                               static_cast<long long>(cell.z());
      mix = (parity & 1) ? 1.0 : 0.0;
      break;
    }
    case TextureKind::kNoise:
      mix = valueNoise(p / m.scale_m, m.noise_seed);
      break;
  }
  std::array<float, 3> out;
  for (int c = 0; c < 3; ++c) {
    out[c] = static_cast<float>((1.0 - mix) * m.albedo_a[c] + mix * m.albedo_b[c]);
  }
  return out;
}

double quantise(double z, const SensorNoise& noise) {
  switch (noise.quantisation) {
    case DepthQuantisation::kNone:
      return z;
    case DepthQuantisation::kMillimetre:
      return std::round(z * 1000.0) / 1000.0;
    case DepthQuantisation::kDisparity: {
      if (z <= 0.0) return z;
      const double steps = std::round(noise.focal_baseline_px_m / z * noise.disparity_subpixel);
      if (steps <= 0.0) return 0.0;  // beyond the last disparity step: no reading
      return noise.focal_baseline_px_m * noise.disparity_subpixel / steps;
    }
  }
  return z;
}

Status checkProbability(double p, const char* field) {
  if (!std::isfinite(p) || p < 0.0 || p > 1.0) {
    return invalidArgumentError(std::string("SensorNoise.") + field + " must be in [0, 1], got " +
                                std::to_string(p));
  }
  return okStatus();
}

}  // namespace

std::string_view quantisationName(DepthQuantisation q) {
  switch (q) {
    case DepthQuantisation::kNone:
      return "none";
    case DepthQuantisation::kMillimetre:
      return "mm";
    case DepthQuantisation::kDisparity:
      return "disparity";
  }
  return "unknown";
}

SensorNoise SensorNoise::exact() {
  SensorNoise n;
  n.depth_noise = false;
  n.quantisation = DepthQuantisation::kNone;
  n.min_range_m = 0.01;
  n.max_range_m = 100.0;
  n.edge_dropout = false;
  n.grazing_dropout = false;
  n.dark_dropout = false;
  n.color_noise_sigma = 0.0;
  return n;
}

Status SensorNoise::validate() const {
  if (!std::isfinite(sigma_const_m) || sigma_const_m < 0.0 || !std::isfinite(sigma_quad_per_m) ||
      sigma_quad_per_m < 0.0) {
    return invalidArgumentError("SensorNoise sigma terms must be finite and ≥ 0, got " +
                                std::to_string(sigma_const_m) + " and " +
                                std::to_string(sigma_quad_per_m));
  }
  if (quantisation == DepthQuantisation::kDisparity &&
      (!std::isfinite(focal_baseline_px_m) || focal_baseline_px_m <= 0.0 ||
       disparity_subpixel <= 0)) {
    return invalidArgumentError(
        "SensorNoise disparity quantisation needs focal_baseline_px_m > 0 "
        "and disparity_subpixel > 0");
  }
  if (!std::isfinite(min_range_m) || !std::isfinite(max_range_m) || min_range_m <= 0.0 ||
      max_range_m <= min_range_m) {
    return invalidArgumentError(
        "SensorNoise range must satisfy 0 < min_range_m < max_range_m, got [" +
        std::to_string(min_range_m) + ", " + std::to_string(max_range_m) + "]");
  }
  if (!std::isfinite(edge_jump_fraction) || edge_jump_fraction <= 0.0) {
    return invalidArgumentError("SensorNoise.edge_jump_fraction must be > 0, got " +
                                std::to_string(edge_jump_fraction));
  }
  SEMMAP_RETURN_IF_ERROR(checkProbability(edge_dropout_prob, "edge_dropout_prob"));
  SEMMAP_RETURN_IF_ERROR(checkProbability(dark_dropout_prob, "dark_dropout_prob"));
  SEMMAP_RETURN_IF_ERROR(checkProbability(dark_albedo, "dark_albedo"));
  if (!std::isfinite(max_incidence_deg) || max_incidence_deg <= 0.0 || max_incidence_deg > 90.0) {
    return invalidArgumentError("SensorNoise.max_incidence_deg must be in (0, 90], got " +
                                std::to_string(max_incidence_deg));
  }
  if (!std::isfinite(color_noise_sigma) || color_noise_sigma < 0.0) {
    return invalidArgumentError("SensorNoise.color_noise_sigma must be ≥ 0, got " +
                                std::to_string(color_noise_sigma));
  }
  return okStatus();
}

Status RenderOptions::validate() const {
  if (num_threads < 0) {
    return invalidArgumentError("RenderOptions.num_threads must be ≥ 0, got " +
                                std::to_string(num_threads));
  }
  return okStatus();
}

Result<PinholeCamera> kinectCamera(int width_px, int height_px) {
  SEMMAP_ASSIGN_OR_RETURN(const PinholeCamera kinect,
                          PinholeCamera::create(640, 480, 525.0, 525.0, 319.5, 239.5));
  if (width_px == 640 && height_px == 480) return kinect;
  if (width_px <= 0 || height_px <= 0) {
    return invalidArgumentError("image size must be positive, got " + std::to_string(width_px) +
                                "x" + std::to_string(height_px));
  }
  return kinect.scaled(width_px, height_px);
}

Result<RgbdFrame> renderFrame(const Scene& scene, const PinholeCamera& camera,
                              const Eigen::Isometry3d& T_W_C, const SensorNoise& noise,
                              std::uint64_t noise_seed, const RenderOptions& options) {
  SEMMAP_RETURN_IF_ERROR(noise.validate());
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_RETURN_IF_ERROR(scene.validate());
  if (!T_W_C.matrix().allFinite()) return invalidArgumentError("T_W_C is not finite");
  const Eigen::Matrix3d R_W_C = T_W_C.linear();
  if ((R_W_C.transpose() * R_W_C - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6) {
    return invalidArgumentError("T_W_C rotation is not orthonormal");
  }
  const Eigen::Vector3d& eye = T_W_C.translation();
  if (std::abs(eye.x()) >= scene.room.half_extent_m.x() ||
      std::abs(eye.y()) >= scene.room.half_extent_m.y() || eye.z() <= 0.0 ||
      eye.z() >= scene.room.height_m) {
    return invalidArgumentError("camera at (" + std::to_string(eye.x()) + ", " +
                                std::to_string(eye.y()) + ", " + std::to_string(eye.z()) +
                                ") m is outside the room");
  }
  const int width = camera.width(), height = camera.height();
  if (width <= 0 || height <= 0) return invalidArgumentError("camera has an empty image size");

  const internal::RayCaster caster(scene);
  const std::size_t n_px = static_cast<std::size_t>(width) * height;
  // Pass 1 results that pass 2 needs (neighbours' exact depth for edges).
  // Reused across calls on the same thread: fresh 5 MB buffers per frame
  // cost more in page faults than the noise itself.
  // (Workers see their own thread_local instances, so they must use this
  // reference to the caller's.)
  thread_local Scratch caller_scratch;
  Scratch& scratch = caller_scratch;
  scratch.exact_depth.assign(n_px, 0.0f);
  scratch.shaded.resize(n_px);
  scratch.flags.assign(n_px, 0);

  RgbdFrame frame;
  frame.camera = camera;
  frame.T_W_C = T_W_C;
  frame.color.create(height, width, CV_8UC3);
  frame.depth_m.create(height, width, CV_32FC1);
  frame.labels.create(height, width, CV_16UC1);
  frame.instances.create(height, width, CV_16UC1);

  const Vector3d o_W = T_W_C.translation();
  const Vector3d light_W = Vector3d(0.3, 0.2, 1.0).normalized();
  const int threads = resolveThreadCount(options.num_threads);
  const double cos_max_incidence = std::cos(noise.max_incidence_deg * std::numbers::pi / 180.0);

  parallelFor(
      0, static_cast<std::size_t>(height), threads,
      [&](std::size_t row, int) {
        const int v = static_cast<int>(row);
        auto* labels = frame.labels.ptr<std::uint16_t>(v);
        auto* instances = frame.instances.ptr<std::uint16_t>(v);
        internal::SurfaceHit hit;
        for (int u = 0; u < width; ++u) {
          const std::size_t i = static_cast<std::size_t>(v) * width + u;
          // Unit-depth ray: the ray parameter t is the depth z along the axis.
          const Vector3d d_W = R_W_C * camera.rayAtUnitDepth(u, v);
          if (!caster.cast(o_W, d_W, 1e-9, hit)) {
            labels[u] = kIgnoreLabel;
            instances[u] = 0;
            scratch.shaded[i] = {0.0f, 0.0f, 0.0f};
            continue;
          }
          Vector3d n = hit.normal_W;
          if (n.dot(d_W) > 0.0) n = -n;
          scratch.exact_depth[i] = static_cast<float>(hit.t);
          const std::array<float, 3> albedo = albedoAt(*hit.material, hit.p_texture);
          std::uint8_t flags = 0;
          if (-n.dot(d_W) < cos_max_incidence * d_W.norm()) flags |= kGrazing;
          if (0.2126f * albedo[0] + 0.7152f * albedo[1] + 0.0722f * albedo[2] < noise.dark_albedo) {
            flags |= kDark;
          }
          scratch.flags[i] = flags;
          const double shade = kAmbient + kDiffuse * std::max(0.0, n.dot(light_W));
          for (int c = 0; c < 3; ++c) {
            scratch.shaded[i][c] = static_cast<float>(albedo[c] * shade * 255.0);
          }
          labels[u] = hit.class_id;
          instances[u] = hit.instance_id;
        }
      },
      4);

  parallelFor(
      0, static_cast<std::size_t>(height), threads,
      [&](std::size_t row, int) {
        const int v = static_cast<int>(row);
        auto* depth = frame.depth_m.ptr<float>(v);
        auto* color = frame.color.ptr<std::uint8_t>(v);
        auto* labels = frame.labels.ptr<std::uint16_t>(v);
        auto* instances = frame.instances.ptr<std::uint16_t>(v);
        const float* exact_row = scratch.exact_depth.data() + static_cast<std::size_t>(v) * width;
        // Box–Muller yields two normals: pixels 2k and 2k+1 of a row share one
        // draw (cos for the even, sin for the odd pixel), halving log/sincos.
        double pair_normal[2] = {0.0, 0.0};
        int cached_pair = -1;
        const auto depthNormal = [&](int u) {
          if (u / 2 != cached_pair) {
            cached_pair = u / 2;
            const std::uint64_t h = internal::hashCombine(
                noise_seed ^ kDepthPairSalt, static_cast<std::size_t>(v) * width + 2 * cached_pair);
            const double r =
                std::sqrt(-2.0 * std::log(1.0 - unitFromHash(internal::splitMix64(h))));
            const double theta = 2.0 * std::numbers::pi * unitFromHash(internal::splitMix64(h + 1));
            pair_normal[0] = r * std::cos(theta);
            pair_normal[1] = r * std::sin(theta);
          }
          return pair_normal[u & 1];
        };
        for (int u = 0; u < width; ++u) {
          const std::size_t i = static_cast<std::size_t>(v) * width + u;
          // One hash per pixel; each effect draws from its own stream of it.
          const std::uint64_t pixel_hash = internal::hashCombine(noise_seed, i);
          const auto draw = [pixel_hash](std::uint64_t stream) {
            return internal::splitMix64(pixel_hash + stream * 0x9E3779B97F4A7C15ull);
          };
          for (int c = 0; c < 3; ++c) {
            double value = scratch.shaded[i][c];
            if (noise.color_noise_sigma > 0.0) {
              value +=
                  noise.color_noise_sigma * internal::approxNormalFromHash(draw(kColorNoise0 + c));
            }
            color[3 * u + c] = static_cast<std::uint8_t>(std::clamp(value, 0.0, 255.0) + 0.5);
          }
          const double z_exact = exact_row[u];
          if (z_exact <= 0.0) {
            depth[u] = kInvalidDepth;
            continue;
          }
          double z = z_exact;
          if (noise.depth_noise) z += noise.depthSigmaM(z_exact) * depthNormal(u);
          z = quantise(z, noise);
          bool valid = z >= noise.min_range_m && z <= noise.max_range_m;
          if (valid && noise.edge_dropout) {
            const double limit = z_exact - noise.edge_jump_fraction * z_exact;
            const auto closer = [&](float zn) { return zn > 0.0f && zn < limit; };
            const bool behind_edge = (u > 0 && closer(exact_row[u - 1])) ||
                                     (u + 1 < width && closer(exact_row[u + 1])) ||
                                     (v > 0 && closer(exact_row[u - width])) ||
                                     (v + 1 < height && closer(exact_row[u + width]));
            valid = !behind_edge || unitFromHash(draw(kEdgeDropout)) >= noise.edge_dropout_prob;
          }
          if (valid && noise.grazing_dropout) valid = !(scratch.flags[i] & kGrazing);
          if (valid && noise.dark_dropout && (scratch.flags[i] & kDark)) {
            valid = unitFromHash(draw(kDarkDropout)) >= noise.dark_dropout_prob;
          }
          depth[u] = valid ? static_cast<float>(z) : kInvalidDepth;
          if (!valid && noise.invalid_labels == InvalidDepthLabels::kIgnore) {
            labels[u] = kIgnoreLabel;
            instances[u] = 0;
          }
        }
      },
      4);
  return frame;
}

}  // namespace semmap::synth
