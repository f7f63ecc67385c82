#include "semmap/map/map_export.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <type_traits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "npz_writer.h"
#include "semmap/core/json.h"

namespace semmap {

namespace {

Status writeBytes(const std::string& path, const std::string& bytes, const char* what) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
    return internalError(std::string("cannot open ") + what + " file " + path + " for writing");
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) return internalError(std::string("cannot write ") + what + " file " + path);
  return okStatus();
}

template <typename T>
void appendLittleEndian(std::string& out, T value) {
  static_assert(std::is_trivially_copyable_v<T>);
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

/// PLY comments and JSON strings must stay on one line and be valid text.
std::string sanitiseName(const std::string& name) {
  std::string out;
  for (const char c : name) out.push_back(static_cast<unsigned char>(c) < 0x20 ? ' ' : c);
  return out;
}

std::string number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6f", v);
  return buf;
}

std::string vec3(const Eigen::Vector3d& v) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), "[%s, %s, %s]", number(v.x()).c_str(), number(v.y()).c_str(),
                number(v.z()).c_str());
  return buf;
}

}  // namespace

Status PlyExportOptions::validate() const {
  if (!(min_belief >= 0.0f && min_belief <= 1.0f)) {
    return invalidArgumentError("PLY export min_belief " + std::to_string(min_belief) +
                                " is not in [0, 1]");
  }
  return okStatus();
}

Result<std::string> plyBytes(const MapIndex& index, const PlyExportOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  const ClassTable& classes = index.map().classTable();
  std::size_t count = 0;
  for (const IndexedVoxel& v : index.voxels()) count += v.confidence >= options.min_belief ? 1 : 0;
  const bool binary = options.encoding == PlyEncoding::kBinaryLittleEndian;
  std::string out;
  out += "ply\n";
  out += binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out +=
      "comment semmap semantic map export: occupied voxel centres, argmax class colour, label, "
      "confidence";
  out += options.class_probabilities ? ", prob_<class> per class\n" : "\n";
  out += "comment voxel_size_m " + number(index.voxelSizeM()) + "\n";
  for (const ClassInfo& c : classes.classes()) {
    out += "comment class " + std::to_string(c.index) + " " + sanitiseName(c.name) + "\n";
  }
  out += "element vertex " + std::to_string(count) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "property ushort label\nproperty float confidence\n";
  const int num_classes = options.class_probabilities ? index.numClasses() : 0;
  for (int c = 0; c < num_classes; ++c) out += "property float prob_" + std::to_string(c) + "\n";
  out += "end_header\n";
  out.reserve(out.size() + count * (binary ? 21 + 4 * static_cast<std::size_t>(num_classes)
                                           : 48 + 9 * static_cast<std::size_t>(num_classes)));
  char line[160];
  std::vector<float> probabilities(static_cast<std::size_t>(std::max(1, index.numClasses())));
  for (const IndexedVoxel& v : index.voxels()) {
    if (v.confidence < options.min_belief) continue;
    if (num_classes > 0) index.map().probabilities(*v.node, probabilities.data());
    const auto rgb = classes.color(v.label);
    if (binary) {
      appendLittleEndian(out, v.center_W.x());
      appendLittleEndian(out, v.center_W.y());
      appendLittleEndian(out, v.center_W.z());
      out.push_back(static_cast<char>(rgb[0]));
      out.push_back(static_cast<char>(rgb[1]));
      out.push_back(static_cast<char>(rgb[2]));
      appendLittleEndian(out, static_cast<std::uint16_t>(v.label));
      appendLittleEndian(out, v.confidence);
      for (int c = 0; c < num_classes; ++c)
        appendLittleEndian(out, probabilities[static_cast<std::size_t>(c)]);
    } else {
      std::snprintf(line, sizeof(line), "%.6f %.6f %.6f %u %u %u %u %.6f",
                    static_cast<double>(v.center_W.x()), static_cast<double>(v.center_W.y()),
                    static_cast<double>(v.center_W.z()), static_cast<unsigned>(rgb[0]),
                    static_cast<unsigned>(rgb[1]), static_cast<unsigned>(rgb[2]),
                    static_cast<unsigned>(v.label), static_cast<double>(v.confidence));
      out += line;
      for (int c = 0; c < num_classes; ++c) {
        std::snprintf(line, sizeof(line), " %.6f",
                      static_cast<double>(probabilities[static_cast<std::size_t>(c)]));
        out += line;
      }
      out += '\n';
    }
  }
  return out;
}

