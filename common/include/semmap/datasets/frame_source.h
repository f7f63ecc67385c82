#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"

namespace semmap {

/// Which frames of a dataset to use: a comma-separated list of index ranges
/// `a:b` (inclusive, either end may be omitted), single indices, or name
/// patterns with `*` and `?` (`learn*`). Empty = all frames.
class FrameSelection {
 public:
  static Result<FrameSelection> parse(const std::string& text);
  bool selectsAll() const { return items_.empty(); }
  /// Whether the frame at `index` with `name` is selected.
  bool matches(std::size_t index, const std::string& name) const;
  const std::string& text() const { return text_; }

 private:
  struct Item {
    bool is_pattern = false;
    std::size_t first = 0;
    std::size_t last = 0;
    std::string pattern;
  };
  std::vector<Item> items_;
  std::string text_;
};

/// Glob match with `*` and `?`.
bool globMatch(const std::string& pattern, const std::string& text);

/// Options shared by every reader. Readers ignore what does not apply.
struct DatasetOptions {
  FrameSelection frames;   ///< default: all
  DepthRange depth_range;  ///< invalid outside
  /// Overrides the layout's depth units per metre (TUM 5000, others 1000);
  /// 0 = the layout's default.
  double depth_units_per_m = 0.0;
  /// For the frame-NNNNNN layout: a folder with frame-NNNNNN.label.png and
  /// classes.txt (e.g. 7scenes-redkitchen-labels). Empty = look for
  /// `<dir>-labels` beside the dataset, then none. For the TUM layout: a
  /// folder with label.txt, classes.txt and optionally instance.txt (paths
  /// relative to it) used instead of the sequence's own (e.g. the output of
  /// `semmap annotate`).
  std::string labels_dir;
  /// For OSD-style single frames: "shape" ({table, box, cylinder}; drops
  /// frames with occluded objects) or "object" ({table, object}). Empty =
  /// "shape".
  std::string scheme;
  /// TUM association: max |Δt| between colour, depth and pose stamps.
  double max_time_difference_s = 0.02;
  Status validate() const;
};

/// A random-access sequence of RGB-D frames. Implementations are immutable
/// after open and read() is thread safe, so training and labelling can read
/// frames from several threads.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// The layout's name ("tum", "frames", "osd").
  virtual std::string format() const = 0;
  /// The folder the frames came from.
  virtual std::string path() const = 0;
  virtual std::size_t size() const = 0;
  virtual std::string frameName(std::size_t index) const = 0;
  /// Loads frame `index` (< size()). Errors name the file and the problem.
  virtual Result<RgbdFrame> read(std::size_t index) const = 0;
  /// The class table when the dataset is labelled.
  virtual const std::optional<ClassTable>& classTable() const = 0;
  virtual bool hasPoses() const = 0;

  /// Only the pose of frame `index`, without decoding images where the
  /// layout allows it (trajectory statistics over long sequences). The
  /// default reads the whole frame. nullopt when the frame has no pose.
  virtual Result<std::optional<Eigen::Isometry3d>> readPose(std::size_t index) const;
  /// Frames the layout lists but the reader leaves out, before the frame
  /// selection applies (TUM stamps that do not associate, OSD frames outside
  /// the scheme), and why, for `semmap inspect` and logs.
  virtual std::size_t droppedFrames() const { return 0; }
  virtual std::string droppedReason() const { return {}; }
};

/// Opens `path`, detecting the layout: TUM (rgb.txt + depth.txt),
/// frame-NNNNNN (camera-intrinsics.txt + frame-*.depth.png) or OSD-style
/// (NAME-depth.png + NAME-color.png). kNotFound / kInvalidArgument with the
/// path and what was missing.
Result<std::unique_ptr<FrameSource>> openDataset(const std::string& path,
                                                 const DatasetOptions& options = {});

}  // namespace semmap
