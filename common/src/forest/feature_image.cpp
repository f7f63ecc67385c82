#include "semmap/forest/feature_image.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <numbers>
#include <string>

#include <opencv2/imgproc.hpp>

#include "semmap/core/parallel.h"
#include "semmap/forest/features.h"

namespace semmap {

Status FloorOptions::validate() const {
  if (up_W.has_value() && !(up_W->allFinite() && up_W->norm() > 1e-9)) {
    return invalidArgumentError("floor: the up axis must be a finite non-zero vector");
  }
  if (floor_height_m.has_value()) {
    if (!up_W.has_value()) {
      return invalidArgumentError("floor: a floor height needs the up axis it is measured along");
    }
    if (!std::isfinite(*floor_height_m)) {
      return invalidArgumentError("floor: the floor height must be finite");
    }
  }
  if (!(max_plane_angle_deg > 0.0 && max_plane_angle_deg < 90.0)) {
    return invalidArgumentError("floor: max_plane_angle_deg must be in (0, 90), got " +
                                std::to_string(max_plane_angle_deg));
  }
  return okStatus();
}

Status GeometrySpec::validate() const {
  if ((planes & ~(kGeometryNormalCamera | kGeometryNormalWorld | kGeometryHeight |
                  kGeometryVariation)) != 0) {
    return invalidArgumentError("geometry: unknown plane bits " + std::to_string(planes));
  }
  SEMMAP_RETURN_IF_ERROR(normals.validate());
  return floor.validate();
}

Result<FeatureImage> FeatureImage::create(const RgbdFrame& frame, const GeometrySpec& geometry,
                                          int threads) {
  FeatureImage img;
  SEMMAP_RETURN_IF_ERROR(img.assign(frame, geometry, threads));
  // A one-off image (the trainer holds hundreds) keeps no working buffers.
  img.normal_scratch_ = NormalScratch{};
  img.normal_bins_ = {};
  img.floor_votes_ = {};
  img.floor_bin_ = {};
  return img;
}

Status FeatureImage::assign(const RgbdFrame& frame, const GeometrySpec& geometry, int threads) {
  SEMMAP_RETURN_IF_ERROR(assign(frame.color, frame.depth_m, threads));
  if (geometry.planes == 0) return okStatus();
  const Status s = computeGeometry(frame, geometry, std::max(1, threads));
  if (!s.isOk()) {
    width_ = 0;
    height_ = 0;
    geometry_planes_ = 0;
  }
  return s;
}

namespace {

// The dominant plane's normal among the world normals (x, y, z planes; kInvalidProbeValue
// where none): the mean of the normals in the most populated cell of a
// 24 × 12 (azimuth × polar angle) histogram over the sphere, refined once
// by the mean of the normals within `cos_max` of it. Every second pixel in
// x and y: the histogram needs the shape of the distribution, not every
// vote. std::nullopt when the frame has no normal. The cells (acos, atan2)
// are found in parallel into `bins`, the sums run in pixel order as one
// pass would.
std::optional<Eigen::Vector3d> dominantNormal(const float* nx, const float* ny, const float* nz,
                                              std::size_t w, std::size_t h, double cos_max,
                                              int threads, std::vector<std::int16_t>& bins) {
  constexpr int kAz = 24, kPolar = 12;
  const std::size_t sw = (w + 1) / 2, sh = (h + 1) / 2;
  bins.resize(sw * sh);
  parallelFor(
      0, sh, threads,
      [&](std::size_t sy, int) {
        std::int16_t* out = bins.data() + sy * sw;
        for (std::size_t sx = 0; sx < sw; ++sx) {
          const std::size_t i = 2 * sy * w + 2 * sx;
          if (nx[i] >= kInvalidProbeValue) {
            out[sx] = -1;
            continue;
          }
          const Eigen::Vector3d n(nx[i], ny[i], nz[i]);
          const double polar = std::acos(std::clamp(n.z(), -1.0, 1.0));
          const double az = std::atan2(n.y(), n.x()) + std::numbers::pi;
          const int pi = std::min(kPolar - 1, static_cast<int>(polar / std::numbers::pi * kPolar));
          const int ai = std::min(kAz - 1, static_cast<int>(az / (2.0 * std::numbers::pi) * kAz));
          out[sx] = static_cast<std::int16_t>(pi * kAz + ai);
        }
      },
      std::max<std::size_t>(1, sh / (8 * static_cast<std::size_t>(threads))));
  double sums[kAz * kPolar * 4] = {};
  for (std::size_t sy = 0; sy < sh; ++sy) {
    for (std::size_t sx = 0; sx < sw; ++sx) {
      const int bin = bins[sy * sw + sx];
      if (bin < 0) continue;
      const std::size_t i = 2 * sy * w + 2 * sx;
      const Eigen::Vector3d n(nx[i], ny[i], nz[i]);
      double* cell = &sums[static_cast<std::size_t>(bin) * 4];
      cell[0] += n.x();
      cell[1] += n.y();
      cell[2] += n.z();
      cell[3] += 1.0;
    }
  }
  std::size_t best = 0;
  for (std::size_t c = 1; c < static_cast<std::size_t>(kAz * kPolar); ++c)
    if (sums[c * 4 + 3] > sums[best * 4 + 3]) best = c;
  if (sums[best * 4 + 3] < 1.0) return std::nullopt;
  Eigen::Vector3d up(sums[best * 4], sums[best * 4 + 1], sums[best * 4 + 2]);
  if (!(up.norm() > 1e-9)) return std::nullopt;
  up.normalize();
  Eigen::Vector3d refined = Eigen::Vector3d::Zero();
  for (std::size_t sy = 0; sy < sh; ++sy) {
    for (std::size_t sx = 0; sx < sw; ++sx) {
      if (bins[sy * sw + sx] < 0) continue;
      const std::size_t i = 2 * sy * w + 2 * sx;
      const Eigen::Vector3d n(nx[i], ny[i], nz[i]);
      if (n.dot(up) >= cos_max) refined += n;
    }
  }
  if (refined.norm() > 1e-9) up = refined.normalized();
  return up;
}

}  // namespace

Status FeatureImage::computeGeometry(const RgbdFrame& frame, const GeometrySpec& spec,
                                     int threads) {
  SEMMAP_RETURN_IF_ERROR(spec.validate());
  const int w = width_, h = height_;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  if ((spec.planes & kGeometryWorldFrame) != 0 && !frame.T_W_C.has_value()) {
    return invalidArgumentError(
        "feature image: frame '" + frame.name +
        "' has no pose T_W_C, but the forest's features need the world frame (world normal or "
        "height above the floor); label pose-less frames with a camera-frame forest");
  }
  if (frame.camera.width() != w || frame.camera.height() != h) {
    return invalidArgumentError(
        "feature image: the geometric features need the frame's camera, "
        "which is " +
        std::to_string(frame.camera.width()) + "x" + std::to_string(frame.camera.height()) +
        " for a " + std::to_string(w) + "x" + std::to_string(h) + " image");
  }
  const cv::Mat depth(h, w, CV_32FC1, depth_.data());
  // Rows per task of the per-pixel passes.
  const std::size_t grain = std::max<std::size_t>(
      1, static_cast<std::size_t>(h) / (16 * static_cast<std::size_t>(threads)));
  // Normals are needed by every group but the height, and by the floor
  // estimate when the floor is not given.
  const bool need_normals =
      (spec.planes & (kGeometryNormalCamera | kGeometryNormalWorld | kGeometryVariation)) != 0 ||
      ((spec.planes & kGeometryHeight) != 0 &&
       !(spec.floor.up_W.has_value() && spec.floor.floor_height_m.has_value()));
  const bool keep_camera = (spec.planes & kGeometryNormalCamera) != 0;
  const bool keep_world = (spec.planes & kGeometryNormalWorld) != 0;
  // World normals are needed for the world planes and the floor estimate.
  const bool need_world_normals = need_normals && (keep_world || (spec.planes & kGeometryHeight));
  auto plane = [&](GeometryPlane p) -> float* {
    auto& v = planes_[static_cast<std::size_t>(p)];
    v.resize(n);  // keeps the allocation when the size is unchanged
    return v.data();
  };
  if (need_normals) {
    // Straight into the planes, the world rotation and the variation in
    // the same per-pixel pass.
    NormalPlanes out;
    out.invalid = kInvalidProbeValue;
    if (keep_camera) {
      out.camera[0] = plane(GeometryPlane::kNormalCameraX);
      out.camera[1] = plane(GeometryPlane::kNormalCameraY);
      out.camera[2] = plane(GeometryPlane::kNormalCameraZ);
    }
    if (need_world_normals) {
      out.world[0] = plane(GeometryPlane::kNormalWorldX);
      out.world[1] = plane(GeometryPlane::kNormalWorldY);
      out.world[2] = plane(GeometryPlane::kNormalWorldZ);
      out.R_W_C = frame.T_W_C->rotation().cast<float>();
    }
    if ((spec.planes & kGeometryVariation) != 0) out.variation = plane(GeometryPlane::kVariation);
    SEMMAP_RETURN_IF_ERROR(
        normalPlanes(depth, frame.camera, spec.normals, threads, normal_scratch_, out));
  }
  if ((spec.planes & kGeometryHeight) != 0) {
    const double cos_max = std::cos(spec.floor.max_plane_angle_deg * std::numbers::pi / 180.0);
    const float* wx = need_world_normals ? planes_[3].data() : nullptr;
    const float* wy = need_world_normals ? planes_[4].data() : nullptr;
    const float* wz = need_world_normals ? planes_[5].data() : nullptr;
    Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    if (spec.floor.up_W.has_value()) {
      up = spec.floor.up_W->normalized();
    } else {
      const auto estimated =
          dominantNormal(wx, wy, wz, static_cast<std::size_t>(w), static_cast<std::size_t>(h),
                         cos_max, threads, normal_bins_);
      if (estimated.has_value()) up = *estimated;
    }
    // Height of each pixel's point along up: up·(R p_C + t) = (Rᵀup)·p_C + up·t,
    // p_C = backProject(x, y, d) (its rays tabled per column and row
    // without distortion: the same doubles).
    const Eigen::Isometry3d& T = *frame.T_W_C;
    const Eigen::Vector3d up_C = T.rotation().transpose() * up;
    const double offset = up.dot(T.translation());
    const PinholeCamera& cam = frame.camera;
    const bool distorted = cam.hasDistortion();
    std::vector<double>& rx = normal_scratch_.ray_x;
    std::vector<double>& ry = normal_scratch_.ray_y;
    if (!distorted) fillRays(cam, rx, ry);
    // The height of a pixel with valid depth d, before the floor is taken off.
    auto height_at = [&](int x, int y, float d) -> float {
      if (!distorted) {
        const double dd = d;
        const Eigen::Vector3d p_C(dd * rx[static_cast<std::size_t>(x)],
                                  dd * ry[static_cast<std::size_t>(y)], dd * 1.0);
        return static_cast<float>(up_C.dot(p_C) + offset);
      }
      return static_cast<float>(up_C.dot(cam.backProject(x, y, d)) + offset);
    };
    double floor = 0.0;
    if (spec.floor.floor_height_m.has_value()) {
      floor = *spec.floor.floor_height_m;
    } else {
      // The most populated 2 cm bin of the heights of the pixels facing up.
      std::vector<std::pair<float, int>>& up_facing = floor_votes_;
      up_facing.clear();
      for (std::size_t yy = 0; yy < static_cast<std::size_t>(h); yy += 2) {
        for (std::size_t xx = 0; xx < static_cast<std::size_t>(w); xx += 2) {
          const std::size_t i = yy * w + xx;
          if (wx == nullptr || wx[i] >= kInvalidProbeValue || !(depth_[i] > 0.0f)) continue;
          if (up.dot(Eigen::Vector3d(wx[i], wy[i], wz[i])) < cos_max) continue;
          const float height = height_at(static_cast<int>(xx), static_cast<int>(yy), depth_[i]);
          if (height >= kInvalidProbeValue) continue;
          up_facing.emplace_back(height, static_cast<int>(std::floor(height / 0.02f)));
        }
      }
      if (!up_facing.empty()) {
        std::sort(up_facing.begin(), up_facing.end(),
                  [](const auto& a, const auto& b) { return a.second < b.second; });
        std::size_t best_begin = 0, best_len = 0;
        for (std::size_t i = 0; i < up_facing.size();) {
          std::size_t j = i;
          while (j < up_facing.size() && up_facing[j].second == up_facing[i].second) ++j;
          if (j - i > best_len) {
            best_len = j - i;
            best_begin = i;
          }
          i = j;
        }
        std::vector<float>& bin = floor_bin_;
        bin.clear();
        for (std::size_t i = best_begin; i < best_begin + best_len; ++i)
          bin.push_back(up_facing[i].first);
        std::nth_element(bin.begin(), bin.begin() + static_cast<std::ptrdiff_t>(bin.size() / 2),
                         bin.end());
        floor = bin[bin.size() / 2];
      }
    }
    const auto floor_f = static_cast<float>(floor);
    float* height = plane(GeometryPlane::kHeight);
    parallelFor(
        0, static_cast<std::size_t>(h), threads,
        [&](std::size_t row, int) {
          const int y = static_cast<int>(row);
          const float* d = depth_.data() + row * static_cast<std::size_t>(w);
          float* out = height + row * static_cast<std::size_t>(w);
          for (int x = 0; x < w; ++x) {
            if (!(d[x] > 0.0f)) {
              out[x] = kInvalidProbeValue;
              continue;
            }
            const float value = height_at(x, y, d[x]);
            out[x] = value < kInvalidProbeValue ? value - floor_f : value;
          }
        },
        grain);
    up_W_ = up;
    floor_height_m_ = floor;
  }
  geometry_planes_ = spec.planes;
  return okStatus();
}

Result<FeatureImage> FeatureImage::create(const RgbdFrame& frame) {
  return create(frame.color, frame.depth_m);
}

Result<FeatureImage> FeatureImage::create(const cv::Mat& color_rgb, const cv::Mat& depth_m) {
  FeatureImage img;
  SEMMAP_RETURN_IF_ERROR(img.assign(color_rgb, depth_m));
  return img;
}

Status FeatureImage::assign(const RgbdFrame& frame, int threads) {
  return assign(frame.color, frame.depth_m, threads);
}

Status FeatureImage::assign(const cv::Mat& color_rgb, const cv::Mat& depth_m, int threads) {
  width_ = 0;
  height_ = 0;
  geometry_planes_ = 0;
  if (color_rgb.empty() || color_rgb.type() != CV_8UC3) {
    return invalidArgumentError("feature image: colour must be a non-empty CV_8UC3 RGB image");
  }
  if (depth_m.empty() || depth_m.type() != CV_32FC1) {
    return invalidArgumentError(
        "feature image: depth must be a non-empty CV_32FC1 image in metres");
  }
  if (color_rgb.size() != depth_m.size()) {
    return invalidArgumentError("feature image: colour is " + std::to_string(color_rgb.cols) + "x" +
                                std::to_string(color_rgb.rows) + " but depth is " +
                                std::to_string(depth_m.cols) + "x" + std::to_string(depth_m.rows));
  }
  const std::int64_t pixels = static_cast<std::int64_t>(depth_m.cols) * depth_m.rows;
  if (pixels > kMaxFeatureImagePixels) {
    return invalidArgumentError("feature image: " + std::to_string(pixels) +
                                " pixels exceed the limit of " +
                                std::to_string(kMaxFeatureImagePixels));
  }
  const int w = depth_m.cols;
  const int h = depth_m.rows;
  // resize() keeps the allocation when the size is unchanged, and the Lab
  // conversion writes straight into lab_ (a Mat header over it of the
  // right size and type is not reallocated by cvtColor).
  lab_.resize(static_cast<std::size_t>(pixels) * 3);
  depth_.resize(static_cast<std::size_t>(pixels));
  cv::Mat lab(h, w, CV_8UC3, lab_.data());
  try {
    cv::cvtColor(color_rgb, lab, cv::COLOR_RGB2Lab);
  } catch (const std::exception& e) {
    return invalidArgumentError(std::string("feature image: Lab conversion failed: ") + e.what());
  }
  if (lab.data != lab_.data()) {
    return internalError("feature image: the Lab conversion did not write in place");
  }
  // Per row: the valid depth and the row's prefix sums (rows are
  // independent); then the vertical prefix per strip of columns, cell =
  // above + row prefix exactly as one sequential pass adds them, so the
  // sums do not depend on `threads`.
  const std::size_t stride = static_cast<std::size_t>(w) + 1;
  // Every cell is written below except row 0, the zero border.
  integral_.resize(stride * (static_cast<std::size_t>(h) + 1));
  std::fill(integral_.begin(), integral_.begin() + static_cast<std::ptrdiff_t>(stride),
            IntegralCell{});
  threads = std::max(1, threads);
  const std::size_t grain = std::max<std::size_t>(
      1, static_cast<std::size_t>(h) / (16 * static_cast<std::size_t>(threads)));
  parallelFor(
      0, static_cast<std::size_t>(h), threads,
      [&](std::size_t row, int) {
        const int y = static_cast<int>(row);
        const float* d_in = depth_m.ptr<float>(y);
        float* d_row = depth_.data() + row * static_cast<std::size_t>(w);
        for (int x = 0; x < w; ++x) {
          // Anything not strictly positive and finite counts as invalid, so a
          // stray NaN can never enter the sums.
          const float d = d_in[x];
          d_row[x] = (d > 0.0f && d < 1e30f) ? d : 0.0f;
        }
        IntegralCell row_sum;
        IntegralCell* cur = integral_.data() + (row + 1) * stride;
        cur[0] = IntegralCell{};
        const std::uint8_t* lab_row = lab_.data() + row * static_cast<std::size_t>(w) * 3;
        for (int x = 0; x < w; ++x) {
          const float d = d_row[x];
          row_sum.depth_m += static_cast<double>(d);
          row_sum.count += d > 0.0f ? 1u : 0u;
          row_sum.l += lab_row[3 * x];
          row_sum.a += lab_row[3 * x + 1];
          row_sum.b += lab_row[3 * x + 2];
          cur[x + 1] = row_sum;
        }
      },
      grain);
  constexpr std::size_t kStripCells = 64;
  parallelFor(0, (stride - 1 + kStripCells - 1) / kStripCells, threads,
              [&](std::size_t strip, int) {
                const std::size_t c0 = 1 + strip * kStripCells;
                const std::size_t c1 = std::min(stride, c0 + kStripCells);
                for (std::size_t y = 1; y <= static_cast<std::size_t>(h); ++y) {
                  const IntegralCell* above = integral_.data() + (y - 1) * stride;
                  IntegralCell* cur = integral_.data() + y * stride;
                  for (std::size_t x = c0; x < c1; ++x) {
                    IntegralCell& c = cur[x];
                    const IntegralCell& up = above[x];
                    c.depth_m = up.depth_m + c.depth_m;
                    c.count = up.count + c.count;
                    c.l = up.l + c.l;
                    c.a = up.a + c.a;
                    c.b = up.b + c.b;
                  }
                }
              });
  width_ = w;
  height_ = h;
  return okStatus();
}

BoxSums FeatureImage::boxSums(int x0, int y0, int x1, int y1) const {
  const IntegralCell& p11 = cell(x1, y1);
  const IntegralCell& p01 = cell(x0, y1);
  const IntegralCell& p10 = cell(x1, y0);
  const IntegralCell& p00 = cell(x0, y0);
  BoxSums s;
  s.depth_m = (p11.depth_m - p01.depth_m) - (p10.depth_m - p00.depth_m);
  // Unsigned wrap-around cancels: the true box sum fits in 32 bits.
  s.count = p11.count - p01.count - p10.count + p00.count;
  s.lab[0] = p11.l - p01.l - p10.l + p00.l;
  s.lab[1] = p11.a - p01.a - p10.a + p00.a;
  s.lab[2] = p11.b - p01.b - p10.b + p00.b;
  return s;
}

}  // namespace semmap
