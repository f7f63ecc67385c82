#include "semmap/datasets/osd_reader.h"

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <system_error>

#include <spdlog/spdlog.h>

#include "dataset_io.h"
#include "semmap/core/strings.h"
#include "semmap/datasets/camera_file.h"

namespace semmap {
namespace {
namespace fs = std::filesystem;
using namespace internal;

constexpr double kOsdDepthUnitsPerM = 1000.0;
// OSD instance values (README): 0 = no label, 1 = table, k >= 2 objects.
constexpr int kOsdNoLabel = 0;
constexpr int kOsdTable = 1;
constexpr const char* kOccluded = "occluded";

/// A PNG's size from its IHDR chunk (bytes 16..23, big-endian), without
/// decoding it; nullopt when the file is not a readable PNG (read() then
/// reports why).
std::optional<std::pair<std::uint32_t, std::uint32_t>> pngSize(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::array<unsigned char, 24> h{};
  if (!in.read(reinterpret_cast<char*>(h.data()), static_cast<std::streamsize>(h.size())))
    return std::nullopt;
  static constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (!std::equal(h.begin(), h.begin() + 8, kSignature) || h[12] != 'I' || h[13] != 'H' ||
      h[14] != 'D' || h[15] != 'R') {
    return std::nullopt;
  }
  auto be32 = [&](int at) {
    return (std::uint32_t{h[at]} << 24) | (std::uint32_t{h[at + 1]} << 16) |
           (std::uint32_t{h[at + 2]} << 8) | std::uint32_t{h[at + 3]};
  };
  return std::make_pair(be32(16), be32(20));
}

/// "unorganised point cloud: N × 1" for a depth image one pixel high (or
/// wide): some mOSD clouds were stored as a list of points, not an image.
std::optional<std::string> unorganisedCloud(const std::string& depth_path) {
  const auto size = pngSize(depth_path);
  if (!size || (size->second != 1 && size->first != 1) || size->first * size->second <= 1)
    return std::nullopt;
  return "unorganised point cloud: " + std::to_string(size->first) + " × " +
         std::to_string(size->second);
}

struct OsdFrame {
  std::string name;
  std::string color_path, depth_path, instance_path;
  std::map<int, ClassId> instance_class;  ///< object instances (k >= 2) of this frame
};

class OsdSource final : public FolderSource<OsdFrame> {
 public:
  OsdSource() : FolderSource(kOsdDepthUnitsPerM) {}

  std::string format() const override { return "osd"; }
  bool hasPoses() const override { return false; }
  Result<std::optional<Eigen::Isometry3d>> readPose(std::size_t index) const override {
    SEMMAP_RETURN_IF_ERROR(checkIndex(index));
    return std::optional<Eigen::Isometry3d>();
  }

  Result<RgbdFrame> read(std::size_t index) const override {
    SEMMAP_RETURN_IF_ERROR(checkIndex(index));
    const OsdFrame& f = frames_[index];
    RgbdFrame frame;
    frame.name = f.name;
    frame.camera = camera_;
    frame.timestamp_s = static_cast<double>(index);
    if (const auto cloud = unorganisedCloud(f.depth_path))
      return invalidArgumentError(f.depth_path + ": " + *cloud + ", not an image");
    SEMMAP_ASSIGN_OR_RETURN(frame.depth_m, readDepthForCamera(f.depth_path, units_per_m_, range_,
                                                              camera_, camera_source_ + " says"));
    SEMMAP_ASSIGN_OR_RETURN(frame.color,
                            readColorForDepth(f.color_path, frame.depth_m, f.depth_path));
    if (!f.instance_path.empty()) {
      SEMMAP_ASSIGN_OR_RETURN(frame.instances,
                              readInstancesForDepth(f.instance_path, frame.depth_m));
      if (classes_) {
        SEMMAP_ASSIGN_OR_RETURN(frame.labels, labelsOf(f, frame.instances));
      }
    }
    SEMMAP_RETURN_IF_ERROR(frame.validate());
    return frame;
  }

