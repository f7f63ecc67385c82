#include "semmap/map/map_view.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "semmap/core/parallel.h"

namespace semmap {

namespace {

constexpr int kKeyCenter = 32768;

bool finitePose(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

/// Image rows [begin, end) handled by band `b` of `bands`.
std::pair<int, int> bandRows(int height, int bands, int b) {
  return {height * b / bands, height * (b + 1) / bands};
}

}  // namespace

Status BackProjectionOptions::validate() const {
  if (threads < 0 || threads > 256) {
    return invalidArgumentError("back-projection threads " + std::to_string(threads) + " is not in 0..256");
  }
  return okStatus();
}

Status ViewRenderOptions::validate() const {
  if (!(min_depth_m > 0.0f) || !(max_depth_m > min_depth_m) || !std::isfinite(max_depth_m)) {
    return invalidArgumentError("render depth range [" + std::to_string(min_depth_m) + ", " +
                                std::to_string(max_depth_m) + "] m is not a positive finite interval");
  }
  if (!(splat_scale >= 0.5f && splat_scale <= 4.0f)) {
    return invalidArgumentError("render splat_scale " + std::to_string(splat_scale) + " is not in [0.5, 4]");
  }
  if (threads < 0 || threads > 256) {
    return invalidArgumentError("render threads " + std::to_string(threads) + " is not in 0..256");
  }
  return okStatus();
}

Result<BackProjection> backProject(const MapIndex& index, const PinholeCamera& camera,
                                   const Eigen::Isometry3d& T_W_C, const cv::Mat& depth_m,
                                   const BackProjectionOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (depth_m.empty() || depth_m.type() != CV_32FC1) {
    return invalidArgumentError("back-projection needs a CV_32FC1 depth image in metres");
  }
  if (depth_m.cols != camera.width() || depth_m.rows != camera.height()) {
    return invalidArgumentError("back-projection depth image is " + std::to_string(depth_m.cols) + "x" +
                                std::to_string(depth_m.rows) + " but the camera is " +
                                std::to_string(camera.width()) + "x" + std::to_string(camera.height()));
  }
  if (!finitePose(T_W_C)) return invalidArgumentError("back-projection pose T_W_C is not finite");

  const int width = depth_m.cols;
  const int height = depth_m.rows;
  const int n = index.numClasses();
  BackProjection out;
  out.labels = cv::Mat(height, width, CV_16UC1, cv::Scalar(kIgnoreLabel));
  out.confidence = cv::Mat(height, width, CV_32FC1, cv::Scalar(0.0f));
  if (options.with_distributions) out.distributions = ClassProbabilityImage::create(width, height, n);

  // The same float arithmetic as SemanticMap::integrate (unit rays in
  // float, R and t in float, OctoMap's floor in double), so a pixel of a
  // fused frame finds exactly the voxel it was fused into, also for
  // surfaces lying on voxel boundaries.
  const Eigen::Matrix3f R = T_W_C.rotation().cast<float>();
  const Eigen::Vector3f t = T_W_C.translation().cast<float>();
  const double inv_res = 1.0 / index.voxelSizeM();
  const bool distorted = camera.hasDistortion();
  std::vector<float> rays_xy;
  if (distorted) {
    rays_xy.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 2);
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const Eigen::Vector3d ray = camera.rayAtUnitDepth(u, v);
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
        rays_xy[2 * i] = static_cast<float>(ray.x());
        rays_xy[2 * i + 1] = static_cast<float>(ray.y());
      }
    }
  }
  const double fx = camera.fx(), fy = camera.fy(), cx = camera.cx(), cy = camera.cy();
  const int threads = std::min(resolveThreadCount(options.threads), height);

  std::vector<std::size_t> with_depth(static_cast<std::size_t>(threads), 0);
  std::vector<std::size_t> found(static_cast<std::size_t>(threads), 0);
  parallelFor(0, static_cast<std::size_t>(threads), threads, [&](std::size_t band, int) {
    const auto [row_begin, row_end] = bandRows(height, threads, static_cast<int>(band));
    std::uint64_t cached_block = ~std::uint64_t{0};
    const std::int32_t* slots = nullptr;
    std::size_t local_depth = 0, local_found = 0;
    for (int v = row_begin; v < row_end; ++v) {
      const float* depth_row = depth_m.ptr<float>(v);
      auto* label_row = out.labels.ptr<std::uint16_t>(v);
      auto* conf_row = out.confidence.ptr<float>(v);
      const float ry = static_cast<float>((v - cy) / fy);
      for (int u = 0; u < width; ++u) {
        const float d = depth_row[u];
        if (!(d > 0.0f) || !std::isfinite(d)) continue;
        ++local_depth;
        float rx, ryy;
        if (distorted) {
          const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
          rx = rays_xy[2 * i];
          ryy = rays_xy[2 * i + 1];
        } else {
          rx = static_cast<float>((u - cx) / fx);
          ryy = ry;
        }
        const Eigen::Vector3f p_W = R * Eigen::Vector3f(d * rx, d * ryy, d) + t;
        std::uint32_t key[3];
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
          // floor without a libm call (the map's toKey does the same).
          const double k = static_cast<double>(p_W[a]) * inv_res;
          if (!(k > -32768.0 && k < 32768.0)) {
            inside = false;
            break;
          }
          int i = static_cast<int>(k);
          if (k < static_cast<double>(i)) --i;
          key[a] = static_cast<std::uint32_t>(i + kKeyCenter);
        }
        if (!inside) continue;
        const std::uint64_t block = static_cast<std::uint64_t>(key[0] >> MapIndex::kBlockShift) |
                                    (static_cast<std::uint64_t>(key[1] >> MapIndex::kBlockShift) << 16) |
                                    (static_cast<std::uint64_t>(key[2] >> MapIndex::kBlockShift) << 32);
        if (block != cached_block) {
          cached_block = block;
          slots = index.blockSlots(key[0] >> MapIndex::kBlockShift, key[1] >> MapIndex::kBlockShift,
                                   key[2] >> MapIndex::kBlockShift);
        }
        if (slots == nullptr) continue;
        constexpr std::uint32_t kMask = MapIndex::kBlockSide - 1;
        const std::uint32_t local = (key[0] & kMask) | ((key[1] & kMask) << MapIndex::kBlockShift) |
                                    ((key[2] & kMask) << (2 * MapIndex::kBlockShift));
        const std::int32_t vi = slots[local];
        if (vi < 0) continue;
        ++local_found;
        const IndexedVoxel& voxel = index.voxels()[static_cast<std::size_t>(vi)];
        label_row[u] = voxel.label;
        conf_row[u] = voxel.confidence;
        if (options.with_distributions) {
          voxel.node->probabilities(n, out.distributions.pixel(u, v));
          out.distributions.setValid(u, v, true);
        }
      }
    }
    with_depth[band] = local_depth;
    found[band] = local_found;
  });
  for (int b = 0; b < threads; ++b) {
    out.pixels_with_depth += with_depth[static_cast<std::size_t>(b)];
    out.pixels_found += found[static_cast<std::size_t>(b)];
  }
  return out;
}

