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

bool finitePose(const Eigen::Isometry3d& T) {
  return T.matrix().allFinite();
}

/// floor(v) and ceil(v) clamped to [lo, hi], without a libm call (no
/// SSE4.1 rounding on the baseline target) and without converting an
/// out-of-range float to int (undefined). NaN gives lo.
int floorClamped(float v, int lo, int hi) {
  if (!(v > static_cast<float>(lo))) return lo;
  if (v >= static_cast<float>(hi)) return hi;
  const int i = static_cast<int>(v);  // truncates toward zero
  return static_cast<float>(i) > v ? i - 1 : i;
}
int ceilClamped(float v, int lo, int hi) {
  if (!(v > static_cast<float>(lo))) return lo;
  if (v >= static_cast<float>(hi)) return hi;
  const int i = static_cast<int>(v);
  return static_cast<float>(i) < v ? i + 1 : i;
}

/// Image rows [begin, end) handled by band `b` of `bands`.
std::pair<int, int> bandRows(int height, int bands, int b) {
  return {height * b / bands, height * (b + 1) / bands};
}

}  // namespace

Status BackProjectionOptions::validate() const {
  if (threads < 0 || threads > 256) {
    return invalidArgumentError("back-projection threads " + std::to_string(threads) +
                                " is not in 0..256");
  }
  return okStatus();
}

