#include "semmap/datasets/frames_reader.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "dataset_io.h"
#include "semmap/camera/pose.h"
#include "semmap/core/strings.h"
#include "semmap/datasets/camera_file.h"

namespace semmap {
namespace {
namespace fs = std::filesystem;
using namespace internal;

constexpr double kFramesDepthUnitsPerM = 1000.0;

struct FrameFiles {
  std::string name;  ///< frame-NNNNNN
  std::size_t number = 0;
  std::string depth_path;
  std::string color_path;  ///< empty when neither .color.png nor .color.jpg exists
  std::string pose_path;
  std::string label_path;  ///< empty when the frame has no label file
};

Result<Eigen::Isometry3d> readPoseMatrixFile(const std::string& path) {
  SEMMAP_ASSIGN_OR_RETURN(std::string text, readTextFile(path));
  return parsePoseMatrix(text, path);
}

class FramesSource final : public FolderSource<FrameFiles> {
 public:
  FramesSource() : FolderSource(kFramesDepthUnitsPerM) {}

  std::string format() const override { return "frames"; }
  bool hasPoses() const override { return has_poses_; }

  Result<std::optional<Eigen::Isometry3d>> readPose(std::size_t index) const override {
    SEMMAP_RETURN_IF_ERROR(checkIndex(index));
    if (!has_poses_) return std::optional<Eigen::Isometry3d>();
    SEMMAP_ASSIGN_OR_RETURN(Eigen::Isometry3d T, readPoseMatrixFile(frames_[index].pose_path));
    return std::optional<Eigen::Isometry3d>(T);
  }

  Result<RgbdFrame> read(std::size_t index) const override {
    SEMMAP_RETURN_IF_ERROR(checkIndex(index));
    const FrameFiles& f = frames_[index];
    RgbdFrame frame;
    frame.name = f.name;
    frame.camera = camera_;
    SEMMAP_ASSIGN_OR_RETURN(frame.depth_m, readDepthForCamera(f.depth_path, units_per_m_, range_,
                                                              camera_, "the first frame's is"));
    if (f.color_path.empty()) {
      return notFoundError(dir_ + ": " + f.name + " has a depth image but no " + f.name +
                           ".color.png or .color.jpg");
    }
    SEMMAP_ASSIGN_OR_RETURN(frame.color,
                            readColorForDepth(f.color_path, frame.depth_m, f.depth_path));
    if (has_poses_) {
      SEMMAP_ASSIGN_OR_RETURN(Eigen::Isometry3d T, readPoseMatrixFile(f.pose_path));
      frame.T_W_C = T;
    }
    if (!f.label_path.empty()) {
      SEMMAP_ASSIGN_OR_RETURN(frame.labels,
                              readLabelsForDepth(f.label_path, *classes_, frame.depth_m));
    }
    // The layout has no timestamps; the frame number stands in for one
    // (converting to seconds would need a frame rate the files do not state).
    frame.timestamp_s = static_cast<double>(f.number);
    SEMMAP_RETURN_IF_ERROR(frame.validate());
    return frame;
  }

  bool has_poses_ = false;
};

// "frame-000012.depth.png" → 12; nullopt for anything else.
std::optional<std::size_t> frameNumber(const std::string& file) {
  static constexpr std::string_view kPrefix = "frame-", kSuffix = ".depth.png";
  if (!file.starts_with(kPrefix) || !file.ends_with(kSuffix)) return std::nullopt;
  const std::string digits =
      file.substr(kPrefix.size(), file.size() - kPrefix.size() - kSuffix.size());
  if (digits.empty() || digits.size() > 9 ||
      digits.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  return static_cast<std::size_t>(std::stoul(digits));
}

bool holdsFrames(const fs::path& dir) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (frameNumber(it->path().filename().string())) return true;
  }
  return false;
}

}  // namespace

std::vector<std::string> sceneSequenceFolders(const std::string& dir) {
  const fs::path root(dir);
  std::vector<std::string> out;
  if (!isDirectory(root) || holdsFrames(root)) return out;
  std::error_code ec;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code dec;
    if (it->is_directory(dec) && holdsFrames(it->path())) out.push_back(it->path().string());
  }
  std::sort(out.begin(), out.end(), naturalLess);
  return out;
}

