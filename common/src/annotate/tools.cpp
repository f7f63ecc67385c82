#include "semmap/annotate/tools.h"

#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>

namespace semmap::annotate {
namespace {

constexpr std::array<std::pair<Tool, std::string_view>, 6> kToolNames{{
    {Tool::kRectangle, "rectangle"},
    {Tool::kExtractPlane, "extract_plane"},
    {Tool::kColorGrow, "color_grow"},
    {Tool::kDepthGrow, "depth_grow"},
    {Tool::kAssignClass, "assign_class"},
    {Tool::kPixel, "pixel"},
}};

std::string px(const Eigen::Vector2i& p) {
  // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive)
  // on "[" + std::to_string(...) chains.
  std::string s = "[";
  s += std::to_string(p.x());
  s += ", ";
  s += std::to_string(p.y());
  s += "]";
  return s;
}

bool finiteNonNegative(float v) {
  return std::isfinite(v) && v >= 0.0f;
}

// Pixels a grow may enter: not locked, not background, not a class.
inline bool growable(std::uint16_t label, std::uint8_t locked) {
  return locked == 0 && (label == kUnset || label == kForegroundMark);
}

/// 8-connected flood from `seed` over pixels accepted by `accept(u, v, from_u,
/// from_v)`; each visited pixel is set to `value`. Returns the count.
template <typename Accept>
std::size_t flood(LabelState& state, const Eigen::Vector2i& seed, std::uint16_t value,
                  Accept&& accept) {
  const int w = state.labels.cols, h = state.labels.rows;
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(w) * h, 0);
  std::vector<int> stack;
  stack.push_back(seed.y() * w + seed.x());
  seen[static_cast<std::size_t>(stack.back())] = 1;
  std::size_t changed = 0;
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const int u = i % w, v = i / w;
    std::uint16_t& l = state.labels.at<std::uint16_t>(v, u);
    if (l != value) ++changed;
    l = value;
    for (int dv = -1; dv <= 1; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        const int nu = u + du, nv = v + dv;
        if ((du == 0 && dv == 0) || nu < 0 || nv < 0 || nu >= w || nv >= h) continue;
        const int j = nv * w + nu;
        if (seen[static_cast<std::size_t>(j)]) continue;
        if (!growable(state.labels.at<std::uint16_t>(nv, nu),
                      state.locked.at<std::uint8_t>(nv, nu)))
          continue;
        if (!accept(nu, nv, u, v)) continue;
        seen[static_cast<std::size_t>(j)] = 1;
        stack.push_back(j);
      }
    }
  }
  return changed;
}

/// Least-squares refinement of a plane estimate: the pixels that pass the
/// tool's test (distance and normal angle) are fitted (centroid and the
/// smallest principal axis of their points, every other pixel), and the
/// test is run again with the fit, a few times. A block-smoothed normal is
/// a few degrees off, and that tilts the plane by centimetres a metre from
/// the seed; the fit over the whole inlier set is not.
PlaneC refinePlane(PlaneC plane, const cv::Mat& points, const cv::Mat& normals, float distance_m,
                   float cos_max) {
  constexpr int kIterations = 3;
  constexpr int kStride = 2;
  constexpr double kMinInliers = 50;
  const Eigen::Vector3f first_normal = plane.normal_C;
  for (int it = 0; it < kIterations; ++it) {
    const cv::Vec3f n(plane.normal_C.x(), plane.normal_C.y(), plane.normal_C.z());
    const cv::Vec3f p0(plane.point_C.x(), plane.point_C.y(), plane.point_C.z());
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d sq = Eigen::Matrix3d::Zero();
    double count = 0;
    for (int v = 0; v < points.rows; v += kStride) {
      const auto* p = points.ptr<cv::Vec3f>(v);
      const auto* np = normals.ptr<cv::Vec3f>(v);
      for (int u = 0; u < points.cols; u += kStride) {
        if (p[u][2] <= 0.0f || std::abs((p[u] - p0).dot(n)) > distance_m ||
            std::abs(np[u].dot(n)) < cos_max)
          continue;
        const Eigen::Vector3d q(p[u][0], p[u][1], p[u][2]);
        sum += q;
        sq += q * q.transpose();
        ++count;
      }
    }
    if (count < kMinInliers) break;
    const Eigen::Vector3d mean = sum / count;
    const Eigen::Matrix3d cov = sq / count - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3f normal = eig.eigenvectors().col(0).cast<float>().normalized();
    if (normal.dot(plane.normal_C) < 0.0f) normal = -normal;
    // A fit that turns away from the seed's surface has locked onto
    // something else: keep the previous estimate.
    if (std::abs(normal.dot(first_normal)) < cos_max) break;
    plane.normal_C = normal;
    plane.point_C = mean.cast<float>();
  }
  return plane;
}

}  // namespace