Status writePly(const MapIndex& index, const std::string& path, const PlyExportOptions& options) {
  SEMMAP_ASSIGN_OR_RETURN(std::string bytes, plyBytes(index, options));
  return writeBytes(path, bytes, "PLY");
}

Status VoxelArraysOptions::validate() const {
  if (!(min_belief >= 0.0f && min_belief <= 1.0f)) {
    return invalidArgumentError("voxel arrays min_belief " + std::to_string(min_belief) +
                                " is not in [0, 1]");
  }
  return okStatus();
}

Result<std::string> voxelArraysNpzBytes(const MapIndex& index, const VoxelArraysOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  const ClassTable& classes = index.map().classTable();
  const int num_classes = index.numClasses();
  const auto c_count = static_cast<std::uint64_t>(num_classes);
  std::uint64_t n = 0;
  for (const IndexedVoxel& v : index.voxels()) n += v.confidence >= options.min_belief ? 1 : 0;
  npz::Array center{"center_W", "<f4", {n, 3}, {}}, key{"key", "<u2", {n, 3}, {}},
      label{"label", "<u2", {n}, {}}, confidence{"confidence", "<f4", {n}, {}},
      probabilities{"probabilities", "<f4", {n, c_count}, {}},
      observations{"observations", "<u2", {n}, {}};
  center.data.reserve(n * 12);
  key.data.reserve(n * 6);
  probabilities.data.reserve(n * c_count * 4);
  std::vector<float> p(static_cast<std::size_t>(std::max(1, num_classes)));
  for (const IndexedVoxel& v : index.voxels()) {
    if (v.confidence < options.min_belief) continue;
    for (int a = 0; a < 3; ++a) {
      appendLittleEndian(center.data, v.center_W[a]);
      appendLittleEndian(key.data, v.key[static_cast<std::size_t>(a)]);
    }
    appendLittleEndian(label.data, static_cast<std::uint16_t>(v.label));
    appendLittleEndian(confidence.data, v.confidence);
    index.map().probabilities(*v.node, p.data());
    for (int c = 0; c < num_classes; ++c)
      appendLittleEndian(probabilities.data, p[static_cast<std::size_t>(c)]);
    appendLittleEndian(observations.data, v.observations);
  }
  std::vector<std::u32string> names;
  std::size_t width = 1;
  for (const ClassInfo& c : classes.classes()) {
    names.push_back(npz::decodeUtf8(c.name));
    width = std::max(width, names.back().size());
  }
  npz::Array class_names{"class_names", "<U" + std::to_string(width), {names.size()}, {}};
  npz::Array class_rgb{"class_rgb", "|u1", {names.size(), 3}, {}};
  for (std::size_t i = 0; i < names.size(); ++i) {
    for (std::size_t k = 0; k < width; ++k) {
      appendLittleEndian(class_names.data,
                         static_cast<std::uint32_t>(k < names[i].size() ? names[i][k] : 0));
    }
    for (const std::uint8_t channel : classes.classes()[i].rgb)
      class_rgb.data.push_back(static_cast<char>(channel));
  }
  npz::Array voxel_size{"voxel_size_m", "<f8", {}, {}};
  appendLittleEndian(voxel_size.data, index.voxelSizeM());
  return npz::npzBytes({center, key, label, confidence, probabilities, observations, class_names,
                        class_rgb, voxel_size});
}

Status writeVoxelArraysNpz(const MapIndex& index, const std::string& path,
                           const VoxelArraysOptions& options) {
  SEMMAP_ASSIGN_OR_RETURN(std::string bytes, voxelArraysNpzBytes(index, options));
  return writeBytes(path, bytes, "npz");
}

