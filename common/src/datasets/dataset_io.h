#pragma once
// Helpers shared by the dataset readers and the writer (private to
// common/src/datasets). Every function returns a Status naming the file.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/result.h"
#include "semmap/datasets/camera_file.h"
#include "semmap/datasets/frame_source.h"

namespace semmap::internal {

/// The whole file as text; kNotFound when it cannot be opened.
Result<std::string> readTextFile(const std::string& path);

/// Whitespace-separated fields of `line` after stripping a `#` comment.
std::vector<std::string> fieldsOf(std::string_view line);

/// Splits text into lines (handles \r\n).
std::vector<std::string> linesOf(const std::string& text);

bool isFile(const std::filesystem::path& path);
bool isDirectory(const std::filesystem::path& path);

/// Colour image as CV_8UC3 RGB (files hold BGR for OpenCV; grey is expanded).
Result<cv::Mat> readColorRgb(const std::string& path);
/// A uint16 depth PNG in metres with `units_per_m`; a non-16-bit file is an
/// error naming the file (8-bit depth would silently lose range).
Result<cv::Mat> readDepthU16(const std::string& path, double units_per_m, const DepthRange& range);
/// The camera a layout documents (for its nominal image size), scaled to the
/// size of the depth image at `depth_path` (read for its size): the
/// intrinsics of a folder without camera.txt.
Result<PinholeCamera> documentedCameraForDepth(const PinholeCamera& documented,
                                               const std::string& depth_path, double units_per_m,
                                               const DepthRange& range);
/// The intrinsics TUM RGB-D (Freiburg "ROS default") and the OSD README
/// both publish for their 640x480 Kinect images: f = 525, c = (319.5, 239.5).
Result<PinholeCamera> kinectDefaultCamera();
/// Raw single-channel 8- or 16-bit image (labels, instances).
Result<cv::Mat> readSingleChannel(const std::string& path, std::string_view what);
/// `raw` (CV_8UC1 or CV_16UC1) widened to CV_16UC1.
cv::Mat toU16(const cv::Mat& raw);

/// kInvalidArgument "<path>: <what> is WxH but <other> is WxH".
Status checkSameSize(const cv::Mat& image, const cv::Mat& reference, const std::string& path,
                     std::string_view what, std::string_view reference_what);

std::string sizeText(const cv::Mat& image);

/// readDepthU16, then kInvalidArgument unless the image has the camera's
/// size; `camera_says` names the source of that size in the message
/// ("camera.txt says", "the first frame's is").
Result<cv::Mat> readDepthForCamera(const std::string& path, double units_per_m,
                                   const DepthRange& range, const PinholeCamera& camera,
                                   const std::string& camera_says);
/// readColorRgb, checked against the frame's depth image size.
Result<cv::Mat> readColorForDepth(const std::string& path, const cv::Mat& depth_m,
                                  const std::string& depth_path);
/// readSingleChannel ("label", "instance"), checked against the depth size.
Result<cv::Mat> readSingleChannelForDepth(const std::string& path, std::string_view what,
                                          const cv::Mat& depth_m);
/// readSingleChannelForDepth(path, "label", ...) mapped to ClassIds through
/// `table` (labelsFromFile).
Result<cv::Mat> readLabelsForDepth(const std::string& path, const ClassTable& table,
                                   const cv::Mat& depth_m);
/// readSingleChannelForDepth(path, "instance", ...) widened to CV_16UC1.
Result<cv::Mat> readInstancesForDepth(const std::string& path, const cv::Mat& depth_m);
/// "DIR: frame index I out of range (N frames)".
std::string frameIndexMessage(const std::string& dir, std::size_t index, std::size_t count);
std::string sizeText(int width, int height);

/// Natural order: digit runs compare as numbers ("learn2" < "learn10").
bool naturalLess(const std::string& a, const std::string& b);

/// What the folder readers (frames, TUM, OSD) have in common: a folder of
/// frames listed once at open, one `Frame` record each (with a `name`), the
/// class table, the camera and the depth scale and range. The reader's open
/// function fills the members before it hands the source out; they are not
/// changed afterwards, so concurrent reads are safe.
template <typename Frame>
class FolderSource : public FrameSource {
 public:
  explicit FolderSource(double default_units_per_m) : units_per_m_(default_units_per_m) {}

  std::string path() const override { return dir_; }
  std::size_t size() const override { return frames_.size(); }
  std::string frameName(std::size_t index) const override {
    return index < frames_.size() ? frames_[index].name : std::string();
  }
  const std::optional<ClassTable>& classTable() const override { return classes_; }
  std::size_t droppedFrames() const override { return dropped_; }
  std::string droppedReason() const override { return dropped_reason_; }

  /// camera_ from camera.txt in `root` when there is one, else from
  /// `documented` (the layout's published intrinsics, `documented_name`)
  /// scaled to the first frame's depth image; camera_source_ says which.
  /// Needs frames_, units_per_m_ and range_.
  Status readCamera(const std::filesystem::path& root, const PinholeCamera& documented,
                    const std::string& documented_name) {
    const std::string camera_txt = (root / "camera.txt").string();
    if (isFile(camera_txt)) {
      SEMMAP_ASSIGN_OR_RETURN(camera_, readCameraFile(camera_txt));
      camera_source_ = camera_txt;
      return okStatus();
    }
    SEMMAP_ASSIGN_OR_RETURN(
        camera_,
        documentedCameraForDepth(documented, frames_.front().depth_path, units_per_m_, range_));
    camera_source_ = documented_name + " (no camera.txt)";
    return okStatus();
  }

  std::string dir_;
  std::vector<Frame> frames_;
  std::optional<ClassTable> classes_;
  PinholeCamera camera_;
  /// Where camera_ came from, for size mismatch messages ("camera.txt").
  std::string camera_source_;
  double units_per_m_;
  DepthRange range_;
  /// Frames left out while listing, and why (FrameSource::droppedFrames).
  std::size_t dropped_ = 0;
  std::string dropped_reason_;

 protected:
  /// kOutOfRange "DIR: frame index I out of range (N frames)" past the end.
  Status checkIndex(std::size_t index) const {
    if (index < frames_.size()) return okStatus();
    return outOfRangeError(frameIndexMessage(dir_, index, frames_.size()));
  }
};

}  // namespace semmap::internal