std::string_view toString(Tool tool) {
  for (const auto& [t, name] : kToolNames)
    if (t == tool) return name;
  return "unknown";
}
std::optional<Tool> parseTool(std::string_view text) {
  for (const auto& [t, name] : kToolNames)
    if (name == text) return t;
  return std::nullopt;
}
std::string_view toString(Target target) {
  return target == Target::kForeground ? "foreground" : "background";
}
std::optional<Target> parseTarget(std::string_view text) {
  if (text == "foreground" || text == "fg") return Target::kForeground;
  if (text == "background" || text == "bg") return Target::kBackground;
  return std::nullopt;
}
bool hasSeed(Tool tool) {
  return tool != Tool::kRectangle && tool != Tool::kAssignClass;
}

Status Operation::validate() const {
  for (int c = 0; c < 3; ++c) {
    if (!finiteNonNegative(color_low[c]) || !finiteNonNegative(color_high[c]) ||
        color_low[c] > 255.0f || color_high[c] > 255.0f) {
      return invalidArgumentError("low/high: colour thresholds must be in [0, 255]");
    }
  }
  if (!finiteNonNegative(depth_low_m) || !finiteNonNegative(depth_high_m) || depth_low_m > 100.0f ||
      depth_high_m > 100.0f) {
    return invalidArgumentError("low_m/high_m: depth thresholds must be in [0, 100] m");
  }
  if (!finiteNonNegative(depth_step_m) || depth_step_m > 100.0f)
    return invalidArgumentError("step_m: must be in [0, 100] m (0 = no limit)");
  if (!(plane_distance_m > 0.0f) || !(plane_distance_m <= 10.0f))
    return invalidArgumentError("distance_m: the plane distance must be in (0, 10] m");
  if (!(plane_angle_deg >= 0.0f) || !(plane_angle_deg <= 90.0f))
    return invalidArgumentError("angle_deg: the plane angle must be in [0, 90] degrees");
  NormalOptions n;
  n.block_px = normal_block_px;
  if (!n.validate().isOk())
    return invalidArgumentError("block_px: must be odd and in 1..255, got " +
                                std::to_string(normal_block_px));
  if (radius_px < 0 || radius_px > 100)
    return invalidArgumentError("radius_px: must be in 0..100, got " + std::to_string(radius_px));
  return okStatus();
}

std::string describeOperation(std::size_t op_index, const Operation& op) {
  return "operation " + std::to_string(op_index) + " (" + std::string(toString(op.tool)) + ")";
}

Status checkOperation(std::size_t op_index, const Operation& op, int width_px, int height_px,
                      const ClassTable& classes) {
  const std::string what = describeOperation(op_index, op);
  if (const Status s = op.validate(); !s.isOk()) return s.withContext(what);
  auto inside = [&](const Eigen::Vector2i& p) {
    return p.x() >= 0 && p.y() >= 0 && p.x() < width_px && p.y() < height_px;
  };
  const std::string size = std::to_string(width_px) + "x" + std::to_string(height_px);
  if (op.tool == Tool::kRectangle) {
    if (!inside(op.seed_px))
      return invalidArgumentError(what + ": from " + px(op.seed_px) + " is outside the " + size +
                                  " image");
    if (!inside(op.corner_px))
      return invalidArgumentError(what + ": to " + px(op.corner_px) + " is outside the " + size +
                                  " image");
  } else if (hasSeed(op.tool) && !inside(op.seed_px)) {
    return invalidArgumentError(what + ": seed " + px(op.seed_px) + " is outside the " + size +
                                " image");
  }
  if (op.tool == Tool::kAssignClass && (op.class_id >= classes.size())) {
    return invalidArgumentError(what + ": class " + std::to_string(op.class_id) +
                                " is not in the class table (" + std::to_string(classes.size()) +
                                " classes)");
  }
  return okStatus();
}

LabelState LabelState::create(int width_px, int height_px) {
  LabelState s;
  s.labels = cv::Mat(height_px, width_px, CV_16UC1, cv::Scalar(kUnset));
  s.locked = cv::Mat(height_px, width_px, CV_8UC1, cv::Scalar(0));
  s.instances = cv::Mat(height_px, width_px, CV_16UC1, cv::Scalar(0));
  return s;
}

LabelState LabelState::clone() const {
  LabelState s;
  s.labels = labels.clone();
  s.locked = locked.clone();
  s.instances = instances.clone();
  s.next_instance = next_instance;
  return s;
}

