#include "semmap/annotate/batch.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <system_error>

#include "semmap/core/parallel.h"

namespace semmap::annotate {
namespace {
namespace fs = std::filesystem;

std::string fileName(const std::string& name) {
  // TUM stamps are already file-safe ("1305031102.175304"); anything else
  // that is not is replaced rather than trusted as a path component.
  std::string out = name;
  for (char& c : out) {
    if (c == '/' || c == '\\' || c == '\0') c = '_';
  }
  return out;
}
}  // namespace

Result<OutputLayout> outputLayoutFor(const FrameSource& source, std::size_t index) {
  const std::string name = fileName(source.frameName(index));
  if (source.format() == "frames") return OutputLayout{name + ".label.png", name + ".instance.png"};
  if (source.format() == "tum")
    return OutputLayout{"label/" + name + ".png", "instance/" + name + ".png"};
  return unimplementedError("annotation output for the " + source.format() +
                            " layout is not supported (frame-NNNNNN and TUM are)");
}

SegmentationReport strictReport(const ConfusionMatrix& matrix, const ClassTable& classes) {
  ConfusionMatrix strict(matrix.numClasses());
  for (int t = 0; t < matrix.numClasses(); ++t) {
    for (int p = 0; p < matrix.numClasses(); ++p)
      strict.add(static_cast<ClassId>(t), static_cast<ClassId>(p), matrix.at(t, p));
  }
  SegmentationReport report = computeReport(strict, classes);
  // Unpredicted pixels are misses of their true class: fold them into fn.
  auto recompute = [](ClassMetrics& m) {
    m.recall = m.tp + m.fn == 0 ? NAN : double(m.tp) / double(m.tp + m.fn);
    m.accuracy = m.tp + m.fp + m.fn == 0 ? NAN : double(m.tp) / double(m.tp + m.fp + m.fn);
  };
  for (int c = 0; c < matrix.numClasses(); ++c) {
    report.classes[c].fn += matrix.unpredicted(c);
    recompute(report.classes[c]);
  }
  auto mean = [&](int first) {
    MeanMetrics m;
    int n = 0, np = 0, nr = 0;
    double acc = 0, prec = 0, rec = 0;
    for (int c = first; c < matrix.numClasses(); ++c) {
      const ClassMetrics& k = report.classes[c];
      if (!std::isnan(k.accuracy)) acc += k.accuracy, ++n;
      if (!std::isnan(k.precision)) prec += k.precision, ++np;
      if (!std::isnan(k.recall)) rec += k.recall, ++nr;
    }
    m.accuracy = n ? acc / n : NAN;
    m.precision = np ? prec / np : NAN;
    m.recall = nr ? rec / nr : NAN;
    return m;
  };
  report.without_background = mean(1);
  report.with_background = mean(0);
  report.truth_pixels = matrix.truthPixels();
  report.predicted_pixels = matrix.predictedPixels();
  report.coverage = report.truth_pixels ? double(report.predicted_pixels) / report.truth_pixels : 0;
  return report;
}

Result<BatchSummary> annotateSequence(const Annotator& annotator, const std::string& out_dir,
                                      const BatchOptions& options) {
  const FrameSource& source = annotator.source();
  const ClassTable& classes = annotator.classes();
  const auto start = std::chrono::steady_clock::now();
  std::error_code ec;
  const fs::path out(out_dir);
  if (out.empty()) return invalidArgumentError("output folder: empty path");
  if (fs::exists(out, ec)) {
    if (!fs::is_directory(out, ec))
      return alreadyExistsError(out_dir + " exists and is not a folder");
    if (!fs::is_empty(out, ec) && !options.overwrite)
      return alreadyExistsError(out_dir + " exists and is not empty (overwrite to replace it)");
  }
  SEMMAP_ASSIGN_OR_RETURN(const OutputLayout probe, outputLayoutFor(source, 0));
  (void)probe;
  const bool tum = source.format() == "tum";

  fs::path parent = out.parent_path();
  if (parent.empty()) parent = ".";
  fs::create_directories(parent, ec);
  if (ec) return internalError("cannot create " + parent.string() + ": " + ec.message());
  const fs::path tmp = parent / (out.filename().string() + ".partial-" + std::to_string(getpid()));
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (!ec && tum) fs::create_directories(tmp / "label", ec);
  if (!ec && tum) fs::create_directories(tmp / "instance", ec);
  if (ec) return internalError("cannot create " + tmp.string() + ": " + ec.message());
  struct Cleanup {
    fs::path dir;
    bool keep = false;
    ~Cleanup() {
      std::error_code e;
      if (!keep) fs::remove_all(dir, e);
    }
  } cleanup{tmp};

  const std::size_t n = source.size();
  const std::size_t num_ops = annotator.operations().size();
  BatchSummary summary;
  summary.frames = n;
  summary.outcomes.assign(num_ops, OutcomeCounts{});
  const bool evaluate =
      options.evaluate && source.classTable() && source.classTable()->size() == classes.size();
  if (evaluate) summary.confusion = ConfusionMatrix(classes.size());

  std::mutex mu;
  std::atomic<bool> failed{false};
  Status first_error = okStatus();
  std::size_t done = 0;
  std::vector<std::string> label_lines(n), instance_lines(n);
  parallelFor(0, n, resolveThreadCount(options.threads), [&](std::size_t i, int) {
    if (failed.load()) return;
    auto fail = [&](const Status& s) {
      std::lock_guard<std::mutex> lock(mu);
      if (!failed.exchange(true)) first_error = s;
    };
    auto frame = source.read(i);
    if (!frame.isOk()) return fail(frame.status());
    auto a = annotator.annotate(*frame, i);
    if (!a.isOk()) return fail(a.status());
    auto layout = outputLayoutFor(source, i);
    if (!layout.isOk()) return fail(layout.status());
    if (Status s =
            writeImage((tmp / layout->label_file).string(), labelsToFile(a->labels, classes));
        !s.isOk())
      return fail(s);
    cv::Mat inst16;
    a->instances.convertTo(inst16, CV_16U);
    double max_instance = 0;
    cv::minMaxLoc(inst16, nullptr, &max_instance);
    cv::Mat inst_file = inst16;
    if (max_instance < 256) inst16.convertTo(inst_file, CV_8U);
    if (Status s = writeImage((tmp / layout->instance_file).string(), inst_file); !s.isOk())
      return fail(s);
    std::optional<ConfusionMatrix> local;
    if (evaluate && frame->hasLabels()) {
      local = ConfusionMatrix(classes.size());
      if (Status s = local->accumulate(frame->labels, a->labels, frame->name); !s.isOk())
        return fail(s);
    }
    std::lock_guard<std::mutex> lock(mu);
    if (tum) {
      label_lines[i] = frame->name + " " + layout->label_file;
      instance_lines[i] = frame->name + " " + layout->instance_file;
    }
    for (std::size_t k = 0; k < num_ops && k < a->outcomes.size(); ++k)
      ++summary.outcomes[k][static_cast<int>(a->outcomes[k])];
    if (local) {
      (void)summary.confusion->merge(*local);
      ++summary.frames_evaluated;
    }
    ++done;
    if (options.progress) options.progress(done, n);
  });
  if (failed) return first_error;

  if (tum) {
    for (const auto& [file, lines] :
         {std::pair{"label.txt", &label_lines}, std::pair{"instance.txt", &instance_lines}}) {
      std::ofstream f(tmp / file);
      f << "# annotated by semmap annotate: depth stamp, file\n";
      for (const std::string& l : *lines) f << l << "\n";
      if (!f) return internalError("cannot write " + (tmp / file).string());
    }
  }
  SEMMAP_RETURN_IF_ERROR(classes.writeFile((tmp / "classes.txt").string()));
  if (fs::exists(out, ec)) {
    fs::remove_all(out, ec);
    if (ec) return internalError("cannot replace " + out_dir + ": " + ec.message());
  }
  fs::rename(tmp, out, ec);
  if (ec)
    return internalError("cannot move " + tmp.string() + " to " + out_dir + ": " + ec.message());
  cleanup.keep = true;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace semmap::annotate
