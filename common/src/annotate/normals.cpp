#include "semmap/annotate/normals.h"

#include <cmath>
#include <string>
#include <vector>

namespace semmap::annotate {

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
}  // namespace

Result<cv::Mat> pointImage(const cv::Mat& depth_m, const PinholeCamera& camera) {
  SEMMAP_RETURN_IF_ERROR(checkDepth(depth_m, camera));
  cv::Mat points(depth_m.size(), CV_32FC3, cv::Scalar::all(0));
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* d = depth_m.ptr<float>(v);
    cv::Vec3f* p = points.ptr<cv::Vec3f>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      if (!(d[u] > 0.0f)) continue;
      const Eigen::Vector3d p_C = camera.backProject(u, v, d[u]);
      p[u] = cv::Vec3f(static_cast<float>(p_C.x()), static_cast<float>(p_C.y()),
                       static_cast<float>(p_C.z()));
    }
  }
  return points;
}

Result<cv::Mat> blockSmoothedNormals(const cv::Mat& depth_m, const PinholeCamera& camera,
                                     const NormalOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  SEMMAP_ASSIGN_OR_RETURN(const cv::Mat points, pointImage(depth_m, camera));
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
  cv::Mat normals(depth_m.size(), CV_32FC3, cv::Scalar::all(0));
  const int r = options.block_px / 2;
  for (int v = 0; v < h; ++v) {
    const float* d = depth_m.ptr<float>(v);
    cv::Vec3f* out = normals.ptr<cv::Vec3f>(v);
    const int y0 = std::max(0, v - r), y1 = std::min(h, v + r + 1);
    for (int u = 0; u < w; ++u) {
      if (!(d[u] > 0.0f)) continue;
      const int x0 = std::max(0, u - r), x1 = std::min(w, u + r + 1);
      const double *a = at(x0, y0), *b = at(x1, y0), *c = at(x0, y1), *e = at(x1, y1);
      if (e[3] - b[3] - c[3] + a[3] < 0.5) continue;
      const double nx = e[0] - b[0] - c[0] + a[0];
      const double ny = e[1] - b[1] - c[1] + a[1];
      const double nz = e[2] - b[2] - c[2] + a[2];
      const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
      if (!(len > 1e-9)) continue;
      out[u] = cv::Vec3f(static_cast<float>(nx / len), static_cast<float>(ny / len),
                         static_cast<float>(nz / len));
    }
  }
  return normals;
}

}  // namespace semmap::annotate