  Result<cv::Mat> labelsOf(const OsdFrame& f, const cv::Mat& instances) const {
    cv::Mat labels(instances.size(), CV_16UC1);
    // Instance ids come from the file; objects.csv decides their class, so
    // an id without a row is a data error, not background.
    for (int r = 0; r < instances.rows; ++r) {
      const auto* in = instances.ptr<std::uint16_t>(r);
      auto* out = labels.ptr<std::uint16_t>(r);
      for (int c = 0; c < instances.cols; ++c) {
        const int k = in[c];
        if (k == kOsdNoLabel) {
          out[c] = kIgnoreLabel;
        } else if (k == kOsdTable) {
          out[c] = 0;
        } else if (scheme_ == "object") {
          out[c] = 1;
        } else {
          const auto it = f.instance_class.find(k);
          if (it == f.instance_class.end()) {
            return invalidArgumentError(f.instance_path + ": instance " + std::to_string(k) +
                                        " at (" + std::to_string(c) + ", " + std::to_string(r) +
                                        ") has no row for frame " + f.name + " in " + objects_csv_);
          }
          out[c] = it->second;
        }
      }
    }
    return labels;
  }

  std::string scheme_;
  std::string objects_csv_;
};

struct CsvObject {
  int instance = 0;
  std::string cls;
  int line = 0;
};

Result<std::map<std::string, std::vector<CsvObject>>> readObjectsCsv(const std::string& path) {
  SEMMAP_ASSIGN_OR_RETURN(std::string text, readTextFile(path));
  std::map<std::string, std::vector<CsvObject>> objects;
  const auto lines = linesOf(text);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string line(trim(lines[i]));
    if (line.empty() || line.front() == '#') continue;
    const std::string at = path + ":" + std::to_string(i + 1);
    auto fields = split(line, ',');
    for (auto& field : fields) field = std::string(trim(field));
    if (fields.size() != 4) {
      return invalidArgumentError(at + ": expected 'frame,instance,class,pixels', got " +
                                  std::to_string(fields.size()) + " fields");
    }
    if (fields[0] == "frame") continue;  // header
    SEMMAP_ASSIGN_OR_RETURN(long long instance, parseInt(fields[1], at + ": instance"));
    if (instance < 2 || instance > 65535) {
      return invalidArgumentError(at + ": instance " + fields[1] +
                                  " must be in 2..65535 (0 = none, 1 = table)");
    }
    SEMMAP_ASSIGN_OR_RETURN(long long pixels, parseInt(fields[3], at + ": pixels"));
    if (pixels < 0) return invalidArgumentError(at + ": pixel count " + fields[3] + " is negative");
    auto& list = objects[fields[0]];
    for (const auto& o : list) {
      if (o.instance == instance) {
        return invalidArgumentError(at + ": frame " + fields[0] + " instance " + fields[1] +
                                    " listed twice");
      }
    }
    list.push_back({static_cast<int>(instance), fields[2], static_cast<int>(i + 1)});
  }
  return objects;
}

}  // namespace

Result<ClassTable> osdClassTable(const std::string& scheme) {
  const std::array<std::uint8_t, 3> grey{128, 128, 128};
  if (scheme == "object") {
    return ClassTable::create({{0, "background", grey}, {1, "object", {255, 0, 200}}});
  }
  if (scheme == "shape") {
    return ClassTable::create(
        {{0, "background", grey}, {1, "box", {230, 160, 40}}, {2, "cylinder", {40, 120, 255}}});
  }
  return invalidArgumentError("OSD scheme '" + scheme + "' is not one of: shape, object");
}

