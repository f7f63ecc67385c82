#pragma once

#include <array>
#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "semmap/annotate/projection.h"
#include "semmap/annotate/tools.h"
#include "semmap/core/class_table.h"
#include "semmap/datasets/frame_source.h"

namespace semmap {
class SemanticMap;
class MapIndex;
}  // namespace semmap

namespace semmap::annotate {

/// How an operation made on one image reaches the others.
enum class Propagation {
  /// The thesis (4.1.2): the seed is projected through the poses (eq. 4.11)
  /// and the tool runs again on every image; a rectangle becomes the
  /// bounding box of its projected pixels. One departure: extract_plane
  /// carries the source image's plane (seed point and normal, moved through
  /// the poses) rather than re-estimating it at the projected seed, so a
  /// support plane is removed on every image that sees any of it, also
  /// where an object hides the seed point.
  kSeeds,
  /// Through a map: the operations run on the images they were made on
  /// (seed-propagated among those), the resulting label images are fused
  /// into a voxel map, and every other view gets the labels of the voxels
  /// its own depth lands in (map_view.h backProject). Pixels whose voxel
  /// no annotated image saw stay unlabelled; instances are not carried.
  kMap,
  /// kSeeds, then kMap's labels where the seeds left a pixel unlabelled.
  kSeedsThenMap,
};
std::string_view toString(Propagation p);  ///< "seeds" / "map" / "seeds+map"
std::optional<Propagation> parsePropagation(std::string_view text);

struct AnnotatorOptions {
  static constexpr double kDefaultMapVoxelSizeM = 0.02;

  Propagation propagation = Propagation::kSeeds;
  SurfaceTolerance surface;
  /// Where the colour of depth pixel (u, v) is read: (u + dx, v + dy)
  /// (ToolImage). 0 for registered data.
  Eigen::Vector2i color_offset_px{0, 0};
  /// Rectangles: every box_stride_px-th pixel of the box is projected; the
  /// box is skipped on an image where fewer than box_min_fraction of them
  /// land inside it.
  int box_stride_px = 4;
  double box_min_fraction = 0.02;
  /// Pixels no operation touched are background (the thesis) or, when
  /// false, unlabelled. Under kMap, pixels whose voxel no annotated image
  /// saw are unlabelled either way: nothing is known about them.
  bool unset_is_background = true;
  /// Grows: besides the seed, up to this many points of the region the op
  /// grew on its own image are tried, nearest first, on an image where the
  /// seed is hidden, outside or lands on a pixel the tool cannot start from
  /// (0 = the seed only, the thesis).
  int max_seed_candidates = 32;
  /// kMap / kSeedsThenMap: voxel edge of the label map.
  double map_voxel_size_m = kDefaultMapVoxelSizeM;

  Status validate() const;
};

/// Per operation, how many images it was applied on and why it was not on
/// the others (indexed by SeedSkip).
using OutcomeCounts = std::array<std::size_t, kNumSeedSkips>;

struct FrameAnnotation {
  cv::Mat labels;     ///< CV_16UC1 ClassId, kIgnoreLabel = unlabelled
  cv::Mat instances;  ///< CV_16UC1, 0 = none
  /// The working state (foreground not yet classed, locks), for displays.
  LabelState state;
  std::vector<SeedSkip> outcomes;  ///< one per operation
};

/// Re-applies a list of operations on every image of a posed sequence
/// (SPEC §7). Owns the frames the operations were made on (read once, kept
/// while their operations exist) and, for map propagation, the label map.
/// setOperations() is not thread safe; annotate() is const and thread safe
/// between setOperations() calls.
class Annotator {
 public:
  /// kFailedPrecondition when `source` has no poses (propagation needs
  /// them); kInvalidArgument for bad options or an empty class table.
  /// `source` must outlive the annotator.
  static Result<std::unique_ptr<Annotator>> create(const FrameSource& source, ClassTable classes,
                                                   AnnotatorOptions options = {});
  ~Annotator();
  Annotator(const Annotator&) = delete;
  Annotator& operator=(const Annotator&) = delete;

  /// Checks every operation (image index, seeds inside the image, class
  /// in the table; messages name the operation and the field), reads the
  /// frames they were made on, and for map propagation builds the map. On
  /// error the previous operations stay in force.
  Status setOperations(std::vector<Operation> operations);
  const std::vector<Operation>& operations() const { return ops_; }

  /// Annotates image `index` of the source (read here).
  Result<FrameAnnotation> annotate(std::size_t index) const;
  /// The same for a frame already read (it must be image `index`).
  Result<FrameAnnotation> annotate(const RgbdFrame& frame, std::size_t index) const;

  const FrameSource& source() const { return source_; }
  const ClassTable& classes() const { return classes_; }
  const AnnotatorOptions& options() const { return options_; }
  /// A frame the operations were made on (read by setOperations), or null.
  const RgbdFrame* sourceFrame(std::size_t index) const;

 private:
  struct Prepared {
    Operation op;
    std::optional<Eigen::Vector3d> seed_W;
    std::vector<Eigen::Vector3d> box_W;
    /// extract_plane: the source image's plane in the world (point, normal).
    std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> plane_W;
    /// Grows: points of the region the op grew on its own image, nearest to
    /// the seed first, tried in turn where the seed itself does not land.
    std::vector<Eigen::Vector3d> candidates_W;
  };
  Annotator(const FrameSource& source, ClassTable classes, AnnotatorOptions options);
  Result<FrameAnnotation> annotateBySeeds(const RgbdFrame& frame, std::size_t index,
                                          const std::vector<Prepared>& ops,
                                          bool unset_is_background) const;
  Status buildMap(const std::vector<Prepared>& ops);
  Result<SeedSkip> applyStep(const Prepared& p, std::size_t k, const RgbdFrame& frame,
                             std::size_t index, ToolImage& image, LabelState& state) const;
  Status findCandidates(std::vector<Prepared>& ops,
                        const std::map<std::size_t, RgbdFrame>& frames) const;

  const FrameSource& source_;
  ClassTable classes_;
  AnnotatorOptions options_;
  std::vector<Operation> ops_;
  std::vector<Prepared> prepared_;
  std::map<std::size_t, RgbdFrame> frames_;
  std::unique_ptr<SemanticMap> map_;
  std::unique_ptr<MapIndex> index_;
};

}  // namespace semmap::annotate