cv::Mat LabelState::finalLabels(bool unset_is_background) const {
  cv::Mat out = labels.clone();
  if (unset_is_background) out.setTo(cv::Scalar(0), labels == kUnset);
  out.setTo(cv::Scalar(kIgnoreLabel), labels == kForegroundMark);
  return out;
}

ToolImage::ToolImage(const RgbdFrame& frame, Eigen::Vector2i color_offset_px)
    : depth_(frame.depth_m),
      color_(frame.color),
      camera_(frame.camera),
      offset_(std::move(color_offset_px)) {}

bool ToolImage::colorAt(int u, int v, cv::Vec3b& rgb) const {
  const int cu = u + offset_.x(), cv_ = v + offset_.y();
  if (color_.empty() || cu < 0 || cv_ < 0 || cu >= color_.cols || cv_ >= color_.rows) return false;
  rgb = color_.at<cv::Vec3b>(cv_, cu);
  return true;
}

Result<const cv::Mat*> ToolImage::points() {
  if (points_.empty()) {
    SEMMAP_ASSIGN_OR_RETURN(points_, pointImage(depth_, camera_));
  }
  return &points_;
}

Result<const cv::Mat*> ToolImage::normals(int block_px) {
  if (normals_.empty() || normals_block_ != block_px) {
    NormalOptions o;
    o.block_px = block_px;
    SEMMAP_ASSIGN_OR_RETURN(normals_, blockSmoothedNormals(depth_, camera_, o));
    normals_block_ = block_px;
  }
  return &normals_;
}

Result<std::optional<PlaneC>> seedPlane(const Operation& op, ToolImage& image) {
  const int su = op.seed_px.x(), sv = op.seed_px.y();
  if (su < 0 || sv < 0 || su >= image.width() || sv >= image.height())
    return invalidArgumentError("seed " + px(op.seed_px) + " is outside the image");
  SEMMAP_ASSIGN_OR_RETURN(const cv::Mat* normals, image.normals(op.normal_block_px));
  SEMMAP_ASSIGN_OR_RETURN(const cv::Mat* points, image.points());
  const cv::Vec3f n = normals->at<cv::Vec3f>(sv, su);
  const cv::Vec3f p = points->at<cv::Vec3f>(sv, su);
  if (!(image.depth().at<float>(sv, su) > 0.0f) || n == cv::Vec3f(0, 0, 0))
    return std::optional<PlaneC>();
  const float cos_max = std::cos(op.plane_angle_deg * static_cast<float>(M_PI) / 180.0f);
  return std::optional<PlaneC>(
      refinePlane(PlaneC{Eigen::Vector3f(p[0], p[1], p[2]), Eigen::Vector3f(n[0], n[1], n[2])},
                  *points, *normals, op.plane_distance_m, cos_max));
}