Result<std::unique_ptr<FrameSource>> openOsdDataset(const std::string& dir,
                                                    const DatasetOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  const fs::path root(dir);
  if (!isDirectory(root)) return notFoundError("OSD folder " + dir + " is not a directory");
  auto source = std::make_unique<OsdSource>();
  source->dir_ = dir;
  source->scheme_ = options.scheme.empty() ? "shape" : options.scheme;
  source->range_ = options.depth_range;
  if (options.depth_units_per_m > 0.0) source->units_per_m_ = options.depth_units_per_m;

  std::vector<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string file = it->path().filename().string();
    static constexpr std::string_view kSuffix = "-depth.png";
    if (file.size() > kSuffix.size() && file.ends_with(kSuffix)) {
      names.push_back(file.substr(0, file.size() - kSuffix.size()));
    }
  }
  if (ec) return internalError("cannot list " + dir + ": " + ec.message());
  if (names.empty()) return invalidArgumentError(dir + ": no NAME-depth.png files");
  std::sort(names.begin(), names.end(), naturalLess);

  bool any_instance = false;
  for (const auto& name : names) any_instance |= isFile(root / (name + "-instance.png"));
  const std::string objects_csv = (root / "objects.csv").string();
  source->objects_csv_ = objects_csv;
  std::map<std::string, std::vector<CsvObject>> objects;
  const bool has_csv = isFile(objects_csv);
  if (has_csv) {
    SEMMAP_ASSIGN_OR_RETURN(objects, readObjectsCsv(objects_csv));
  } else if (any_instance && source->scheme_ == "shape") {
    return notFoundError(
        dir +
        " has NAME-instance.png images but no objects.csv, which scheme 'shape' needs "
        "for the class of each instance (scheme 'object' does not)");
  }
  if (any_instance) {
    const std::string table_file = (root / ("classes-" + source->scheme_ + ".txt")).string();
    if (isFile(table_file)) {
      SEMMAP_ASSIGN_OR_RETURN(ClassTable table, ClassTable::readFile(table_file));
      source->classes_ = std::move(table);
    } else {
      SEMMAP_ASSIGN_OR_RETURN(ClassTable table, osdClassTable(source->scheme_));
      source->classes_ = std::move(table);
    }
  }

  std::size_t occluded = 0;
  std::vector<std::string> unorganised;  // "name (unorganised point cloud: N × 1)"
  for (std::size_t index = 0; index < names.size(); ++index) {
    const std::string& name = names[index];
    OsdFrame f;
    f.name = name;
    f.depth_path = (root / (name + "-depth.png")).string();
    f.color_path = (root / (name + "-color.png")).string();
    if (isFile(root / (name + "-instance.png")))
      f.instance_path = (root / (name + "-instance.png")).string();
    bool has_occluded = false;
    if (auto it = objects.find(name); it != objects.end()) {
      for (const CsvObject& o : it->second) {
        if (o.cls == kOccluded) {
          has_occluded = true;
          continue;
        }
        if (source->scheme_ == "object") continue;
        const auto id = source->classes_ ? source->classes_->find(o.cls) : std::nullopt;
        if (!id || *id == 0) {
          return invalidArgumentError(objects_csv + ":" + std::to_string(o.line) + ": class '" +
                                      o.cls + "' is not an object class of scheme '" +
                                      source->scheme_ + "'");
        }
        f.instance_class[o.instance] = *id;
      }
    }
    // Frames outside the selection are neither used nor dropped: the count
    // of dropped frames is of the selection (issue 21).
    if (!options.frames.matches(index, name)) continue;
    if (has_occluded && source->scheme_ == "shape") {
      ++occluded;
      continue;
    }
    // A cloud with no image structure has no pixels to label or fuse.
    if (const auto cloud = unorganisedCloud(f.depth_path)) {
      unorganised.push_back(name + " (" + *cloud + ")");
      continue;
    }
    source->frames_.push_back(std::move(f));
  }
  source->dropped_ = occluded + unorganised.size();
  if (occluded > 0) {
    source->dropped_reason_ =
        std::to_string(occluded) + " frame(s) with occluded objects (scheme 'shape')";
  }
  if (!unorganised.empty()) {
    std::string list;
    for (const auto& u : unorganised) list += (list.empty() ? "" : ", ") + u;
    const std::string reason =
        std::to_string(unorganised.size()) + " unorganised point cloud(s), not images: " + list;
    source->dropped_reason_ += (source->dropped_reason_.empty() ? "" : "; ") + reason;
    spdlog::warn("{}: skipping {}", dir, reason);
  }
  if (source->frames_.empty()) {
    if (!unorganised.empty() && occluded == 0 && unorganised.size() == 1) {
      return invalidArgumentError(dir + ": frame selection '" + options.frames.text() +
                                  "' selects only " + unorganised.front() +
                                  ", which has no image to read");
    }
    return invalidArgumentError(
        dir + ": frame selection '" + options.frames.text() + "' with scheme '" + source->scheme_ +
        "' selects none of the " + std::to_string(names.size()) + " frames" +
        (source->dropped_reason_.empty() ? std::string()
                                         : " (dropped: " + source->dropped_reason_ + ")"));
  }

  // The intrinsics the OSD README gives (for 640x480; they scale with the image).
  SEMMAP_ASSIGN_OR_RETURN(const PinholeCamera osd, kinectDefaultCamera());
  SEMMAP_RETURN_IF_ERROR(source->readCamera(root, osd, "the OSD intrinsics"));
  return std::unique_ptr<FrameSource>(std::move(source));
}

}  // namespace semmap
