#include "semmap/mapper/mapper.h"

#include <utility>

#include "semmap/core/check.h"
#include "semmap/forest/feature_image.h"

namespace semmap {

Mapper::Mapper(SemanticMap map, std::shared_ptr<const FastLabeller> labeller)
    : map_(std::move(map)), labeller_(std::move(labeller)) {
  SEMMAP_CHECK(labeller_ == nullptr || labeller_->forest().classes() == map_.classTable())
      << "the labeller's classes differ from the map's";
}

Result<ClassProbabilityImage> Mapper::label(const RgbdFrame& frame) const {
  if (labeller_ == nullptr) return failedPreconditionError("this mapper has no labeller");
  return labeller_->label(frame);
}

Result<ClassProbabilityImage> Mapper::label(const RgbdFrame& frame,
                                            const FastLabellerOptions& options) const {
  if (labeller_ == nullptr) return failedPreconditionError("this mapper has no labeller");
  return labeller_->label(frame, options);
}

void Mapper::recycle(ClassProbabilityImage&& labelling) const {
  if (labeller_ != nullptr) labeller_->recycle(std::move(labelling));
}

Status Mapper::fuse(const RgbdFrame& frame, const ClassProbabilityImage& labelling,
                    IntegrationStats* stats) {
  return map_.integrate(frame, labelling, stats);
}

}  // namespace semmap