Status ViewRenderOptions::validate() const {
  if (!(min_depth_m > 0.0f) || !(max_depth_m > min_depth_m) || !std::isfinite(max_depth_m)) {
    return invalidArgumentError("render depth range [" + std::to_string(min_depth_m) + ", " +
                                std::to_string(max_depth_m) +
                                "] m is not a positive finite interval");
  }
  if (!(cube_scale >= 0.5f && cube_scale <= 2.0f)) {
    return invalidArgumentError("render cube_scale " + std::to_string(cube_scale) +
                                " is not in [0.5, 2]");
  }
  if (!(surfel_tolerance >= 0.0f && surfel_tolerance <= 1.0f)) {
    return invalidArgumentError("render surfel_tolerance " + std::to_string(surfel_tolerance) +
                                " is not in [0, 1]");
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
    return invalidArgumentError("back-projection depth image is " + std::to_string(depth_m.cols) +
                                "x" + std::to_string(depth_m.rows) + " but the camera is " +
                                std::to_string(camera.width()) + "x" +
                                std::to_string(camera.height()));
  }
  if (!finitePose(T_W_C)) return invalidArgumentError("back-projection pose T_W_C is not finite");

  const int width = depth_m.cols;
  const int height = depth_m.rows;
  const int n = index.numClasses();
  BackProjection out;
  out.labels = cv::Mat(height, width, CV_16UC1, cv::Scalar(kIgnoreLabel));
  out.confidence = cv::Mat(height, width, CV_32FC1, cv::Scalar(0.0f));
  if (options.with_distributions)
    out.distributions = ClassProbabilityImage::create(width, height, n);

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
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) +
                              static_cast<std::size_t>(u);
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
          const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) +
                                static_cast<std::size_t>(u);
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
        const std::uint64_t block =
            static_cast<std::uint64_t>(key[0] >> MapIndex::kBlockShift) |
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
          index.map().probabilities(*voxel.node, out.distributions.pixel(u, v));
          out.distributions.setPrediction(u, v);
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
  const Eigen::Matrix3f R_W_C = T_W_C.linear().cast<float>();
  const Eigen::Vector3f o_W = T_W_C.translation().cast<float>();
  const float fx = static_cast<float>(camera.fx()), fy = static_cast<float>(camera.fy());
  const float cx = static_cast<float>(camera.cx()), cy = static_cast<float>(camera.cy());
  const float zmin = options.min_depth_m, zmax = options.max_depth_m;
  const float res = static_cast<float>(index.voxelSizeM());
  const float half = options.cube_scale * 0.5f * res;
  const float tol_m = half * options.surfel_tolerance;
  // The cubes are axis-aligned in the world, so their camera-frame boxes
  // all have the same half-extents.
  const Eigen::Vector3f extent_C = R.cwiseAbs() * Eigen::Vector3f::Constant(half + tol_m);

  // Cull whole blocks: all corners behind the near plane, beyond the far
  // plane, or (when all are in front) projecting outside the image. The
  // survivors are drawn front to back (block centre depth); a block whose
  // screen box is already covered everywhere by something nearer than its
  // nearest corner is skipped (occlusion culling: most of a room's voxels
  // are behind the surfaces nearest the camera).
  struct Candidate {
    float depth = 0.0f;
    std::uint32_t block = 0;
    bool testable = false;  ///< all corners in front: box and inv_near are valid
    float inv_near = 0.0f;
    int x0 = 0, x1 = -1, y0 = 0, y1 = -1;
  };
  std::vector<Candidate> candidates;
  const auto& blocks = index.blocks();
  candidates.reserve(blocks.size());
  // Drawn cubes (cube_scale > 1) and surfels (tolerance) reach beyond their
  // voxel, so beyond their block.
  const Eigen::Vector3f grow =
      Eigen::Vector3f::Constant(std::max(0.0f, half - 0.5f * res) + tol_m + 1e-4f * res);
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    const MapIndex::Block& block = blocks[b];
    const Eigen::Vector3f box_min = block.min_W - grow, box_max = block.max_W + grow;
    int near_count = 0, far_count = 0;
    float umin = std::numeric_limits<float>::max(), umax = -umin, vmin = umin, vmax = -umin;
    float z_nearest = std::numeric_limits<float>::max();
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3f corner((c & 1) ? box_max.x() : box_min.x(),
                                   (c & 2) ? box_max.y() : box_min.y(),
                                   (c & 4) ? box_max.z() : box_min.z());
      const Eigen::Vector3f p = R * corner + t;
      if (p.z() < zmin) {
        ++near_count;
        continue;
      }
      z_nearest = std::min(z_nearest, p.z());
      if (p.z() > zmax) ++far_count;
      const float u = fx * p.x() / p.z() + cx, v = fy * p.y() / p.z() + cy;
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    if (near_count == 8 || far_count == 8) continue;
    if (near_count == 0 && (umax < 0.0f || umin > static_cast<float>(width) || vmax < 0.0f ||
                            vmin > static_cast<float>(height))) {
      continue;
    }
    Candidate candidate;
    candidate.depth = (R * (0.5f * (block.min_W + block.max_W)) + t).z();
    candidate.block = static_cast<std::uint32_t>(b);
    if (near_count == 0) {
      candidate.testable = true;
      // A box's nearest point is one of its corners.
      candidate.inv_near = 1.0f / z_nearest;
      candidate.x0 = floorClamped(umin, 0, width - 1);
      candidate.x1 = ceilClamped(umax, 0, width - 1);
      candidate.y0 = floorClamped(vmin, 0, height - 1);
      candidate.y1 = ceilClamped(vmax, 0, height - 1);
    }
    candidates.push_back(candidate);
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.depth < b.depth || (a.depth == b.depth && a.block < b.block);
  });

  std::vector<float> ray_x(static_cast<std::size_t>(width));
  for (int x = 0; x < width; ++x)
    ray_x[static_cast<std::size_t>(x)] = (static_cast<float>(x) - cx) / fx;
  // World direction of pixel (x, y)'s ray with camera z = 1: row(y) + x̂·col0,
  // so the ray parameter s is the camera depth.
  const Eigen::Vector3f dir_dx = R_W_C.col(0);
  std::vector<Eigen::Vector3f> row_dirs(static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y) {
    row_dirs[static_cast<std::size_t>(y)] =
        R_W_C * Eigen::Vector3f(0.0f, (static_cast<float>(y) - cy) / fy, 1.0f);
  }
  const auto rowDirection = [&](int y) -> const Eigen::Vector3f& {
    return row_dirs[static_cast<std::size_t>(y)];
  };

  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  // Inverse depth, 0 = nothing yet.
  std::vector<float> izbuf(pixels, 0.0f);
  std::vector<std::int32_t> winner(pixels, -1);
  const int threads = std::min(resolveThreadCount(options.threads), height);
  const auto& voxels = index.voxels();
  const auto& surfels = index.surfels();

  // Phase 1, once per voxel of the surviving blocks (in parallel over the
  // blocks): its screen box over the whole image and the inverse depth of
  // its nearest point. Phase 2 rasterises in row bands and only clips these
  // boxes to its rows, so bands do not repeat the projection.
  struct Footprint {
    int x0 = 1, x1 = 0, y0 = 1, y1 = 0;  // empty unless set
    float inv_z_near = 0.0f;
  };
  std::vector<std::uint32_t> first_footprint(candidates.size() + 1, 0);
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    first_footprint[k + 1] = first_footprint[k] + blocks[candidates[k].block].count;
  }
  std::vector<Footprint> footprints(first_footprint.back());
  parallelFor(
      0, candidates.size(), threads,
      [&](std::size_t k, int) {
        const MapIndex::Block& block = blocks[candidates[k].block];
        Footprint* out = footprints.data() + first_footprint[k];
        for (std::uint32_t i = block.first; i < block.first + block.count; ++i, ++out) {
          const Eigen::Vector3f c = R * voxels[i].center_W + t;
          if (c.z() < zmin || c.z() > zmax) continue;
          // Screen box of the cube's camera-frame box (exact for its bounds;
          // the footprint test below is exact per pixel).
          int x0 = 0, x1 = width - 1, y0 = 0, y1 = height - 1;
          const float z_lo = c.z() - extent_C.z();
          if (z_lo > 1e-4f) {
            const float inv_lo = 1.0f / z_lo, inv_hi = 1.0f / (c.z() + extent_C.z());
            const float xl = c.x() - extent_C.x(), xh = c.x() + extent_C.x();
            const float yl = c.y() - extent_C.y(), yh = c.y() + extent_C.y();
            const float umin = fx * std::min(xl * inv_lo, xl * inv_hi) + cx;
            const float umax = fx * std::max(xh * inv_lo, xh * inv_hi) + cx;
            const float vmin = fy * std::min(yl * inv_lo, yl * inv_hi) + cy;
            const float vmax = fy * std::max(yh * inv_lo, yh * inv_hi) + cy;
            if (!(umax >= 0.0f && vmax >= 0.0f && umin <= static_cast<float>(width - 1) &&
                  vmin <= static_cast<float>(height - 1))) {
              continue;
            }
            x0 = ceilClamped(umin, 0, width - 1);
            x1 = floorClamped(umax, 0, width - 1);
            y0 = ceilClamped(vmin, 0, height - 1);
            y1 = floorClamped(vmax, 0, height - 1);
          }
          if (x0 > x1 || y0 > y1) continue;
          // Nothing of the cube (grown by the tolerance) is nearer than this.
          *out = Footprint{x0, x1, y0, y1, 1.0f / std::max(z_lo, 1e-4f)};
        }
      },
      16);

  // True when every pixel of the box [x0, x1] × [y0, y1] already holds a
  // surface nearer than inverse depth inv_near (an empty box is hidden).
  const auto hiddenBehind = [&](int x0, int x1, int y0, int y1, float inv_near) {
    for (int y = y0; y <= y1; ++y) {
      const float* zrow =
          izbuf.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
      bool row_hidden = true;
      for (int x = x0; x <= x1; ++x) row_hidden &= zrow[x] > inv_near;
      if (!row_hidden) return false;
    }
    return true;
  };
  const float ex = dir_dx.x(), ey = dir_dx.y(), ez = dir_dx.z();

  // Phase 2: more bands than threads (the shared counter hands them out),
  // because a view's content is rarely spread evenly over its rows.
  const int bands = threads == 1 ? 1 : std::min(height, 8 * threads);
  std::vector<std::size_t> drawn(static_cast<std::size_t>(bands), 0);
  parallelFor(0, static_cast<std::size_t>(bands), threads, [&](std::size_t band, int) {
    const auto [row_begin, row_end] = bandRows(height, bands, static_cast<int>(band));
    std::size_t local_drawn = 0;
    for (std::size_t k = 0; k < candidates.size(); ++k) {
      const Candidate& candidate = candidates[k];
      if (candidate.testable &&
          hiddenBehind(candidate.x0, candidate.x1, std::max(candidate.y0, row_begin),
                       std::min(candidate.y1, row_end - 1), candidate.inv_near)) {
        continue;
      }
      const MapIndex::Block& block = blocks[candidate.block];
      const Footprint* fp = footprints.data() + first_footprint[k];
      for (std::uint32_t i = block.first; i < block.first + block.count; ++i, ++fp) {
        const int x0 = fp->x0, x1 = fp->x1;
        const int y0 = std::max(fp->y0, row_begin), y1 = std::min(fp->y1, row_end - 1);
        if (x0 > x1 || y0 > y1) continue;
        // A voxel whose whole screen box already holds nearer surfaces (the
        // shell behind a surface, hidden parts) is skipped after one cheap
        // pass over the box.
        const float inv_z_near = fp->inv_z_near;
        if (hiddenBehind(x0, x1, y0, y1, inv_z_near)) continue;
        ++local_drawn;
        const VoxelSurfel& surfel = surfels[i];
        const Eigen::Vector3f bvec = voxels[i].center_W - o_W;
        const Eigen::Vector3f& n = surfel.normal_W;
        const float num = n.dot(surfel.point_W - o_W);
        if (std::abs(num) > 1e-7f) {
          // The voxel is its surfel: the plane through the mean point,
          // clipped to the surfel's box (VoxelSurfel extents) grown by the
          // tolerance. Along the plane, inverse depth is linear in the
          // pixel's coordinates (1/s = n·dir / num), so the z-buffer holds
          // inverse depth and no pixel needs a division; the box test
          // L ≤ s·dir ≤ H becomes L/s ≤ dir ≤ H/s.
          float lo[3], hi[3];
          for (int a = 0; a < 3; ++a) {
            const auto ai = static_cast<std::size_t>(a);
            lo[a] = bvec[a] - half + surfel.extent_lo[ai] * (2.0f * half / 255.0f) - tol_m;
            hi[a] = bvec[a] - half + surfel.extent_hi[ai] * (2.0f * half / 255.0f) + tol_m;
          }
          const float inv_num = 1.0f / num;
          const float beta = n.dot(dir_dx) * inv_num;
          const std::int32_t id = static_cast<std::int32_t>(i);
          for (int y = y0; y <= y1; ++y) {
            float* __restrict zrow =
                izbuf.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
            std::int32_t* __restrict wrow =
                winner.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
            const Eigen::Vector3f& row_dir = rowDirection(y);
            const float alpha = n.dot(row_dir) * inv_num;
            const float rx = row_dir.x(), ry = row_dir.y(), rz = row_dir.z();
            // Branch-free so the compiler vectorises the row.
            for (int x = x0; x <= x1; ++x) {
              const float xn = ray_x[static_cast<std::size_t>(x)];
              const float inv = alpha + beta * xn;
              const float dx = rx + xn * ex, dy = ry + xn * ey, dz = rz + xn * ez;
              const bool ok = (inv > zrow[x]) & (dx >= lo[0] * inv) & (dx <= hi[0] * inv) &
                              (dy >= lo[1] * inv) & (dy <= hi[1] * inv) & (dz >= lo[2] * inv) &
                              (dz <= hi[2] * inv);
              zrow[x] = ok ? inv : zrow[x];
              wrow[x] = ok ? id : wrow[x];
            }
          }
          continue;
        }
        // No plane: the cube itself, at the midpoint of the ray's chord.
        for (int y = y0; y <= y1; ++y) {
          float* zrow =
              izbuf.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
          std::int32_t* wrow =
              winner.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
          const Eigen::Vector3f& row_dir = rowDirection(y);
          for (int x = x0; x <= x1; ++x) {
            if (!(inv_z_near > zrow[x])) continue;
            const Eigen::Vector3f dir = row_dir + ray_x[static_cast<std::size_t>(x)] * dir_dx;
            float s_in = 0.0f, s_out = std::numeric_limits<float>::max();
            for (int a = 0; a < 3; ++a) {
              if (std::abs(dir[a]) < 1e-9f) {
                if (std::abs(bvec[a]) > half) s_in = s_out + 1.0f;
                continue;
              }
              float s0 = (bvec[a] - half) / dir[a], s1 = (bvec[a] + half) / dir[a];
              if (s0 > s1) std::swap(s0, s1);
              s_in = std::max(s_in, s0);
              s_out = std::min(s_out, s1);
            }
            if (!(s_in <= s_out)) continue;
            const float inv_depth = 2.0f / (s_in + s_out);
            if (!(inv_depth > zrow[x])) continue;
            zrow[x] = inv_depth;
            wrow[x] = static_cast<std::int32_t>(i);
          }
        }
      }
    }
    drawn[band] = local_drawn;
  });

  RenderedView out;
  out.labels = cv::Mat(height, width, CV_16UC1, cv::Scalar(kIgnoreLabel));
  out.confidence = cv::Mat(height, width, CV_32FC1, cv::Scalar(0.0f));
  out.depth_m = cv::Mat(height, width, CV_32FC1, cv::Scalar(0.0f));
  std::vector<std::size_t> covered(static_cast<std::size_t>(threads), 0);
  parallelFor(0, static_cast<std::size_t>(threads), threads, [&](std::size_t band, int) {
    const auto [row_begin, row_end] = bandRows(height, threads, static_cast<int>(band));
    std::size_t local_covered = 0;
    for (int y = row_begin; y < row_end; ++y) {
      auto* label_row = out.labels.ptr<std::uint16_t>(y);
      auto* conf_row = out.confidence.ptr<float>(y);
      auto* depth_row = out.depth_m.ptr<float>(y);
      const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(width);
      for (int x = 0; x < width; ++x) {
        const std::int32_t w = winner[row + static_cast<std::size_t>(x)];
        if (w < 0) continue;
        const IndexedVoxel& voxel = voxels[static_cast<std::size_t>(w)];
        label_row[x] = voxel.label;
        conf_row[x] = voxel.confidence;
        depth_row[x] = 1.0f / izbuf[row + static_cast<std::size_t>(x)];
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
