#include "semmap/camera/normals.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "semmap/core/parallel.h"

namespace semmap {

Status NormalOptions::validate() const {
  if (block_px < 1 || block_px > 255 || block_px % 2 == 0) {
    return invalidArgumentError("normal block_px must be odd and in 1..255, got " +
                                std::to_string(block_px));
  }
  if (step_px < 1 || step_px > 16) {
    return invalidArgumentError("normal step_px must be in 1..16, got " + std::to_string(step_px));
  }
  if (!(max_relative_jump > 0.0f) || !(max_relative_jump <= 1.0f)) {
    return invalidArgumentError("normal max_relative_jump must be in (0, 1], got " +
                                std::to_string(max_relative_jump));
  }
  return okStatus();
}

// Both paths compute p_C = double(d)·ray in double and round it to float,
// as backProject() does. Without distortion the ray is ((u−cx)/fx,
// (v−cy)/fy, 1), the same doubles per column and row, so they are tabled
// once instead of per pixel (the forest computes normals on every frame).
void fillRays(const PinholeCamera& camera, std::vector<double>& rx, std::vector<double>& ry) {
  const PinholeCamera::Intrinsics& k = camera.intrinsics();
  rx.resize(static_cast<std::size_t>(camera.width()));
  ry.resize(static_cast<std::size_t>(camera.height()));
  for (int u = 0; u < camera.width(); ++u) rx[static_cast<std::size_t>(u)] = (u - k.cx) / k.fx;
  for (int v = 0; v < camera.height(); ++v) ry[static_cast<std::size_t>(v)] = (v - k.cy) / k.fy;
}

namespace {
Status checkDepth(const cv::Mat& depth_m, const PinholeCamera& camera) {
  if (depth_m.type() != CV_32FC1 || depth_m.cols != camera.width() ||
      depth_m.rows != camera.height()) {
    return invalidArgumentError("depth image must be CV_32FC1 of the camera's size " +
                                std::to_string(camera.width()) + "x" +
                                std::to_string(camera.height()) + ", got " +
                                std::to_string(depth_m.cols) + "x" + std::to_string(depth_m.rows));
  }
  return okStatus();
}

// The point of a pixel with valid depth, computed when asked (no point
// image to write and read back): the tabled rays of an undistorted camera.
struct RayPoints {
  const cv::Mat& depth_m;
  const double* rx;
  const double* ry;
  cv::Vec3f operator()(int v, int u) const {
    const double dd = depth_m.ptr<float>(v)[u];
    return cv::Vec3f(static_cast<float>(dd * rx[u]), static_cast<float>(dd * ry[v]),
                     static_cast<float>(dd * 1.0));
  }
};

// The point image's points (a camera with distortion: undistortion per pixel).
struct ImagePoints {
  const cv::Vec3f* points;
  int w;
  cv::Vec3f operator()(int v, int u) const {
    return points[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + u];
  }
};

// Row v of the point image (0 where depth is invalid).
void pointRow(const cv::Mat& depth_m, const PinholeCamera& camera, int v, const double* rx,
              const double* ry, cv::Vec3f* p) {
  const float* d = depth_m.ptr<float>(v);
  const int w = depth_m.cols;
  if (!camera.hasDistortion()) {
    for (int u = 0; u < w; ++u) {
      if (!(d[u] > 0.0f)) {
        p[u] = cv::Vec3f(0.0f, 0.0f, 0.0f);
        continue;
      }
      const double dd = d[u];
      p[u] = cv::Vec3f(static_cast<float>(dd * rx[u]), static_cast<float>(dd * ry[v]),
                       static_cast<float>(dd * 1.0));
    }
    return;
  }
  for (int u = 0; u < w; ++u) {
    if (!(d[u] > 0.0f)) {
      p[u] = cv::Vec3f(0.0f, 0.0f, 0.0f);
      continue;
    }
    const Eigen::Vector3d p_C = camera.backProject(u, v, d[u]);
    p[u] = cv::Vec3f(static_cast<float>(p_C.x()), static_cast<float>(p_C.y()),
                     static_cast<float>(p_C.z()));
  }
}

// Row v of the raw normals' integral image before its vertical prefix: cell
// u + 1 (4 doubles: x, y, z, count) holds the sum of the raw unit normals of
// row v over columns [0, u], cell 0 is zero. Rows are independent.
template <typename Point>
void rawNormalRow(const cv::Mat& depth_m, int v, int s, float jump, const Point& point,
                  double* out) {
  const int w = depth_m.cols, h = depth_m.rows;
  out[0] = out[1] = out[2] = out[3] = 0.0;
  if (!(v >= s && v + s < h)) {
    std::fill(out + 4, out + 4 * (static_cast<std::size_t>(w) + 1), 0.0);
    return;
  }
  const float* d = depth_m.ptr<float>(v);
  const float* d_up = depth_m.ptr<float>(v - s);
  const float* d_down = depth_m.ptr<float>(v + s);
  double row[4] = {0, 0, 0, 0};
  for (int u = 0; u < w; ++u) {
    const float dc = d[u];
    if (dc > 0.0f && u >= s && u + s < w) {
      const float dl = d[u - s], dr = d[u + s];
      const float du = d_up[u], dd = d_down[u];
      const float lim = jump * dc;
      if (dl > 0.0f && dr > 0.0f && du > 0.0f && dd > 0.0f && std::abs(dl - dc) <= lim &&
          std::abs(dr - dc) <= lim && std::abs(du - dc) <= lim && std::abs(dd - dc) <= lim) {
        const cv::Vec3f a = point(v, u + s) - point(v, u - s);
        const cv::Vec3f b = point(v + s, u) - point(v - s, u);
        cv::Vec3f n = a.cross(b);
        const float len = static_cast<float>(cv::norm(n));
        if (len > 0.0f) {
          n /= len;
          if (n.dot(point(v, u)) > 0.0f) n = -n;
          row[0] += n[0];
          row[1] += n[1];
          row[2] += n[2];
          row[3] += 1.0;
        }
      }
    }
    double* o = out + 4 * (static_cast<std::size_t>(u) + 1);
    o[0] = row[0];
    o[1] = row[1];
    o[2] = row[2];
    o[3] = row[3];
  }
}

// Raw unit normals, summed per block through a double integral image
// (float sums over 625 pixels lose the small components), then the block
// stage: emit_row(v) gives the writer of row v, called once per pixel with
// ok = false (no normal) or the normal and its variation. Cell (x, y) =
// row-prefix sums of the rows above, accumulated exactly as a sequential
// pass does (up + row, column by column), so the result does not depend
// on `threads`: the row prefixes are per row, the vertical prefix per strip
// of columns, the block stage per pixel.
template <typename EmitRow>
Status computeNormals(const cv::Mat& depth_m, const PinholeCamera& camera,
                      const NormalOptions& options, int threads, bool want_variation,
                      NormalScratch& scratch, const EmitRow& emit_row) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_RETURN_IF_ERROR(checkDepth(depth_m, camera));
  const int w = depth_m.cols, h = depth_m.rows, s = options.step_px;
  const float jump = options.max_relative_jump;
  threads = std::max(1, threads);
  // Rows per task: enough work per task to amortise the shared counter,
  // enough tasks to balance.
  const std::size_t grain = std::max<std::size_t>(1, static_cast<std::size_t>(h) / (16 * threads));
  const std::size_t W = static_cast<std::size_t>(w) + 1;
  scratch.sums.resize(W * (static_cast<std::size_t>(h) + 1) * 4);
  double* sums = scratch.sums.data();
  std::fill(sums, sums + W * 4, 0.0);
  fillRays(camera, scratch.ray_x, scratch.ray_y);
  const double* rx = scratch.ray_x.data();
  const double* ry = scratch.ray_y.data();
  if (camera.hasDistortion()) {
    scratch.points.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
    cv::Vec3f* points = scratch.points.data();
    parallelFor(
        0, static_cast<std::size_t>(h), threads,
        [&](std::size_t v, int) {
          pointRow(depth_m, camera, static_cast<int>(v), rx, ry,
                   points + v * static_cast<std::size_t>(w));
        },
        grain);
    const ImagePoints point{points, w};
    parallelFor(
        0, static_cast<std::size_t>(h), threads,
        [&](std::size_t v, int) {
          rawNormalRow(depth_m, static_cast<int>(v), s, jump, point, sums + (v + 1) * W * 4);
        },
        grain);
  } else {
    const RayPoints point{depth_m, rx, ry};
    parallelFor(
        0, static_cast<std::size_t>(h), threads,
        [&](std::size_t v, int) {
          rawNormalRow(depth_m, static_cast<int>(v), s, jump, point, sums + (v + 1) * W * 4);
        },
        grain);
  }
  // The vertical prefix, per strip of 64 cells (column 0 stays zero).
  constexpr std::size_t kStripCells = 64;
  const std::size_t strips = (W - 1 + kStripCells - 1) / kStripCells;
  parallelFor(0, strips, threads, [&](std::size_t strip, int) {
    const std::size_t c0 = 1 + strip * kStripCells;
    const std::size_t c1 = std::min(W, c0 + kStripCells);
    for (std::size_t y = 1; y <= static_cast<std::size_t>(h); ++y) {
      const double* up = sums + (y - 1) * W * 4;
      double* cur = sums + y * W * 4;
      for (std::size_t i = c0 * 4; i < c1 * 4; ++i) cur[i] = up[i] + cur[i];
    }
  });
  const int r = options.block_px / 2;
  auto at = [&](int x, int y) { return sums + (static_cast<std::size_t>(y) * W + x) * 4; };
  parallelFor(
      0, static_cast<std::size_t>(h), threads,
      [&](std::size_t row, int) {
        const int v = static_cast<int>(row);
        auto emit = emit_row(v);
        const float* d = depth_m.ptr<float>(v);
        const int y0 = std::max(0, v - r), y1 = std::min(h, v + r + 1);
        for (int u = 0; u < w; ++u) {
          if (!(d[u] > 0.0f)) {
            emit.none(u);
            continue;
          }
          const int x0 = std::max(0, u - r), x1 = std::min(w, u + r + 1);
          const double *a = at(x0, y0), *b = at(x1, y0), *c = at(x0, y1), *e = at(x1, y1);
          const double count = e[3] - b[3] - c[3] + a[3];
          if (count < 0.5) {
            emit.none(u);
            continue;
          }
          const double nx = e[0] - b[0] - c[0] + a[0];
          const double ny = e[1] - b[1] - c[1] + a[1];
          const double nz = e[2] - b[2] - c[2] + a[2];
          const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
          if (!(len > 1e-9)) {
            emit.none(u);
            continue;
          }
          const float var =
              want_variation ? static_cast<float>(std::clamp(1.0 - len / count, 0.0, 1.0)) : 0.0f;
          emit.normal(u, static_cast<float>(nx / len), static_cast<float>(ny / len),
                      static_cast<float>(nz / len), var);
        }
      },
      grain);
  return okStatus();
}

// Writes one row of the CV_32FC3 normals and the CV_32FC1 variation.
struct MatRow {
  cv::Vec3f* normals;
  float* variation;  // nullptr: not wanted
  void none(int u) const {
    normals[u] = cv::Vec3f(0.0f, 0.0f, 0.0f);
    if (variation != nullptr) variation[u] = -1.0f;
  }
  void normal(int u, float x, float y, float z, float var) const {
    normals[u] = cv::Vec3f(x, y, z);
    if (variation != nullptr) variation[u] = var;
  }
};

Status computeNormalMats(const cv::Mat& depth_m, const PinholeCamera& camera,
                         const NormalOptions& options, cv::Mat& normals, cv::Mat* variation) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_RETURN_IF_ERROR(checkDepth(depth_m, camera));
  normals.create(depth_m.size(), CV_32FC3);
  if (variation != nullptr) variation->create(depth_m.size(), CV_32FC1);
  NormalScratch scratch;
  return computeNormals(depth_m, camera, options, 1, variation != nullptr, scratch, [&](int v) {
    return MatRow{normals.ptr<cv::Vec3f>(v),
                  variation != nullptr ? variation->ptr<float>(v) : nullptr};
  });
}