Result<ToolResult> applyTool(const Operation& op, const Eigen::Vector2i& seed_px,
                             const cv::Rect& rect_px, ToolImage& image, LabelState& state,
                             const std::optional<PlaneC>& plane) {
  const int w = image.width(), h = image.height();
  if (state.labels.cols != w || state.labels.rows != h)
    return invalidArgumentError("label state size does not match the image");
  ToolResult result;
  const bool seeded = hasSeed(op.tool);
  if (seeded && (seed_px.x() < 0 || seed_px.y() < 0 || seed_px.x() >= w || seed_px.y() >= h)) {
    return invalidArgumentError("seed " + px(seed_px) + " is outside the image");
  }
  const int su = seed_px.x(), sv = seed_px.y();
  const std::uint16_t target_value = op.target == Target::kForeground ? kForegroundMark : 0;
  switch (op.tool) {
    case Tool::kRectangle: {
      const cv::Rect box = rect_px & cv::Rect(0, 0, w, h);
      if (box.area() == 0 || box != rect_px)
        return invalidArgumentError("rectangle lies (partly) outside the image");
      for (int v = 0; v < h; ++v) {
        auto* l = state.labels.ptr<std::uint16_t>(v);
        auto* k = state.locked.ptr<std::uint8_t>(v);
        for (int u = 0; u < w; ++u) {
          if (box.contains(cv::Point(u, v)) || k[u]) continue;
          k[u] = 255;
          if (l[u] != 0) ++result.changed_pixels;
          l[u] = 0;
        }
      }
      return result;
    }
    case Tool::kExtractPlane: {
      std::optional<PlaneC> pl = plane;
      if (!pl) {
        SEMMAP_ASSIGN_OR_RETURN(pl, seedPlane(op, image));
      }
      if (!pl) {
        result.seed_unusable = true;
        return result;
      }
      SEMMAP_ASSIGN_OR_RETURN(const cv::Mat* normals, image.normals(op.normal_block_px));
      SEMMAP_ASSIGN_OR_RETURN(const cv::Mat* points, image.points());
      const float cos_max = std::cos(op.plane_angle_deg * static_cast<float>(M_PI) / 180.0f);
      // A plane carried from another image is off by the pose error: fit it
      // again to this image's points.
      if (plane) pl = refinePlane(*pl, *points, *normals, op.plane_distance_m, cos_max);
      const cv::Vec3f n(pl->normal_C.x(), pl->normal_C.y(), pl->normal_C.z());
      const cv::Vec3f p0(pl->point_C.x(), pl->point_C.y(), pl->point_C.z());
      for (int v = 0; v < h; ++v) {
        auto* l = state.labels.ptr<std::uint16_t>(v);
        const auto* k = state.locked.ptr<std::uint8_t>(v);
        const auto* p = points->ptr<cv::Vec3f>(v);
        const auto* np = normals->ptr<cv::Vec3f>(v);
        for (int u = 0; u < w; ++u) {
          if (k[u] || p[u][2] <= 0.0f || !growable(l[u], 0) || l[u] == target_value) continue;
          if (std::abs((p[u] - p0).dot(n)) > op.plane_distance_m) continue;
          // Normals face their own camera; the plane's may face either way.
          if (std::abs(np[u].dot(n)) < cos_max) continue;
          l[u] = target_value;
          ++result.changed_pixels;
        }
      }
      return result;
    }
    case Tool::kColorGrow: {
      cv::Vec3b seed_rgb;
      if (!growable(state.labels.at<std::uint16_t>(sv, su),
                    state.locked.at<std::uint8_t>(sv, su)) ||
          !image.colorAt(su, sv, seed_rgb)) {
        result.seed_unusable = true;
        return result;
      }
      float lo[3], hi[3];
      for (int c = 0; c < 3; ++c) {
        lo[c] = static_cast<float>(seed_rgb[c]) - op.color_low[c];
        hi[c] = static_cast<float>(seed_rgb[c]) + op.color_high[c];
      }
      result.changed_pixels = flood(state, seed_px, target_value, [&](int u, int v, int, int) {
        cv::Vec3b rgb;
        if (!image.colorAt(u, v, rgb)) return false;
        for (int c = 0; c < 3; ++c) {
          const float x = rgb[c];
          if (x < lo[c] || x > hi[c]) return false;
        }
        return true;
      });
      return result;
    }
    case Tool::kDepthGrow: {
      const cv::Mat& depth = image.depth();
      const float d0 = depth.at<float>(sv, su);
      if (!(d0 > 0.0f) || !growable(state.labels.at<std::uint16_t>(sv, su),
                                    state.locked.at<std::uint8_t>(sv, su))) {
        result.seed_unusable = true;
        return result;
      }
      const float lo = d0 - op.depth_low_m, hi = d0 + op.depth_high_m, step = op.depth_step_m;
      result.changed_pixels =
          flood(state, seed_px, target_value, [&](int u, int v, int fu, int fv) {
            const float d = depth.at<float>(v, u);
            if (!(d > 0.0f) || d < lo || d > hi) return false;
            return step <= 0.0f || std::abs(d - depth.at<float>(fv, fu)) <= step;
          });
      return result;
    }
    case Tool::kAssignClass: {
      const std::uint16_t instance = state.next_instance;
      bool any = false;
      for (int v = 0; v < h; ++v) {
        auto* l = state.labels.ptr<std::uint16_t>(v);
        auto* inst = state.instances.ptr<std::uint16_t>(v);
        for (int u = 0; u < w; ++u) {
          if (l[u] != kForegroundMark) continue;
          l[u] = op.class_id;
          inst[u] = op.class_id == 0 ? 0 : instance;
          ++result.changed_pixels;
          any = true;
        }
      }
      if (any && op.class_id != 0 && state.next_instance < 0xFFFF) ++state.next_instance;
      return result;
    }
    case Tool::kPixel: {
      const int r = op.radius_px;
      for (int v = std::max(0, sv - r); v <= std::min(h - 1, sv + r); ++v) {
        for (int u = std::max(0, su - r); u <= std::min(w - 1, su + r); ++u) {
          if ((u - su) * (u - su) + (v - sv) * (v - sv) > r * r) continue;
          if (state.locked.at<std::uint8_t>(v, u)) continue;
          std::uint16_t& l = state.labels.at<std::uint16_t>(v, u);
          if (l != target_value) ++result.changed_pixels;
          l = target_value;
          state.instances.at<std::uint16_t>(v, u) = 0;
        }
      }
      return result;
    }
  }
  return internalError("unknown tool");
}

}  // namespace semmap::annotate
