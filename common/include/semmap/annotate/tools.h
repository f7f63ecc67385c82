#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "semmap/annotate/normals.h"
#include "semmap/camera/rgbd_frame.h"
#include "semmap/core/class_table.h"
#include "semmap/core/result.h"

namespace semmap::annotate {

/// The tools of SPEC §7 (thesis 4.1.1).
enum class Tool {
  /// Everything outside the box becomes background and is locked: no later
  /// tool changes it.
  kRectangle,
  /// Pixels on the seed's plane (distance to the plane through the seed
  /// point with the seed's block-smoothed normal ≤ plane_distance_m) whose
  /// normal is within plane_angle_deg of the seed's become background (the
  /// thesis), or foreground with target foreground, so that a planar class
  /// (a floor, a table top) is one operation plus assign_class. Whole
  /// image, not only the connected part: a floor seen between chair legs
  /// is one plane. Like the grows it leaves background and classed pixels.
  kExtractPlane,
  /// 8-connected region from the seed over pixels whose RGB lies within
  /// [seed − low, seed + high] per channel (eq. 4.9).
  kColorGrow,
  /// 8-connected region from the seed over pixels whose depth lies within
  /// [seed − low_m, seed + high_m] (eq. 4.10), optionally also within
  /// depth_step_m of the neighbour it was reached from.
  kDepthGrow,
  /// Every foreground pixel gets the class (and one new instance id).
  kAssignClass,
  /// The seed pixel (a disc of radius_px around it) becomes foreground or
  /// background, overriding anything but a rectangle's lock.
  kPixel,
};
enum class Target { kForeground, kBackground };

std::string_view toString(Tool tool);  ///< "rectangle", "extract_plane", ...
std::optional<Tool> parseTool(std::string_view text);
std::string_view toString(Target target);  ///< "foreground" / "background"
std::optional<Target> parseTarget(std::string_view text);

/// Whether the tool starts from a seed pixel (all but rectangle and
/// assign_class).
bool hasSeed(Tool tool);

/// One user action. Pixel coordinates are in the depth image's grid
/// (labels live there; on unregistered data the colour is sampled through
/// ToolImage's offset). Defaults are the thesis's where it gives one.
struct Operation {
  static constexpr float kDefaultColorThreshold = 20.0f;
  static constexpr float kDefaultDepthThresholdM = 0.05f;

  /// Index of the image in the sequence (the FrameSource's order).
  std::size_t image = 0;
  Tool tool = Tool::kPixel;
  /// Grows and pixel; extract_plane too, where it defaults to background.
  Target target = Target::kForeground;
  /// Seed pixel (u, v); for a rectangle its first corner (inclusive).
  Eigen::Vector2i seed_px{0, 0};
  /// Rectangle only: the opposite corner (inclusive); either order.
  Eigen::Vector2i corner_px{0, 0};
  std::array<float, 3> color_low{kDefaultColorThreshold, kDefaultColorThreshold,
                                 kDefaultColorThreshold};  ///< R, G, B
  std::array<float, 3> color_high{kDefaultColorThreshold, kDefaultColorThreshold,
                                  kDefaultColorThreshold};
  float depth_low_m = kDefaultDepthThresholdM;
  float depth_high_m = kDefaultDepthThresholdM;
  /// Depth grow: largest depth change between 8-neighbours in the region;
  /// 0 = no limit (the thesis: thresholds around the seed only).
  float depth_step_m = 0.0f;
  float plane_distance_m = 0.02f;
  float plane_angle_deg = 15.0f;
  int normal_block_px = NormalOptions::kDefaultBlockPx;
  int radius_px = 0;     ///< pixel tool
  ClassId class_id = 0;  ///< assign_class; 1..C-1 (0 = background is allowed too)

