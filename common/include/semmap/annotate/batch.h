#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "semmap/annotate/annotator.h"
#include "semmap/eval/segmentation_metrics.h"

namespace semmap::annotate {

/// Where annotateSequence() writes each frame's files, in the source's own
/// layout so `semmap train --data SRC --labels OUT` reads them directly:
///  - frame-NNNNNN layout: OUT/frame-NNNNNN.label.png and
///    OUT/frame-NNNNNN.instance.png;
///  - TUM layout: OUT/label/<stamp>.png and OUT/instance/<stamp>.png listed
///    in OUT/label.txt and OUT/instance.txt with the depth stamps;
/// plus OUT/classes.txt. Label values follow the class table (0 =
/// background, its ignore value for unlabelled).
struct OutputLayout {
  std::string label_file;     ///< relative to OUT
  std::string instance_file;  ///< relative to OUT
};
/// kUnimplemented for layouts other than "frames" and "tum".
Result<OutputLayout> outputLayoutFor(const FrameSource& source, std::size_t index);

struct BatchOptions {
  /// Replace OUT when it exists and is not empty (else kAlreadyExists).
  bool overwrite = false;
  int threads = 0;  ///< frames annotated in parallel; 0 = all cores
  /// Called after every frame (from one thread at a time) with frames done
  /// and the total.
  std::function<void(std::size_t done, std::size_t total)> progress;
  /// Compare with the source's own labels where it has them and the class
  /// tables agree (the ground truth of a labelled sequence).
  bool evaluate = false;
};

struct BatchSummary {
  std::size_t frames = 0;
  double seconds = 0.0;
  std::vector<OutcomeCounts> outcomes;  ///< per operation, over all frames
  /// With evaluate and ground truth: the confusion matrix over every frame
  /// that has labels (unlabelled output pixels count as unpredicted).
  std::optional<ConfusionMatrix> confusion;
  std::size_t frames_evaluated = 0;
};

/// Annotates every frame of the annotator's source and writes the files to
/// `out_dir`. Everything goes into a sibling temporary folder first, which
/// replaces `out_dir` only when every frame succeeded, so a failed run
/// leaves neither half-written label files nor a half-replaced folder.
Result<BatchSummary> annotateSequence(const Annotator& annotator, const std::string& out_dir,
                                      const BatchOptions& options = {});

/// Per class VOC accuracy where output pixels left unlabelled count as
/// misses of the true class (stricter than SPEC §6's "pixels with both",
/// which would reward labelling less).
SegmentationReport strictReport(const ConfusionMatrix& matrix, const ClassTable& classes);

}  // namespace semmap::annotate
