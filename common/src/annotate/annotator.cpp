#include "semmap/annotate/annotator.h"

#include <algorithm>
#include <string>

#include "semmap/map/map_index.h"
#include "semmap/map/map_view.h"
#include "semmap/map/semantic_map.h"

namespace semmap::annotate {

std::string_view toString(Propagation p) {
  switch (p) {
    case Propagation::kSeeds:
      return "seeds";
    case Propagation::kMap:
      return "map";
    case Propagation::kSeedsThenMap:
      return "seeds+map";
  }
  return "unknown";
}

std::optional<Propagation> parsePropagation(std::string_view text) {
  if (text == "seeds") return Propagation::kSeeds;
  if (text == "map") return Propagation::kMap;
  if (text == "seeds+map") return Propagation::kSeedsThenMap;
  return std::nullopt;
}

Status AnnotatorOptions::validate() const {
  SEMMAP_RETURN_IF_ERROR(surface.validate());
  if (std::abs(color_offset_px.x()) > 200 || std::abs(color_offset_px.y()) > 200)
    return invalidArgumentError("color_offset_px: each component must be within ±200 px");
  if (box_stride_px < 1 || box_stride_px > 64)
    return invalidArgumentError("box_stride_px must be in 1..64, got " +
                                std::to_string(box_stride_px));
  if (!(box_min_fraction >= 0.0) || !(box_min_fraction <= 1.0))
    return invalidArgumentError("box_min_fraction must be in [0, 1]");
  if (!(map_voxel_size_m >= MapOptions::kMinVoxelSizeM) ||
      !(map_voxel_size_m <= MapOptions::kMaxVoxelSizeM)) {
    return invalidArgumentError("map_voxel_size_m must be in [" +
                                std::to_string(MapOptions::kMinVoxelSizeM) + ", " +
                                std::to_string(MapOptions::kMaxVoxelSizeM) + "] m");
  }
  return okStatus();
}

Annotator::Annotator(const FrameSource& source, ClassTable classes, AnnotatorOptions options)
    : source_(source), classes_(std::move(classes)), options_(std::move(options)) {}
Annotator::~Annotator() = default;

Result<std::unique_ptr<Annotator>> Annotator::create(const FrameSource& source, ClassTable classes,
                                                     AnnotatorOptions options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (classes.empty()) return invalidArgumentError("annotation needs a class table");
  if (!source.hasPoses()) {
    return failedPreconditionError(
        source.path() +
        " has no camera poses: annotation re-applies each operation through the poses (SPEC §7, "
        "eq. 4.11)");
  }
  if (source.size() == 0) return invalidArgumentError(source.path() + ": no frames");
  return std::unique_ptr<Annotator>(new Annotator(source, std::move(classes), std::move(options)));
}

const RgbdFrame* Annotator::sourceFrame(std::size_t index) const {
  const auto it = frames_.find(index);
  return it == frames_.end() ? nullptr : &it->second;
}

Status Annotator::setOperations(std::vector<Operation> operations) {
  std::map<std::size_t, RgbdFrame> frames;
  std::vector<Prepared> prepared;
  for (std::size_t k = 0; k < operations.size(); ++k) {
    const Operation& op = operations[k];
    const std::string what = describeOperation(k, op);
    if (op.image >= source_.size()) {
      return invalidArgumentError(what + ": image " + std::to_string(op.image) +
                                  " is not in the sequence (" + std::to_string(source_.size()) +
                                  " frames)");
    }
    if (!frames.count(op.image)) {
      if (const auto it = frames_.find(op.image); it != frames_.end()) {
        frames.emplace(op.image, it->second);
      } else {
        auto frame = source_.read(op.image);
        if (!frame.isOk()) return frame.status().withContext(what + ": image");
        if (!frame->T_W_C) {
          return failedPreconditionError(what + ": image " + std::to_string(op.image) + " (" +
                                         frame->name + ") has no pose");
        }
        frames.emplace(op.image, std::move(*frame));
      }
    }
    const RgbdFrame& f = frames.at(op.image);
    SEMMAP_RETURN_IF_ERROR(checkOperation(k, op, f.width(), f.height(), classes_));
    Prepared p;
    p.op = op;
    if (op.tool == Tool::kRectangle) {
      const cv::Rect box(cv::Point(std::min(op.seed_px.x(), op.corner_px.x()),
                                   std::min(op.seed_px.y(), op.corner_px.y())),
                         cv::Point(std::max(op.seed_px.x(), op.corner_px.x()) + 1,
                                   std::max(op.seed_px.y(), op.corner_px.y()) + 1));
      p.box_W = boxPointsW(box, f.depth_m, f.camera, *f.T_W_C, options_.box_stride_px);
    } else if (hasSeed(op.tool)) {
      p.seed_W = seedPointW(op.seed_px, f.depth_m, f.camera, *f.T_W_C);
    }
    if (op.tool == Tool::kExtractPlane) {
      ToolImage image(f, options_.color_offset_px);
      SEMMAP_ASSIGN_OR_RETURN(const std::optional<PlaneC> plane, seedPlane(op, image));
      if (plane) {
        p.plane_W.emplace(*f.T_W_C * plane->point_C.cast<double>(),
                          f.T_W_C->linear() * plane->normal_C.cast<double>());
      }
    }
    prepared.push_back(std::move(p));
  }
  SEMMAP_RETURN_IF_ERROR(findCandidates(prepared, frames));
  std::vector<Operation> old_ops = std::move(ops_);
  std::vector<Prepared> old_prepared = std::move(prepared_);
  std::map<std::size_t, RgbdFrame> old_frames = std::move(frames_);
  ops_ = std::move(operations);
  prepared_ = std::move(prepared);
  frames_ = std::move(frames);
  if (options_.propagation != Propagation::kSeeds) {
    if (const Status s = buildMap(prepared_); !s.isOk()) {
      ops_ = std::move(old_ops);
      prepared_ = std::move(old_prepared);
      frames_ = std::move(old_frames);
      return s;
    }
  }
  return okStatus();
}

namespace {
cv::Rect boxOf(const Operation& op) {
  return cv::Rect(cv::Point(std::min(op.seed_px.x(), op.corner_px.x()),
                            std::min(op.seed_px.y(), op.corner_px.y())),
                  cv::Point(std::max(op.seed_px.x(), op.corner_px.x()) + 1,
                            std::max(op.seed_px.y(), op.corner_px.y()) + 1));
}
}  // namespace

Result<SeedSkip> Annotator::applyStep(const Prepared& p, std::size_t k, const RgbdFrame& frame,
                                      std::size_t index, ToolImage& image,
                                      LabelState& state) const {
  const Operation& op = p.op;
  auto apply = [&](const Eigen::Vector2i& seed, const cv::Rect& box,
                   const std::optional<PlaneC>& plane) -> Result<SeedSkip> {
    auto r = applyTool(op, seed, box, image, state, plane);
    if (!r.isOk()) return r.status().withContext(describeOperation(k, op) + " on " + frame.name);
    return r->seed_unusable ? SeedSkip::kSeedUnusable : SeedSkip::kNone;
  };
  if (op.image == index || (!hasSeed(op.tool) && op.tool != Tool::kRectangle))
    return apply(op.seed_px, boxOf(op), std::nullopt);
  if (op.tool == Tool::kRectangle) {
    const std::size_t min_points = static_cast<std::size_t>(
        std::ceil(options_.box_min_fraction * static_cast<double>(p.box_W.size())));
    SeedSkip skip = SeedSkip::kNone;
    const auto box = projectBox(p.box_W, frame.camera, *frame.T_W_C, min_points, &skip);
    if (!box) return skip;
    return apply(op.seed_px, *box, std::nullopt);
  }
  if (op.tool == Tool::kExtractPlane) {
    if (!p.plane_W) return SeedSkip::kNoSeedDepth;
    const Eigen::Isometry3d T_C_W = frame.T_W_C->inverse();
    return apply(op.seed_px, {},
                 PlaneC{(T_C_W * p.plane_W->first).cast<float>(),
                        (T_C_W.linear() * p.plane_W->second).cast<float>()});
  }
  if (!p.seed_W) return SeedSkip::kNoSeedDepth;
  // The seed first, then the other points of the region the op grew on its
  // own image, nearest first: one of them is usually visible where the
  // seed itself is hidden or falls on a spot the tool cannot start from.
  SeedSkip first = SeedSkip::kNone;
  for (std::size_t c = 0; c <= p.candidates_W.size(); ++c) {
    const Eigen::Vector3d& p_W = c == 0 ? *p.seed_W : p.candidates_W[c - 1];
    const ProjectedSeed s =
        projectSeed(p_W, frame.camera, *frame.T_W_C, frame.depth_m, options_.surface);
    SeedSkip skip = s.skip;
    if (skip == SeedSkip::kNone) {
      SEMMAP_ASSIGN_OR_RETURN(skip, apply(s.px, {}, std::nullopt));
      if (skip == SeedSkip::kNone) return skip;
    }
    if (c == 0) first = skip;
  }
  return first;
}

Result<FrameAnnotation> Annotator::annotateBySeeds(const RgbdFrame& frame, std::size_t index,
                                                   const std::vector<Prepared>& ops,
                                                   bool unset_is_background) const {
  FrameAnnotation out;
  out.state = LabelState::create(frame.width(), frame.height());
  ToolImage image(frame, options_.color_offset_px);
  out.outcomes.assign(ops.size(), SeedSkip::kNone);
  for (std::size_t k = 0; k < ops.size(); ++k) {
    SEMMAP_ASSIGN_OR_RETURN(out.outcomes[k], applyStep(ops[k], k, frame, index, image, out.state));
  }
  out.labels = out.state.finalLabels(unset_is_background);
  out.instances = out.state.instances.clone();
  out.instances.setTo(cv::Scalar(0), out.labels == kIgnoreLabel);
  return out;
}

Status Annotator::findCandidates(std::vector<Prepared>& ops,
                                 const std::map<std::size_t, RgbdFrame>& frames) const {
  // The ops in order on the images they were made on (each also reaching
  // the other such images), so every grow's own region is known.
  std::map<std::size_t, LabelState> states;
  std::map<std::size_t, std::unique_ptr<ToolImage>> images;
  for (const auto& [index, frame] : frames) {
    states.emplace(index, LabelState::create(frame.width(), frame.height()));
    images.emplace(index, std::make_unique<ToolImage>(frame, options_.color_offset_px));
  }
  for (std::size_t k = 0; k < ops.size(); ++k) {
    Prepared& p = ops[k];
    const std::size_t own = p.op.image;
    const bool grow = p.op.tool == Tool::kColorGrow || p.op.tool == Tool::kDepthGrow;
    const cv::Mat before = grow ? states.at(own).labels.clone() : cv::Mat();
    SEMMAP_ASSIGN_OR_RETURN(const SeedSkip own_skip,
                            applyStep(p, k, frames.at(own), own, *images.at(own), states.at(own)));
    (void)own_skip;
    if (grow) {
      const RgbdFrame& f = frames.at(own);
      const cv::Mat changed = states.at(own).labels != before;
      std::vector<std::pair<int, Eigen::Vector2i>> pixels;
      for (int v = 0; v < changed.rows; ++v)
        for (int u = 0; u < changed.cols; ++u) {
          if (!changed.at<std::uint8_t>(v, u) || !(f.depth_m.at<float>(v, u) > 0.0f)) continue;
          const int du = u - p.op.seed_px.x(), dv = v - p.op.seed_px.y();
          pixels.emplace_back(du * du + dv * dv, Eigen::Vector2i(u, v));
        }
      std::sort(pixels.begin(), pixels.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      const std::size_t want = static_cast<std::size_t>(options_.max_seed_candidates);
      const std::size_t step =
          std::max<std::size_t>(1, pixels.size() / std::max<std::size_t>(1, want));
      for (std::size_t i = step; i < pixels.size() && p.candidates_W.size() < want; i += step) {
        if (auto q = seedPointW(pixels[i].second, f.depth_m, f.camera, *f.T_W_C))
          p.candidates_W.push_back(*q);
      }
    }
    for (const auto& [index, frame] : frames) {
      if (index == own) continue;
      SEMMAP_ASSIGN_OR_RETURN(const SeedSkip skip,
                              applyStep(p, k, frame, index, *images.at(index), states.at(index)));
      (void)skip;
    }
  }
  return okStatus();
}

Status Annotator::buildMap(const std::vector<Prepared>& ops) {
  index_.reset();
  map_.reset();
  MapOptions mo;
  mo.voxel_size_m = options_.map_voxel_size_m;
  mo.max_range_m = 10.0f;
  SEMMAP_ASSIGN_OR_RETURN(SemanticMap map, SemanticMap::create(mo, classes_));
  const int C = classes_.size();
  // A label is certain evidence; a little mass on the others keeps two
  // disagreeing images from driving a voxel to −∞ (the map clamps anyway).
  const float other = C > 1 ? 0.02f / static_cast<float>(C - 1) : 0.0f;
  for (const auto& [index, frame] : frames_) {
    SEMMAP_ASSIGN_OR_RETURN(FrameAnnotation a,
                            annotateBySeeds(frame, index, ops, options_.unset_is_background));
    auto dist = ClassProbabilityImage::create(frame.width(), frame.height(), C);
    for (int v = 0; v < frame.height(); ++v) {
      const auto* l = a.labels.ptr<std::uint16_t>(v);
      for (int u = 0; u < frame.width(); ++u) {
        if (l[u] == kIgnoreLabel || l[u] >= C) continue;
        float* p = dist.pixel(u, v);
        for (int c = 0; c < C; ++c) p[c] = other;
        p[l[u]] = 0.98f;
        dist.setPrediction(u, v);
      }
    }
    if (const Status s = map.integrate(frame, dist); !s.isOk())
      return s.withContext("label map: " + frame.name);
  }
  map_ = std::make_unique<SemanticMap>(std::move(map));
  index_ = std::make_unique<MapIndex>(MapIndex::build(*map_));
  return okStatus();
}

Result<FrameAnnotation> Annotator::annotate(std::size_t index) const {
  if (index >= source_.size())
    return outOfRangeError("image " + std::to_string(index) + " is not in the sequence");
  if (const RgbdFrame* f = sourceFrame(index)) return annotate(*f, index);
  SEMMAP_ASSIGN_OR_RETURN(RgbdFrame frame, source_.read(index));
  return annotate(frame, index);
}

Result<FrameAnnotation> Annotator::annotate(const RgbdFrame& frame, std::size_t index) const {
  if (!frame.T_W_C) return failedPreconditionError(frame.name + " has no pose");
  if (options_.propagation == Propagation::kSeeds || frames_.count(index))
    return annotateBySeeds(frame, index, prepared_, options_.unset_is_background);
  FrameAnnotation out;
  if (options_.propagation == Propagation::kSeedsThenMap) {
    SEMMAP_ASSIGN_OR_RETURN(out, annotateBySeeds(frame, index, prepared_, false));
  } else {
    out.state = LabelState::create(frame.width(), frame.height());
    out.labels = cv::Mat(frame.depth_m.size(), CV_16UC1, cv::Scalar(kIgnoreLabel));
    out.instances = cv::Mat(frame.depth_m.size(), CV_16UC1, cv::Scalar(0));
    out.outcomes.assign(prepared_.size(), SeedSkip::kNone);
  }
  if (index_) {
    SEMMAP_ASSIGN_OR_RETURN(const BackProjection bp,
                            backProject(*index_, frame.camera, *frame.T_W_C, frame.depth_m));
    // Only pixels no operation touched take the map's label: foreground
    // still waiting for a class stays as the seeds left it.
    const cv::Mat fill = out.state.labels == kUnset;
    bp.labels.copyTo(out.labels, fill);
  }
  if (options_.propagation == Propagation::kSeedsThenMap && options_.unset_is_background) {
    out.labels.setTo(cv::Scalar(0), (out.labels == kIgnoreLabel) & (out.state.labels == kUnset));
  }
  return out;
}

}  // namespace semmap::annotate