  /// Checks the parameters alone (finite, in range); image bounds and
  /// classes are checked against a sequence by checkOperation().
  Status validate() const;
};

/// "operation 3 (depth_grow)": the prefix of every message about an op.
std::string describeOperation(std::size_t op_index, const Operation& op);

/// Checks `op` against an image size and a class table: the seed (and the
/// rectangle's corners) inside the image, the class in the table. Messages
/// name the operation and the field.
Status checkOperation(std::size_t op_index, const Operation& op, int width_px, int height_px,
                      const ClassTable& classes);

/// Pixel values of LabelState::labels besides class ids.
inline constexpr std::uint16_t kUnset = kIgnoreLabel;
inline constexpr std::uint16_t kForegroundMark = 0xFFFE;

/// One image's annotation in progress. Value type (cv::Mat buffers: clone()
/// to copy).
struct LabelState {
  cv::Mat labels;     ///< CV_16UC1: kUnset, kForegroundMark or a ClassId (0 = background)
  cv::Mat locked;     ///< CV_8UC1, 255 outside a rectangle
  cv::Mat instances;  ///< CV_16UC1, 0 = none; one id per assign_class on this image
  std::uint16_t next_instance = 1;

  static LabelState create(int width_px, int height_px);
  LabelState clone() const;
  /// The label image to write: classes as they are, foreground that never
  /// got a class → kIgnoreLabel, and pixels no tool touched → background
  /// when `unset_is_background` (the thesis: whatever is not an object is
  /// background), else kIgnoreLabel.
  cv::Mat finalLabels(bool unset_is_background) const;
};

/// The images a tool reads, with lazily computed normals. One per frame and
/// thread (not thread safe); holds references to the frame's images.
class ToolImage {
 public:
  /// `color_offset_px`: colour of depth pixel (u, v) is read at
  /// (u + dx, v + dy) in the colour image (0, 0 for registered data; the
  /// 7-Scenes kitchen's colour sits 10–20 px up and left, i.e. negative).
  ToolImage(const RgbdFrame& frame, Eigen::Vector2i color_offset_px = {0, 0});

  int width() const { return depth_.cols; }
  int height() const { return depth_.rows; }
  const cv::Mat& depth() const { return depth_; }
  const PinholeCamera& camera() const { return camera_; }
  /// False when the offset colour pixel falls outside the colour image.
  bool colorAt(int u, int v, cv::Vec3b& rgb) const;
  /// blockSmoothedNormals() for this block size, computed once.
  Result<const cv::Mat*> normals(int block_px);
  Result<const cv::Mat*> points();

 private:
  const cv::Mat& depth_;
  const cv::Mat& color_;
  PinholeCamera camera_;
  Eigen::Vector2i offset_;
  cv::Mat points_;
  int normals_block_ = 0;
  cv::Mat normals_;
};

/// What one application did on one image.
struct ToolResult {
  std::size_t changed_pixels = 0;
  /// The seed was not usable on this image (no depth for a depth or plane
  /// tool, already background / a class / locked for a grow).
  bool seed_unusable = false;
};

/// A plane in the image's camera frame: a point on it and its unit normal.
struct PlaneC {
  Eigen::Vector3f point_C = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal_C = Eigen::Vector3f::UnitZ();
};

/// The plane extract_plane removes on the image it was made on: started
/// from the seed's point and block-smoothed normal (the thesis) and refined
/// by least squares over the pixels that pass the test (a smoothed normal a
/// few degrees off tilts the plane by centimetres a metre away); nullopt
/// without depth or normal at the seed. A plane carried from another image
/// is refined the same way on each image.
Result<std::optional<PlaneC>> seedPlane(const Operation& op, ToolImage& image);

/// Applies `op` on one image at `seed_px` (for a rectangle: the box
/// `rect_px`, already clipped to the image). On the image the op was made
/// on these are the op's own; elsewhere the projected ones. Grows visit
/// only pixels that are neither locked, background nor classed (so a plane
/// extracted first fences an object in). extract_plane removes `plane`
/// when given (the source image's plane carried into this camera), else
/// the plane at `seed_px` (seedPlane()). kInvalidArgument when the seed or
/// box lies outside the image.
Result<ToolResult> applyTool(const Operation& op, const Eigen::Vector2i& seed_px,
                             const cv::Rect& rect_px, ToolImage& image, LabelState& state,
                             const std::optional<PlaneC>& plane = std::nullopt);

}  // namespace semmap::annotate