Result<Eigen::Isometry3d> parsePoseMatrix(std::string_view text, std::string_view source) {
  const std::string path(source);
  std::vector<double> values;
  const auto lines = linesOf(std::string(text));
  for (std::size_t i = 0; i < lines.size(); ++i) {
    for (const std::string& field : fieldsOf(lines[i])) {
      SEMMAP_ASSIGN_OR_RETURN(
          double v, parseDouble(field, path + ":" + std::to_string(i + 1) + ": pose value"));
      values.push_back(v);
    }
  }
  if (values.size() != 16) {
    return invalidArgumentError(path + ": expected a 4x4 pose matrix (16 numbers), got " +
                                std::to_string(values.size()));
  }
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = values[4 * r + c];
  }
  auto T = poseFromMatrix(m);
  if (!T.isOk()) return T.status().withContext(path);
  return T;
}

Result<std::unique_ptr<FrameSource>> openFramesDataset(const std::string& dir,
                                                       const DatasetOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  const fs::path root(dir);
  if (!isDirectory(root)) return notFoundError("frame sequence " + dir + " is not a directory");
  // Beside the frames (7-Scenes), else at the scene root above the
  // seq-NN folder (3DMatch).
  std::string intrinsics_txt = (root / "camera-intrinsics.txt").string();
  if (!isFile(intrinsics_txt)) {
    fs::path parent = root.lexically_normal();
    if (!parent.has_filename()) parent = parent.parent_path();
    parent = parent.parent_path() / "camera-intrinsics.txt";
    if (!isFile(parent)) {
      return notFoundError(dir +
                           ": missing camera-intrinsics.txt (3x3 K) beside the frame-NNNNNN "
                           "files or in the folder above (" +
                           parent.string() + ")");
    }
    intrinsics_txt = parent.string();
  }

  auto source = std::make_unique<FramesSource>();
  source->dir_ = dir;
  source->range_ = options.depth_range;
  if (options.depth_units_per_m > 0.0) source->units_per_m_ = options.depth_units_per_m;

  std::vector<FrameFiles> all;
  std::error_code ec;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string file = it->path().filename().string();
    const auto number = frameNumber(file);
    if (!number) continue;
    FrameFiles f;
    f.name = file.substr(0, file.size() - std::string_view(".depth.png").size());
    f.number = *number;
    f.depth_path = it->path().string();
    all.push_back(std::move(f));
  }
  if (ec) return internalError("cannot list " + dir + ": " + ec.message());
  if (all.empty()) return invalidArgumentError(dir + ": no frame-NNNNNN.depth.png files");
  std::sort(all.begin(), all.end(),
            [](const FrameFiles& a, const FrameFiles& b) { return a.number < b.number; });
  for (std::size_t i = 1; i < all.size(); ++i) {
    if (all[i].number == all[i - 1].number) {
      return invalidArgumentError(dir + ": " + all[i - 1].name + " and " + all[i].name +
                                  " have the same number");
    }
  }

  std::string labels_dir = options.labels_dir;
  if (labels_dir.empty()) {
    fs::path beside = root.lexically_normal();
    if (!beside.has_filename()) beside = beside.parent_path();
    beside += "-labels";
    if (isDirectory(beside)) labels_dir = beside.string();
  } else if (!isDirectory(labels_dir)) {
    return notFoundError("labels folder " + labels_dir + " is not a directory");
  }
  if (!labels_dir.empty()) {
    const std::string classes_txt = (fs::path(labels_dir) / "classes.txt").string();
    if (!isFile(classes_txt))
      return notFoundError("labels folder " + labels_dir + " has no classes.txt");
    SEMMAP_ASSIGN_OR_RETURN(ClassTable table, ClassTable::readFile(classes_txt));
    source->classes_ = std::move(table);
  }

  source->has_poses_ = isFile(root / (all.front().name + ".pose.txt"));
  for (FrameFiles& f : all) {
    if (!options.frames.matches(f.number, f.name)) continue;
    for (const char* ext : {".color.png", ".color.jpg"}) {
      const fs::path color = root / (f.name + ext);
      if (isFile(color)) {
        f.color_path = color.string();
        break;
      }
    }
    f.pose_path = (root / (f.name + ".pose.txt")).string();
    if (!labels_dir.empty()) {
      const fs::path label = fs::path(labels_dir) / (f.name + ".label.png");
      if (isFile(label)) f.label_path = label.string();
    }
    source->frames_.push_back(std::move(f));
  }
  if (source->frames_.empty()) {
    return invalidArgumentError(dir + ": frame selection '" + options.frames.text() +
                                "' selects none of the " + std::to_string(all.size()) + " frames");
  }
  SEMMAP_ASSIGN_OR_RETURN(cv::Mat first, readDepthU16(source->frames_.front().depth_path,
                                                      source->units_per_m_, source->range_));
  SEMMAP_ASSIGN_OR_RETURN(source->camera_,
                          readIntrinsicsMatrixFile(intrinsics_txt, first.cols, first.rows));
  return std::unique_ptr<FrameSource>(std::move(source));
}

}  // namespace semmap
