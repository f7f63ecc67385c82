#pragma once
// The 2D-versus-3D table of SPEC §6, printed by `semmap eval3d` (per fused
// variant) and `semmap stream --eval` (the served map).

#include <cmath>
#include <cstdio>
#include <string>

#include "semmap/core/class_table.h"
#include "semmap/eval/segmentation_metrics.h"

namespace semmap::cli {

/// A fraction as a percentage in a 5-wide cell, "    -" when undefined.
inline std::string pct(double v) {
  if (!std::isfinite(v)) return "    -";
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%5.1f", 100.0 * v);
  return buf;
}

/// SPEC §6 on the pixels both predict: per class precision, recall and
/// accuracy of the forest's labels (2D, eval's A side) beside those of the
/// map's back-projection (3D, B side, its column headed `b_title`), the
/// means without and with background, each side's coverage of the labelled
/// pixels and the 3D - 2D accuracy difference.
inline std::string pairedTable(const PairedEvaluation& eval, const ClassTable& classes,
                               const char* b_title) {
  const SegmentationReport a = computeReport(eval.commonA(), classes);
  const SegmentationReport b = computeReport(eval.commonB(), classes);
  const SegmentationReport all_a = computeReport(eval.allA(), classes);
  const SegmentationReport all_b = computeReport(eval.allB(), classes);
  std::string out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-14s | %-23s | %-23s\n", "", "2D forest (%)", b_title);
  out += line;
  std::snprintf(line, sizeof(line), "%-14s | %7s %7s %7s | %7s %7s %7s\n", "class", "prec",
                "recall", "acc", "prec", "recall", "acc");
  out += line;
  for (std::size_t c = 0; c < a.classes.size(); ++c) {
    std::snprintf(line, sizeof(line), "%-14s | %7s %7s %7s | %7s %7s %7s\n",
                  a.classes[c].name.c_str(), pct(a.classes[c].precision).c_str(),
                  pct(a.classes[c].recall).c_str(), pct(a.classes[c].accuracy).c_str(),
                  pct(b.classes[c].precision).c_str(), pct(b.classes[c].recall).c_str(),
                  pct(b.classes[c].accuracy).c_str());
    out += line;
  }
  auto meanLine = [&](const char* name, const MeanMetrics& ma, const MeanMetrics& mb) {
    std::snprintf(line, sizeof(line), "%-14s | %7s %7s %7s | %7s %7s %7s\n", name,
                  pct(ma.precision).c_str(), pct(ma.recall).c_str(), pct(ma.accuracy).c_str(),
                  pct(mb.precision).c_str(), pct(mb.recall).c_str(), pct(mb.accuracy).c_str());
    out += line;
  };
  meanLine("mean w/o bg", a.without_background, b.without_background);
  meanLine("mean with bg", a.with_background, b.with_background);
  std::snprintf(line, sizeof(line),
                "coverage: 2D %.1f %%, 3D %.1f %% of %llu labelled pixels; compared on %llu pixels "
                "both predict "
                "(%.1f %%)\n",
                100.0 * all_a.coverage, 100.0 * all_b.coverage,
                static_cast<unsigned long long>(all_a.truth_pixels),
                static_cast<unsigned long long>(a.predicted_pixels),
                all_a.truth_pixels == 0 ? 0.0
                                        : 100.0 * static_cast<double>(a.predicted_pixels) /
                                              static_cast<double>(all_a.truth_pixels));
  out += line;
  std::snprintf(line, sizeof(line),
                "3D - 2D mean accuracy: w/o bg %+.1f points, with bg %+.1f points\n",
                100.0 * (b.without_background.accuracy - a.without_background.accuracy),
                100.0 * (b.with_background.accuracy - a.with_background.accuracy));
  out += line;
  return out;
}

}  // namespace semmap::cli
