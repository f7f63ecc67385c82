#include "semmap/datasets/camera_file.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <vector>

#include "dataset_io.h"
#include "semmap/core/strings.h"

namespace semmap {
namespace {
using internal::fieldsOf;
using internal::linesOf;

std::string formatDouble(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}
}  // namespace

Result<PinholeCamera> parseCameraText(std::string_view text, std::string_view source) {
  const std::string where(source);
  std::vector<std::string> values;
  int value_line = 0;
  const auto lines = linesOf(std::string(text));
  for (std::size_t i = 0; i < lines.size(); ++i) {
    auto fields = fieldsOf(lines[i]);
    if (fields.empty()) continue;
    if (value_line != 0) {
      return invalidArgumentError(
          where + ":" + std::to_string(i + 1) +
          ": expected one line 'width height fx fy cx cy [k1 k2 p1 p2 k3]', found a second");
    }
    value_line = static_cast<int>(i + 1);
    values = std::move(fields);
  }
  if (value_line == 0) return invalidArgumentError(where + ": no 'width height fx fy cx cy' line");
  const std::string at = where + ":" + std::to_string(value_line);
  if (values.size() != 6 && values.size() != 11) {
    return invalidArgumentError(
        at + ": expected 6 values (width height fx fy cx cy) or 11 (plus k1 k2 p1 p2 k3), got " +
        std::to_string(values.size()));
  }
  PinholeCamera::Intrinsics k;
  SEMMAP_ASSIGN_OR_RETURN(long long width, parseInt(values[0], at + ": width"));
  SEMMAP_ASSIGN_OR_RETURN(long long height, parseInt(values[1], at + ": height"));
  if (width <= 0 || height <= 0 || width > PinholeCamera::kMaxImageSidePx ||
      height > PinholeCamera::kMaxImageSidePx) {
    return invalidArgumentError(at + ": image size " + values[0] + "x" + values[1] +
                                " out of range");
  }
  k.width_px = static_cast<int>(width);
  k.height_px = static_cast<int>(height);
  double* targets[] = {&k.fx, &k.fy, &k.cx, &k.cy};
  const char* names[] = {"fx", "fy", "cx", "cy"};
  for (int i = 0; i < 4; ++i) {
    SEMMAP_ASSIGN_OR_RETURN(*targets[i], parseDouble(values[2 + i], at + ": " + names[i]));
  }
  if (values.size() == 11) {
    for (int i = 0; i < 5; ++i) {
      SEMMAP_ASSIGN_OR_RETURN(k.distortion[i], parseDouble(values[6 + i], at + ": distortion"));
    }
  }
  auto camera = PinholeCamera::create(k);
  if (!camera.isOk()) return camera.status().withContext(at);
  return camera;
}

Result<PinholeCamera> readCameraFile(const std::string& path) {
  SEMMAP_ASSIGN_OR_RETURN(std::string text, internal::readTextFile(path));
  return parseCameraText(text, path);
}

std::string cameraToText(const PinholeCamera& camera) {
  const auto& k = camera.intrinsics();
  std::string text =
      "# width height fx fy cx cy k1 k2 p1 p2 k3 (pixels; OpenCV distortion order)\n";
  text += std::to_string(k.width_px);
  text += ' ';
  text += std::to_string(k.height_px);
  for (double v : {k.fx, k.fy, k.cx, k.cy, k.distortion[0], k.distortion[1], k.distortion[2],
                   k.distortion[3], k.distortion[4]}) {
    text += ' ';
    text += formatDouble(v);
  }
  text += '\n';
  return text;
}

Status writeCameraFile(const std::string& path, const PinholeCamera& camera) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << cameraToText(camera);
  out.close();
  if (!out) return internalError("cannot write " + path);
  return okStatus();
}

Result<PinholeCamera> readIntrinsicsMatrixFile(const std::string& path, int width_px,
                                               int height_px) {
  SEMMAP_ASSIGN_OR_RETURN(std::string text, internal::readTextFile(path));
  return parseIntrinsicsMatrix(text, width_px, height_px, path);
}

Result<PinholeCamera> parseIntrinsicsMatrix(std::string_view text, int width_px, int height_px,
                                            std::string_view source) {
  const std::string path(source);
  std::vector<double> values;
  for (const std::string& line : linesOf(std::string(text))) {
    for (const std::string& field : fieldsOf(line)) {
      SEMMAP_ASSIGN_OR_RETURN(double v, parseDouble(field, path + ": intrinsics value"));
      values.push_back(v);
    }
  }
  if (values.size() != 9) {
    return invalidArgumentError(path + ": expected a 3x3 intrinsics matrix (9 numbers), got " +
                                std::to_string(values.size()));
  }
  if (std::abs(values[1]) > 1e-9 || std::abs(values[3]) > 1e-9 || std::abs(values[6]) > 1e-9 ||
      std::abs(values[7]) > 1e-9 || std::abs(values[8] - 1.0) > 1e-9) {
    return invalidArgumentError(path +
                                ": intrinsics matrix must be [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
  }
  auto camera =
      PinholeCamera::create(width_px, height_px, values[0], values[4], values[2], values[5]);
  if (!camera.isOk()) return camera.status().withContext(path);
  return camera;
}

}  // namespace semmap
