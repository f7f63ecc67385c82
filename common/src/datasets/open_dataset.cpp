#include <filesystem>
#include <system_error>

#include "dataset_io.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/datasets/frames_reader.h"
#include "semmap/datasets/osd_reader.h"
#include "semmap/datasets/tum_reader.h"

namespace semmap {
namespace fs = std::filesystem;

Result<std::optional<Eigen::Isometry3d>> FrameSource::readPose(std::size_t index) const {
  SEMMAP_ASSIGN_OR_RETURN(RgbdFrame frame, read(index));
  return frame.T_W_C;
}

Result<std::unique_ptr<FrameSource>> openDataset(const std::string& path,
                                                 const DatasetOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  const fs::path root(path);
  std::error_code ec;
  if (!fs::exists(root, ec)) return notFoundError("dataset " + path + " does not exist");
  if (!fs::is_directory(root, ec))
    return invalidArgumentError("dataset " + path + " is not a folder");
  if (internal::isFile(root / "rgb.txt") || internal::isFile(root / "depth.txt")) {
    return openTumDataset(path, options);
  }
  // A 3DMatch scene root: intrinsics here, frames in seq-NN/ folders.
  if (const std::vector<std::string> sequences = sceneSequenceFolders(path); !sequences.empty()) {
    if (sequences.size() == 1) return openFramesDataset(sequences.front(), options);
    std::string names;
    for (const auto& s : sequences)
      names += (names.empty() ? "" : ", ") + fs::path(s).filename().string();
    return invalidArgumentError("dataset " + path + " is a scene with " +
                                std::to_string(sequences.size()) + " sequences (" + names +
                                "): pass one folder, e.g. " + sequences.front() +
                                " (train, eval, label and stream take several --data)");
  }
  if (internal::isFile(root / "camera-intrinsics.txt")) return openFramesDataset(path, options);
  // Scan once for the two file-name shapes; stop at the first hit so huge
  // folders cost little.
  bool has_frame_depth = false, has_single_depth = false;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.starts_with("frame-") && name.ends_with(".depth.png")) {
      has_frame_depth = true;
      break;
    }
    if (name.ends_with("-depth.png")) {
      has_single_depth = true;
      break;
    }
  }
  if (ec) return internalError("cannot list " + path + ": " + ec.message());
  if (has_frame_depth) return openFramesDataset(path, options);
  if (has_single_depth) return openOsdDataset(path, options);
  return invalidArgumentError(
      "dataset " + path +
      ": no known layout (expected rgb.txt + depth.txt for TUM, camera-intrinsics.txt + "
      "frame-NNNNNN.depth.png, or NAME-depth.png + NAME-color.png)");
}

}  // namespace semmap