std::string objectsToJson(const std::vector<MapObject>& objects, const ClassTable& classes,
                          double voxel_size_m) {
  std::string out = "{\n  \"voxel_size_m\": " + number(voxel_size_m) + ",\n  \"classes\": [";
  for (std::size_t i = 0; i < classes.classes().size(); ++i) {
    const ClassInfo& c = classes.classes()[i];
    out += i == 0 ? "\n" : ",\n";
    out += "    {\"index\": " + std::to_string(c.index) + ", \"name\": " + jsonString(c.name) +
           ", \"rgb\": [" + std::to_string(c.rgb[0]) + ", " + std::to_string(c.rgb[1]) + ", " +
           std::to_string(c.rgb[2]) + "]}";
  }
  out += "\n  ],\n  \"objects\": [";
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const MapObject& o = objects[i];
    out += i == 0 ? "\n" : ",\n";
    out += "    {\"rank\": " + std::to_string(i + 1) +
           ", \"class_id\": " + std::to_string(o.class_id) +
           ", \"class\": " + jsonString(o.class_name) + ", \"centroid_W\": " + vec3(o.centroid_W) +
           ", \"box_min_W\": " + vec3(o.box_W.min()) + ", \"box_max_W\": " + vec3(o.box_W.max()) +
           ", \"voxel_count\": " + std::to_string(o.voxel_count) +
           ", \"volume_m3\": " + number(o.volume_m3) +
           ", \"mean_belief\": " + number(o.mean_belief) +
           ", \"max_belief\": " + number(o.max_belief) + ", \"score\": " + number(o.score) +
           (o.confidence ? ", \"confidence\": " + number(*o.confidence) : std::string()) +
           ", \"views\": " + std::to_string(o.views) +
           ", \"view_spread_deg\": " + number(o.view_spread_deg) +
           ", \"mean_range_m\": " + number(o.mean_range_m) +
           ", \"last_seen_sequence\": " + std::to_string(o.last_seen_sequence) +
           ", \"last_seen_time_s\": " + number(o.last_seen_time_s) + "}";
  }
  out += objects.empty() ? "]\n}\n" : "\n  ]\n}\n";
  return out;
}

Status writeObjectsJson(const std::vector<MapObject>& objects, const ClassTable& classes,
                        double voxel_size_m, const std::string& path) {
  return writeBytes(path, objectsToJson(objects, classes, voxel_size_m), "objects JSON");
}

Status TopDownOptions::validate() const {
  if (!(pixels_per_m > 0.0 && pixels_per_m <= 2000.0)) {
    return invalidArgumentError("top-down pixels_per_m " + std::to_string(pixels_per_m) +
                                " is not in (0, 2000]");
  }
  if (margin_px < 0 || margin_px > 1000) {
    return invalidArgumentError("top-down margin_px " + std::to_string(margin_px) +
                                " is not in 0..1000");
  }
  if (std::isnan(max_z_m)) return invalidArgumentError("top-down max_z_m is NaN");
  return okStatus();
}

