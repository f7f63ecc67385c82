#include "semmap/camera/normals.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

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

// Both paths compute p_C = double(d)·ray in double and round it to float,
// as backProject() does. Without distortion the ray is ((u−cx)/fx,
// (v−cy)/fy, 1), the same doubles per column and row, so they are tabled
// once instead of per pixel (the forest computes normals on every frame).
void fillPoints(const cv::Mat& depth_m, const PinholeCamera& camera, cv::Mat& points) {
  points.create(depth_m.size(), CV_32FC3);
  points.setTo(cv::Scalar::all(0));
  const int w = depth_m.cols, h = depth_m.rows;
  if (!camera.hasDistortion()) {
    const PinholeCamera::Intrinsics& k = camera.intrinsics();
    std::vector<double> rx(static_cast<std::size_t>(w));
    for (int u = 0; u < w; ++u) rx[static_cast<std::size_t>(u)] = (u - k.cx) / k.fx;
    for (int v = 0; v < h; ++v) {
      const double ry = (v - k.cy) / k.fy;
      const float* d = depth_m.ptr<float>(v);
      cv::Vec3f* p = points.ptr<cv::Vec3f>(v);
      for (int u = 0; u < w; ++u) {
        if (!(d[u] > 0.0f)) continue;
        const double dd = d[u];
        p[u] = cv::Vec3f(static_cast<float>(dd * rx[static_cast<std::size_t>(u)]),
                         static_cast<float>(dd * ry), static_cast<float>(dd * 1.0));
      }
    }
    return;
  }
  for (int v = 0; v < h; ++v) {
    const float* d = depth_m.ptr<float>(v);
    cv::Vec3f* p = points.ptr<cv::Vec3f>(v);
    for (int u = 0; u < w; ++u) {
      if (!(d[u] > 0.0f)) continue;
      const Eigen::Vector3d p_C = camera.backProject(u, v, d[u]);
      p[u] = cv::Vec3f(static_cast<float>(p_C.x()), static_cast<float>(p_C.y()),
                       static_cast<float>(p_C.z()));
    }
  }
}

Status computeNormals(const cv::Mat& depth_m, const PinholeCamera& camera,
                      const NormalOptions& options, cv::Mat& normals, cv::Mat* variation) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_RETURN_IF_ERROR(checkDepth(depth_m, camera));
  cv::Mat points;
  fillPoints(depth_m, camera, points);
  const int w = depth_m.cols, h = depth_m.rows, s = options.step_px;
  const float jump = options.max_relative_jump;
  // Raw unit normals, summed per block through a double integral image
  // (float sums over 625 pixels lose the small components).
  const int W = w + 1;
  std::vector<double> sum(static_cast<std::size_t>(W) * (h + 1) * 4, 0.0);
  auto at = [&](int x, int y) { return &sum[(static_cast<std::size_t>(y) * W + x) * 4]; };
  for (int v = 0; v < h; ++v) {
    const float* d = depth_m.ptr<float>(v);
    double row[4] = {0, 0, 0, 0};
    for (int u = 0; u < w; ++u) {
      const float dc = d[u];
      if (dc > 0.0f && u >= s && u + s < w && v >= s && v + s < h) {
        const float dl = d[u - s], dr = d[u + s];
        const float du = depth_m.at<float>(v - s, u), dd = depth_m.at<float>(v + s, u);
        const float lim = jump * dc;
        if (dl > 0.0f && dr > 0.0f && du > 0.0f && dd > 0.0f && std::abs(dl - dc) <= lim &&
            std::abs(dr - dc) <= lim && std::abs(du - dc) <= lim && std::abs(dd - dc) <= lim) {
          const cv::Vec3f a = points.at<cv::Vec3f>(v, u + s) - points.at<cv::Vec3f>(v, u - s);
          const cv::Vec3f b = points.at<cv::Vec3f>(v + s, u) - points.at<cv::Vec3f>(v - s, u);
          cv::Vec3f n = a.cross(b);
          const float len = static_cast<float>(cv::norm(n));
          if (len > 0.0f) {
            n /= len;
            if (n.dot(points.at<cv::Vec3f>(v, u)) > 0.0f) n = -n;
            row[0] += n[0];
            row[1] += n[1];
            row[2] += n[2];
            row[3] += 1.0;
          }
        }
      }
      const double* up = at(u + 1, v);
      double* out = at(u + 1, v + 1);
      for (int k = 0; k < 4; ++k) out[k] = up[k] + row[k];
    }
  }
  normals.create(depth_m.size(), CV_32FC3);
  normals.setTo(cv::Scalar::all(0));
  if (variation != nullptr) {
    variation->create(depth_m.size(), CV_32FC1);
    variation->setTo(cv::Scalar(-1.0f));
  }
  const int r = options.block_px / 2;
  for (int v = 0; v < h; ++v) {
    const float* d = depth_m.ptr<float>(v);
    cv::Vec3f* out = normals.ptr<cv::Vec3f>(v);
    float* var = variation != nullptr ? variation->ptr<float>(v) : nullptr;
    const int y0 = std::max(0, v - r), y1 = std::min(h, v + r + 1);
    for (int u = 0; u < w; ++u) {
      if (!(d[u] > 0.0f)) continue;
      const int x0 = std::max(0, u - r), x1 = std::min(w, u + r + 1);
      const double *a = at(x0, y0), *b = at(x1, y0), *c = at(x0, y1), *e = at(x1, y1);
      const double count = e[3] - b[3] - c[3] + a[3];
      if (count < 0.5) continue;
      const double nx = e[0] - b[0] - c[0] + a[0];
      const double ny = e[1] - b[1] - c[1] + a[1];
      const double nz = e[2] - b[2] - c[2] + a[2];
      const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
      if (!(len > 1e-9)) continue;
      out[u] = cv::Vec3f(static_cast<float>(nx / len), static_cast<float>(ny / len),
                         static_cast<float>(nz / len));
      if (var != nullptr) var[u] = static_cast<float>(std::clamp(1.0 - len / count, 0.0, 1.0));
    }
  }
  return okStatus();
}
}  // namespace

Result<cv::Mat> pointImage(const cv::Mat& depth_m, const PinholeCamera& camera) {
  SEMMAP_RETURN_IF_ERROR(checkDepth(depth_m, camera));
  cv::Mat points;
  fillPoints(depth_m, camera, points);
  return points;
}

Result<cv::Mat> blockSmoothedNormals(const cv::Mat& depth_m, const PinholeCamera& camera,
                                     const NormalOptions& options) {
  cv::Mat normals;
  SEMMAP_RETURN_IF_ERROR(computeNormals(depth_m, camera, options, normals, nullptr));
  return normals;
}

Result<NormalImages> blockSmoothedNormalsAndVariation(const cv::Mat& depth_m,
                                                      const PinholeCamera& camera,
                                                      const NormalOptions& options) {
  NormalImages out;
  SEMMAP_RETURN_IF_ERROR(computeNormals(depth_m, camera, options, out.normals_C, &out.variation));
  return out;
}

}  // namespace semmap
