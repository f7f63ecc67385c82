#include "semmap/datasets/tum_writer.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include <opencv2/imgproc.hpp>

#include "semmap/camera/pose.h"
#include "semmap/datasets/camera_file.h"

namespace semmap {
namespace {
namespace fs = std::filesystem;

// Everything open() may have to clear when overwriting; nothing else in the
// folder is touched, so a wrong path cannot wipe unrelated files.
const char* const kTumEntries[] = {"rgb",          "depth",      "label",           "instance",
                                   "rgb.txt",      "depth.txt",  "groundtruth.txt", "label.txt",
                                   "instance.txt", "camera.txt", "classes.txt"};

std::string stampText(double t) {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.6f", t);
  return buffer;
}

Status openIndex(std::ofstream& out, const fs::path& path, const char* what, const char* columns) {
  out.open(path, std::ios::binary | std::ios::trunc);
  if (!out) return internalError("cannot create " + path.string());
  out << "# " << what << "\n# written by semmap\n# timestamp " << columns << "\n";
  return okStatus();
}
}  // namespace

Result<std::unique_ptr<TumWriter>> TumWriter::open(const std::string& dir,
                                                   std::optional<ClassTable> classes,
                                                   bool overwrite) {
  const fs::path root(dir);
  std::error_code ec;
  if (fs::exists(root, ec)) {
    if (!fs::is_directory(root, ec))
      return invalidArgumentError("output " + dir + " exists and is not a folder");
    if (!fs::is_empty(root, ec)) {
      if (!overwrite)
        return invalidArgumentError("output folder " + dir +
                                    " is not empty (pass --overwrite to write into it)");
      for (const char* entry : kTumEntries) {
        fs::remove_all(root / entry, ec);
        if (ec)
          return internalError("cannot remove " + (root / entry).string() + ": " + ec.message());
      }
    }
  }
  for (const char* sub : {"rgb", "depth"}) {
    fs::create_directories(root / sub, ec);
    if (ec) return internalError("cannot create " + (root / sub).string() + ": " + ec.message());
  }
  std::unique_ptr<TumWriter> writer(new TumWriter());
  writer->dir_ = dir;
  writer->classes_ = std::move(classes);
  SEMMAP_RETURN_IF_ERROR(openIndex(writer->rgb_txt_, root / "rgb.txt", "color images", "filename"));
  SEMMAP_RETURN_IF_ERROR(
      openIndex(writer->depth_txt_, root / "depth.txt", "depth maps", "filename"));
  if (writer->classes_)
    SEMMAP_RETURN_IF_ERROR(writer->classes_->writeFile((root / "classes.txt").string()));
  return writer;
}

TumWriter::~TumWriter() {
  (void)close();
}

Status TumWriter::write(const RgbdFrame& frame) {
  if (closed_) return failedPreconditionError("TUM writer for " + dir_ + " is closed");
  SEMMAP_RETURN_IF_ERROR(frame.validate());
  const std::string who =
      dir_ + ": frame " + (frame.name.empty() ? std::to_string(frames_) : frame.name);
  if (frame.color.empty())
    return invalidArgumentError(who + " has no colour image; the TUM layout needs one");
  if (!std::isfinite(frame.timestamp_s) || frame.timestamp_s < 0.0) {
    return invalidArgumentError(who + ": timestamp " + std::to_string(frame.timestamp_s) +
                                " must be finite and non-negative");
  }
  // Files are named by the printed stamp, so stamps must differ in print.
  const std::string stamp = stampText(frame.timestamp_s);
  if (frames_ > 0 && !(frame.timestamp_s > last_timestamp_s_ && stamp != last_stamp_)) {
    return invalidArgumentError(who + ": timestamp " + stamp +
                                " must be later than the previous frame's " + last_stamp_ +
                                " by at least 1 microsecond");
  }
  if (camera_ && !(*camera_ == frame.camera)) {
    return invalidArgumentError(
        who + ": intrinsics differ from the first frame's; a TUM sequence has one camera");
  }
  if (frame.hasLabels() && !classes_) {
    return failedPreconditionError(who +
                                   " has labels but the writer was opened without a class table");
  }
  const fs::path root(dir_);
  if (!camera_) {
    SEMMAP_RETURN_IF_ERROR(writeCameraFile((root / "camera.txt").string(), frame.camera));
    camera_ = frame.camera;
  }

  cv::Mat bgr;
  try {
    cv::cvtColor(frame.color, bgr, cv::COLOR_RGB2BGR);
  } catch (const cv::Exception& e) {
    return internalError(who + ": colour conversion failed: " + e.what());
  }
  const std::string rgb_file = "rgb/" + stamp + ".png";
  const std::string depth_file = "depth/" + stamp + ".png";
  SEMMAP_RETURN_IF_ERROR(writeImage((root / rgb_file).string(), bgr));
  SEMMAP_RETURN_IF_ERROR(
      writeImage((root / depth_file).string(), depthToU16(frame.depth_m, kTumDepthUnitsPerM)));
  rgb_txt_ << stamp << ' ' << rgb_file << '\n';
  depth_txt_ << stamp << ' ' << depth_file << '\n';

  if (frame.hasLabels()) {
    if (!label_txt_.is_open()) {
      std::error_code ec;
      fs::create_directories(root / "label", ec);
      if (ec)
        return internalError("cannot create " + (root / "label").string() + ": " + ec.message());
      SEMMAP_RETURN_IF_ERROR(openIndex(label_txt_, root / "label.txt", "label images", "filename"));
    }
    const std::string file = "label/" + stamp + ".png";
    for (int r = 0; r < frame.labels.rows; ++r) {
      const auto* row = frame.labels.ptr<std::uint16_t>(r);
      for (int c = 0; c < frame.labels.cols; ++c) {
        if (row[c] != kIgnoreLabel && row[c] >= classes_->size()) {
          return invalidArgumentError(who + ": label " + std::to_string(row[c]) + " at (" +
                                      std::to_string(c) + ", " + std::to_string(r) +
                                      ") is not in the class table (" +
                                      std::to_string(classes_->size()) + " classes)");
        }
      }
    }
    SEMMAP_RETURN_IF_ERROR(
        writeImage((root / file).string(), labelsToFile(frame.labels, *classes_)));
    label_txt_ << stamp << ' ' << file << '\n';
  }
  if (!frame.instances.empty()) {
    if (!instance_txt_.is_open()) {
      std::error_code ec;
      fs::create_directories(root / "instance", ec);
      if (ec)
        return internalError("cannot create " + (root / "instance").string() + ": " + ec.message());
      SEMMAP_RETURN_IF_ERROR(
          openIndex(instance_txt_, root / "instance.txt", "instance images", "filename"));
    }
    const std::string file = "instance/" + stamp + ".png";
    SEMMAP_RETURN_IF_ERROR(writeImage((root / file).string(), frame.instances));
    instance_txt_ << stamp << ' ' << file << '\n';
  }
  if (frame.T_W_C) {
    if (!gt_txt_.is_open()) {
      SEMMAP_RETURN_IF_ERROR(openIndex(gt_txt_, root / "groundtruth.txt", "ground truth trajectory",
                                       "tx ty tz qx qy qz qw"));
    }
    const Eigen::Vector3d t = frame.T_W_C->translation();
    const Eigen::Vector4d q = quaternionXyzw(*frame.T_W_C);
    char line[256];
    std::snprintf(line, sizeof line, "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", stamp.c_str(),
                  t.x(), t.y(), t.z(), q[0], q[1], q[2], q[3]);
    gt_txt_ << line;
  }
  for (std::ofstream* out : {&rgb_txt_, &depth_txt_, &gt_txt_, &label_txt_, &instance_txt_}) {
    if (out->is_open() && !*out) return internalError(dir_ + ": writing an index file failed");
  }
  last_timestamp_s_ = frame.timestamp_s;
  last_stamp_ = stamp;
  ++frames_;
  return okStatus();
}

Status TumWriter::close() {
  if (closed_) return okStatus();
  closed_ = true;
  Status status;
  for (std::ofstream* out : {&rgb_txt_, &depth_txt_, &gt_txt_, &label_txt_, &instance_txt_}) {
    if (!out->is_open()) continue;
    out->close();
    if (!*out && status.isOk()) status = internalError(dir_ + ": closing an index file failed");
  }
  return status;
}

}  // namespace semmap
