// `semmap eval`: labels a dataset with a forest and prints the SPEC §6 table.
#include <cstdio>

#include "cli/cli_util.h"
#include "cli/forest_cli.h"
#include "semmap/core/timer.h"
#include "semmap/eval/segmentation_metrics.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/forest/forest_io.h"

namespace semmap::cli {

/// kInvalidArgument unless the dataset's classes are the model's (same
/// count and names, in order).
inline Status checkSameClasses(const ClassTable& model, const ClassTable& data,
                               const std::string& where) {
  bool same = model.size() == data.size();
  for (int c = 0; same && c < model.size(); ++c) {
    same = model.name(static_cast<ClassId>(c)) == data.name(static_cast<ClassId>(c));
  }
  if (!same) {
    return invalidArgumentError(where + ": its class table (" + std::to_string(data.size()) +
                                " classes) differs from the model's (" +
                                std::to_string(model.size()) +
                                " classes); pass the matching --scheme or labels");
  }
  return okStatus();
}

namespace {

int runEval(const std::vector<std::string>& args) {
  ArgParser p("semmap eval",
              "Label a labelled dataset with a forest and print per-class precision, recall and "
              "accuracy (SPEC §6).");
  p.option("model", "MODEL", "forest model file");
  addDatasetOptions(p);
  p.option("json", "FILE", "write the table as JSON");
  p.option("confusion-csv", "FILE", "write the confusion matrix as CSV");
  p.option("confusion-png", "FILE", "write a picture of the row-normalised confusion matrix");
  p.option("title", "TEXT", "title of the table", "");
  p.option("threads", "N", "worker threads, 0 = all cores", "0");
  p.option("stride", "K",
           "label every K-th pixel in x and y and upsample the rest (1 = every pixel)", "1");
  addFloorOptions(p);
  addProgressOptions(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (!p.has("model"))
    return reportError("eval", invalidArgumentError("--model: a model file is required"));
  auto forest = loadForest(p.get("model"));
  if (!forest.isOk()) return reportError("eval", forest.status());
  auto threads = p.getInt("threads");
  if (!threads.isOk()) return reportError("eval", threads.status());
  auto stride = p.getInt("stride");
  if (!stride.isOk()) return reportError("eval", stride.status());
  FastLabellerOptions lo;
  lo.threads = *threads;
  lo.stride = *stride;
  auto floor = readFloorOptions(p);
  if (!floor.isOk()) return reportError("eval", floor.status());
  lo.floor = *floor;
  auto labeller = FastLabeller::create(*forest, lo);
  if (!labeller.isOk()) return reportError("eval", labeller.status());
  auto sources = openDatasets(p);
  if (!sources.isOk()) return reportError("eval", sources.status());
  const ClassTable& classes = (*forest)->classes();
  ConfusionMatrix matrix(classes.size());
  Stopwatch clock;
  std::size_t frames = 0;
  std::size_t total = 0;
  for (const auto& source : *sources) total += source->size();
  ProgressReporter progress("eval", total, "frames", progressOptions(p));
  std::size_t seen = 0;
  for (const auto& source : *sources) {
    if (!source->classTable())
      return reportError("eval", invalidArgumentError("--data " + source->path() + ": no labels"));
    if (const Status s = checkSameClasses(classes, *source->classTable(), source->path());
        !s.isOk()) {
      return reportError("eval", s);
    }
    for (std::size_t i = 0; i < source->size(); ++i) {
      progress.update(seen++);  // frames finished before this one
      auto frame = source->read(i);
      if (!frame.isOk()) return reportError("eval", frame.status());
      if (!frame->hasLabels()) continue;
      auto out = labeller->label(*frame);
      if (!out.isOk()) return reportError("eval", out.status().withContext(frame->name));
      if (const Status s = matrix.accumulate(frame->labels, out->labels, frame->name); !s.isOk())
        return reportError("eval", s);
      ++frames;
    }
  }
  progress.update(seen);
  progress.finish();
  const SegmentationReport report = computeReport(matrix, classes);
  std::string title = p.get("title");
  if (title.empty()) title = p.get("model") + " on " + std::to_string(frames) + " frames";
  std::fputs(formatReport(report, title).c_str(), stdout);
  std::fprintf(stderr, "labelled %zu frames in %.1f s\n", frames, clock.elapsedS());
  if (p.has("json")) {
    if (const Status s = writeTextFile(p.get("json"), reportToJson(report, title)); !s.isOk())
      return reportError("eval", s);
  }
  if (p.has("confusion-csv")) {
    if (const Status s = writeTextFile(p.get("confusion-csv"), confusionToCsv(matrix, classes));
        !s.isOk()) {
      return reportError("eval", s);
    }
  }
  if (p.has("confusion-png")) {
    if (const Status s = writeConfusionPng(matrix, classes, p.get("confusion-png")); !s.isOk())
      return reportError("eval", s);
  }
  return kExitOk;
}

const CommandRegistration kRegistration({"eval",
                                         "evaluate a forest on a labelled dataset (SPEC §6 table)",
                                         &runEval});

}  // namespace
}  // namespace semmap::cli