// Writes one row of the planes of NormalPlanes.
struct PlaneRow {
  float* camera[3];
  float* world[3];
  float* variation;
  const Eigen::Matrix3f* R_W_C;
  float invalid;
  void none(int u) const {
    if (camera[0] != nullptr) camera[0][u] = camera[1][u] = camera[2][u] = invalid;
    if (world[0] != nullptr) world[0][u] = world[1][u] = world[2][u] = invalid;
    if (variation != nullptr) variation[u] = invalid;
  }
  void normal(int u, float x, float y, float z, float var) const {
    if (camera[0] != nullptr) {
      camera[0][u] = x;
      camera[1][u] = y;
      camera[2][u] = z;
    }
    if (world[0] != nullptr) {
      const Eigen::Vector3f n_W = *R_W_C * Eigen::Vector3f(x, y, z);
      world[0][u] = n_W.x();
      world[1][u] = n_W.y();
      world[2][u] = n_W.z();
    }
    if (variation != nullptr) variation[u] = var;
  }
};

}  // namespace

Status normalPlanes(const cv::Mat& depth_m, const PinholeCamera& camera,
                    const NormalOptions& options, int threads, NormalScratch& scratch,
                    const NormalPlanes& out) {
  const std::size_t w = static_cast<std::size_t>(depth_m.cols);
  auto row_of = [w](float* plane, int v) {
    return plane != nullptr ? plane + static_cast<std::size_t>(v) * w : nullptr;
  };
  const bool camera_planes = out.camera[0] != nullptr;
  const bool world_planes = out.world[0] != nullptr;
  return computeNormals(depth_m, camera, options, threads, out.variation != nullptr, scratch,
                        [&](int v) {
                          PlaneRow row{};
                          for (int c = 0; c < 3; ++c) {
                            row.camera[c] = camera_planes ? row_of(out.camera[c], v) : nullptr;
                            row.world[c] = world_planes ? row_of(out.world[c], v) : nullptr;
                          }
                          row.variation = row_of(out.variation, v);
                          row.R_W_C = &out.R_W_C;
                          row.invalid = out.invalid;
                          return row;
                        });
}

Result<cv::Mat> pointImage(const cv::Mat& depth_m, const PinholeCamera& camera) {
  SEMMAP_RETURN_IF_ERROR(checkDepth(depth_m, camera));
  cv::Mat points(depth_m.size(), CV_32FC3);
  std::vector<double> rx, ry;
  fillRays(camera, rx, ry);
  for (int v = 0; v < depth_m.rows; ++v)
    pointRow(depth_m, camera, v, rx.data(), ry.data(), points.ptr<cv::Vec3f>(v));
  return points;
}

Result<cv::Mat> blockSmoothedNormals(const cv::Mat& depth_m, const PinholeCamera& camera,
                                     const NormalOptions& options) {
  cv::Mat normals;
  SEMMAP_RETURN_IF_ERROR(computeNormalMats(depth_m, camera, options, normals, nullptr));
  return normals;
}

Result<NormalImages> blockSmoothedNormalsAndVariation(const cv::Mat& depth_m,
                                                      const PinholeCamera& camera,
                                                      const NormalOptions& options) {
  NormalImages out;
  SEMMAP_RETURN_IF_ERROR(
      computeNormalMats(depth_m, camera, options, out.normals_C, &out.variation));
  return out;
}

}  // namespace semmap