Result<RenderedView> renderView(const MapIndex& index, const PinholeCamera& camera,
                                const Eigen::Isometry3d& T_W_C, const ViewRenderOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (!finitePose(T_W_C)) return invalidArgumentError("render pose T_W_C is not finite");
  const int width = camera.width();
  const int height = camera.height();
  const Eigen::Isometry3d T_C_W = T_W_C.inverse();
  const Eigen::Matrix3f R = T_C_W.linear().cast<float>();
  const Eigen::Vector3f t = T_C_W.translation().cast<float>();
  const float fx = static_cast<float>(camera.fx()), fy = static_cast<float>(camera.fy());
  const float cx = static_cast<float>(camera.cx()), cy = static_cast<float>(camera.cy());
  const float zmin = options.min_depth_m, zmax = options.max_depth_m;
  const float half_m = options.splat_scale * 0.5f * static_cast<float>(index.voxelSizeM());

  // Cull whole blocks: all corners behind the near plane, beyond the far
  // plane, or (when all are in front) projecting outside the image.
  std::vector<std::uint32_t> candidate_blocks;
  const auto& blocks = index.blocks();
  candidate_blocks.reserve(blocks.size());
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    const MapIndex::Block& block = blocks[b];
    int near_count = 0, far_count = 0;
    float umin = std::numeric_limits<float>::max(), umax = -umin, vmin = umin, vmax = -umin;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3f corner((c & 1) ? block.max_W.x() : block.min_W.x(),
                                   (c & 2) ? block.max_W.y() : block.min_W.y(),
                                   (c & 4) ? block.max_W.z() : block.min_W.z());
      const Eigen::Vector3f p = R * corner + t;
      if (p.z() < zmin) {
        ++near_count;
        continue;
      }
      if (p.z() > zmax) ++far_count;
      const float u = fx * p.x() / p.z() + cx, v = fy * p.y() / p.z() + cy;
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    if (near_count == 8 || far_count == 8) continue;
    // The splat of a voxel reaches past its centre's projection; blocks are
    // culled on their corners, which already bound every voxel's splat
    // except for its margin, so allow a margin of one block.
    if (near_count == 0) {
      const float margin = 0.5f * (umax - umin) + 2.0f;
      if (umax < -margin || umin > static_cast<float>(width) + margin || vmax < -margin ||
          vmin > static_cast<float>(height) + margin) {
        continue;
      }
    }
    candidate_blocks.push_back(static_cast<std::uint32_t>(b));
  }

  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  std::vector<float> zbuf(pixels, std::numeric_limits<float>::infinity());
  std::vector<std::int32_t> winner(pixels, -1);
  const int threads = std::min(resolveThreadCount(options.threads), height);
  std::vector<std::size_t> drawn(static_cast<std::size_t>(threads), 0);
  const auto& voxels = index.voxels();
  parallelFor(0, static_cast<std::size_t>(threads), threads, [&](std::size_t band, int) {
    const auto [row_begin, row_end] = bandRows(height, threads, static_cast<int>(band));
    std::size_t local_drawn = 0;
    for (const std::uint32_t b : candidate_blocks) {
      const MapIndex::Block& block = blocks[b];
      for (std::uint32_t i = block.first; i < block.first + block.count; ++i) {
        const Eigen::Vector3f p = R * voxels[i].center_W + t;
        const float z = p.z();
        if (z < zmin || z > zmax) continue;
        const float inv_z = 1.0f / z;
        const float u = fx * p.x() * inv_z + cx, v = fy * p.y() * inv_z + cy;
        const float hu = half_m * fx * inv_z, hv = half_m * fy * inv_z;
        // Pixels whose centres lie within [u − hu, u + hu] (pixel centres at
        // integers, SPEC §1 / PinholeCamera).
        const int y0 = std::max(row_begin, static_cast<int>(std::ceil(v - hv)));
        const int y1 = std::min(row_end - 1, static_cast<int>(std::floor(v + hv)));
        if (y0 > y1) continue;
        const int x0 = std::max(0, static_cast<int>(std::ceil(u - hu)));
        const int x1 = std::min(width - 1, static_cast<int>(std::floor(u + hu)));
        if (x0 > x1) continue;
        ++local_drawn;
        for (int y = y0; y <= y1; ++y) {
          float* zrow = zbuf.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
          std::int32_t* wrow = winner.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
          for (int x = x0; x <= x1; ++x) {
            if (z < zrow[x]) {
              zrow[x] = z;
              wrow[x] = static_cast<std::int32_t>(i);
            }
          }
        }
      }
    }
    drawn[band] = local_drawn;
  });

  // Visibility is decided on voxel centres; the depth written is where the
  // pixel's ray enters the winning voxel's cube (slab test in the world
  // frame), which follows the surface within the cube instead of jumping by
  // up to a voxel between centres on oblique surfaces. Pixels of the splat
  // margin whose ray misses the cube keep the centre's depth.
  RenderedView out;
  out.labels = cv::Mat(height, width, CV_16UC1, cv::Scalar(kIgnoreLabel));
  out.confidence = cv::Mat(height, width, CV_32FC1, cv::Scalar(0.0f));
  out.depth_m = cv::Mat(height, width, CV_32FC1, cv::Scalar(0.0f));
  const Eigen::Matrix3f R_W_C = T_W_C.linear().cast<float>();
  const Eigen::Vector3f o_W = T_W_C.translation().cast<float>();
  const float voxel_half = static_cast<float>(0.5 * index.voxelSizeM());
  std::vector<std::size_t> covered(static_cast<std::size_t>(threads), 0);
  parallelFor(0, static_cast<std::size_t>(threads), threads, [&](std::size_t band, int) {
    const auto [row_begin, row_end] = bandRows(height, threads, static_cast<int>(band));
    std::size_t local_covered = 0;
    for (int y = row_begin; y < row_end; ++y) {
      auto* label_row = out.labels.ptr<std::uint16_t>(y);
      auto* conf_row = out.confidence.ptr<float>(y);
      auto* depth_row = out.depth_m.ptr<float>(y);
      const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
      const float ry = (static_cast<float>(y) - cy) / fy;
      for (int x = 0; x < width; ++x) {
        const std::int32_t w = winner[row + static_cast<std::size_t>(x)];
        if (w < 0) continue;
        const IndexedVoxel& voxel = voxels[static_cast<std::size_t>(w)];
        label_row[x] = voxel.label;
        conf_row[x] = voxel.confidence;
        // Ray p(s) = o + s·dir with dir = R (rx, ry, 1): s is the camera z.
        const Eigen::Vector3f dir = R_W_C * Eigen::Vector3f((static_cast<float>(x) - cx) / fx, ry, 1.0f);
        float s_in = 0.0f, s_out = std::numeric_limits<float>::max();
        for (int a = 0; a < 3; ++a) {
          const float lo = voxel.center_W[a] - voxel_half - o_W[a];
          const float hi = voxel.center_W[a] + voxel_half - o_W[a];
          if (std::abs(dir[a]) < 1e-9f) {
            if (lo > 0.0f || hi < 0.0f) s_in = s_out + 1.0f;
            continue;
          }
          float s0 = lo / dir[a], s1 = hi / dir[a];
          if (s0 > s1) std::swap(s0, s1);
          s_in = std::max(s_in, s0);
          s_out = std::min(s_out, s1);
        }
        const float z_center = zbuf[row + static_cast<std::size_t>(x)];
        depth_row[x] = (s_in <= s_out && s_in > 0.0f) ? 0.5f * (s_in + s_out) : z_center;
        ++local_covered;
      }
    }
    covered[band] = local_covered;
  });
  for (const std::size_t c : covered) out.pixels_covered += c;
  // A voxel straddling two bands is counted once per band it reaches.
  std::size_t total_drawn = 0;
  for (const std::size_t d : drawn) total_drawn += d;
  out.voxels_drawn = total_drawn;
  return out;
}

cv::Mat colorizeLabels(const cv::Mat& labels, const ClassTable& classes) {
  cv::Mat out(labels.rows, labels.cols, CV_8UC3, cv::Scalar(0, 0, 0));
  if (labels.type() != CV_16UC1) return out;
  for (int y = 0; y < labels.rows; ++y) {
    const auto* in = labels.ptr<std::uint16_t>(y);
    auto* px = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < labels.cols; ++x) {
      if (in[x] == kIgnoreLabel || in[x] >= classes.size()) continue;
      const auto rgb = classes.color(in[x]);
      px[x] = cv::Vec3b(rgb[0], rgb[1], rgb[2]);
    }
  }
  return out;
}

}  // namespace semmap