Result<cv::Mat> renderTopDown(const MapIndex& index, const std::vector<MapObject>& objects,
                              const TopDownOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (index.empty()) return failedPreconditionError("top-down view of an empty map");
  Eigen::AlignedBox3f box;
  for (const IndexedVoxel& v : index.voxels()) {
    if (v.center_W.z() <= options.max_z_m) box.extend(v.center_W);
  }
  if (box.isEmpty()) return failedPreconditionError("top-down view: no voxel below max_z_m");
  const float half = static_cast<float>(0.5 * index.voxelSizeM());
  box.min().array() -= half;
  box.max().array() += half;
  const double ppm = options.pixels_per_m;
  const double w = std::ceil((box.max().x() - box.min().x()) * ppm) + 2.0 * options.margin_px;
  const double h = std::ceil((box.max().y() - box.min().y()) * ppm) + 2.0 * options.margin_px;
  if (w > TopDownOptions::kMaxSidePx || h > TopDownOptions::kMaxSidePx) {
    return invalidArgumentError("top-down image would be " + std::to_string(static_cast<long>(w)) +
                                "x" + std::to_string(static_cast<long>(h)) + " px, more than " +
                                std::to_string(TopDownOptions::kMaxSidePx) +
                                "; lower pixels_per_m");
  }
  const int width = static_cast<int>(w), height = static_cast<int>(h);
  const ClassTable& classes = index.map().classTable();
  auto toPixel = [&](double x, double y) {
    return cv::Point2d((x - box.min().x()) * ppm + options.margin_px,
                       (box.max().y() - y) * ppm + options.margin_px);
  };

  cv::Mat top_z(height, width, CV_32FC1, cv::Scalar(-std::numeric_limits<float>::infinity()));
  cv::Mat labels(height, width, CV_16UC1, cv::Scalar(kIgnoreLabel));
  for (const IndexedVoxel& v : index.voxels()) {
    if (v.center_W.z() > options.max_z_m) continue;
    const cv::Point2d a = toPixel(v.center_W.x() - half, v.center_W.y() + half);
    const cv::Point2d b = toPixel(v.center_W.x() + half, v.center_W.y() - half);
    const int x0 = std::max(0, static_cast<int>(std::floor(a.x)));
    const int x1 = std::min(width - 1, static_cast<int>(std::ceil(b.x)) - 1);
    const int y0 = std::max(0, static_cast<int>(std::floor(a.y)));
    const int y1 = std::min(height - 1, static_cast<int>(std::ceil(b.y)) - 1);
    for (int y = y0; y <= y1; ++y) {
      float* zrow = top_z.ptr<float>(y);
      auto* lrow = labels.ptr<std::uint16_t>(y);
      for (int x = x0; x <= x1; ++x) {
        if (v.center_W.z() > zrow[x]) {
          zrow[x] = v.center_W.z();
          lrow[x] = v.label;
        }
      }
    }
  }
  const float zmin = box.min().z(), zrange = std::max(1e-3f, box.max().z() - box.min().z());
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int y = 0; y < height; ++y) {
    const float* zrow = top_z.ptr<float>(y);
    const auto* lrow = labels.ptr<std::uint16_t>(y);
    auto* px = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < width; ++x) {
      if (lrow[x] == kIgnoreLabel) continue;
      const auto rgb = classes.color(lrow[x]);
      const float shade = options.shade_height ? 0.45f + 0.55f * (zrow[x] - zmin) / zrange : 1.0f;
      px[x] = cv::Vec3b(static_cast<std::uint8_t>(rgb[0] * shade),
                        static_cast<std::uint8_t>(rgb[1] * shade),
                        static_cast<std::uint8_t>(rgb[2] * shade));
    }
  }
  if (options.draw_objects) {
    for (std::size_t i = 0; i < objects.size(); ++i) {
      const MapObject& o = objects[i];
      const auto rgb = o.class_id < classes.size() ? classes.color(o.class_id)
                                                   : std::array<std::uint8_t, 3>{0, 0, 0};
      const cv::Scalar color(rgb[0], rgb[1], rgb[2]);
      const cv::Point2d a = toPixel(o.box_W.min().x(), o.box_W.max().y());
      const cv::Point2d b = toPixel(o.box_W.max().x(), o.box_W.min().y());
      cv::rectangle(image, cv::Point(static_cast<int>(a.x), static_cast<int>(a.y)),
                    cv::Point(static_cast<int>(b.x), static_cast<int>(b.y)), cv::Scalar(0, 0, 0),
                    3);
      cv::rectangle(image, cv::Point(static_cast<int>(a.x), static_cast<int>(a.y)),
                    cv::Point(static_cast<int>(b.x), static_cast<int>(b.y)), color, 1);
      std::string text = "#";
      text += std::to_string(i + 1);
      text += ' ';
      text += o.class_name;
      const cv::Point org(static_cast<int>(a.x), std::max(12, static_cast<int>(a.y) - 4));
      cv::putText(image, text, org, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 3,
                  cv::LINE_AA);
      cv::putText(image, text, org, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                  cv::LINE_AA);
    }
  }
  return image;
}

Status writeTopDownPng(const MapIndex& index, const std::vector<MapObject>& objects,
                       const std::string& path, const TopDownOptions& options) {
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat rgb, renderTopDown(index, objects, options));
  cv::Mat bgr;
  try {
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imwrite(path, bgr)) return internalError("cannot write top-down PNG " + path);
  } catch (const cv::Exception& e) {
    return internalError("cannot write top-down PNG " + path + ": " + e.what());
  }
  return okStatus();
}

}  // namespace semmap
