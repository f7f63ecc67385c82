// `semmap annotate`: semi-automatic labelling of a posed sequence (SPEC §7).
// Batch: re-applies an operation file on every frame and writes label and
// instance PNGs in the dataset's own layout plus classes.txt, so
// `semmap train --data DATA --labels OUT` trains on them directly.
// --interactive hands over to semmap-annotate-gui (installed beside this
// binary), which alone links OpenCV HighGUI and Qt: this binary, the server
// and the runtime image stay free of them.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <set>

#include "cli/annotate_cli.h"
#include "cli/cli_util.h"
#include "semmap/annotate/batch.h"

namespace semmap::cli {
namespace {

namespace fs = std::filesystem;

int runInteractive(const std::vector<std::string>& args) {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  const fs::path gui = (ec ? fs::path(".") : self.parent_path()) / "semmap-annotate-gui";
  if (!fs::exists(gui)) {
    std::fprintf(stderr,
                 "semmap annotate: --interactive needs %s (built with OpenCV HighGUI; not part of "
                 "the runtime image)\n",
                 gui.c_str());
    return kExitFailure;
  }
  std::vector<std::string> storage{gui.string()};
  for (const std::string& a : args)
    if (a != "--interactive") storage.push_back(a);
  std::vector<char*> argv;
  for (std::string& s : storage) argv.push_back(s.data());
  argv.push_back(nullptr);
  std::fflush(stdout);
  execv(gui.c_str(), argv.data());
  std::perror("semmap annotate: cannot start semmap-annotate-gui");
  return kExitFailure;
}

int runAnnotate(const std::vector<std::string>& args) {
  for (const std::string& a : args)
    if (a == "--interactive") return runInteractive(args);
  ArgParser p("semmap annotate",
              "Label a posed RGB-D sequence from a few operations on a few images (SPEC §7); "
              "--interactive opens the annotation window.");
  addAnnotateOptions(p);
  p.option("out", "DIR", "output folder (label + instance PNGs in the dataset's layout)");
  p.flag("overwrite", "replace --out when it exists");
  p.flag("eval", "compare with the dataset's own labels (ground truth) and print the table");
  p.option("threads", "N", "frames in parallel, 0 = all cores", "0");
  p.flag("quiet", "no progress lines");
  p.flag("interactive", "open the annotation window (semmap-annotate-gui)");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (!p.has("out")) return reportError("annotate", invalidArgumentError("--out: required"));
  auto setup = openAnnotateSetup(p, true);
  if (!setup.isOk()) return reportError("annotate", setup.status());
  auto annotator = annotate::Annotator::create(*setup->source, setup->classes, setup->options);
  if (!annotator.isOk()) return reportError("annotate", annotator.status());
  if (Status s = (*annotator)->setOperations(setup->script.operations); !s.isOk())
    return reportError("annotate", s.withContext(p.get("ops")));

  std::set<std::size_t> images;
  for (const auto& op : setup->script.operations) images.insert(op.image);
  std::fprintf(stderr, "annotate: %zu operations on %zu images, %zu frames, propagation %s\n",
               setup->script.operations.size(), images.size(), setup->source->size(),
               std::string(annotate::toString(setup->options.propagation)).c_str());
  annotate::BatchOptions bo;
  bo.overwrite = p.flagSet("overwrite");
  bo.evaluate = p.flagSet("eval");
  auto threads = p.getInt("threads");
  if (!threads.isOk()) return reportError("annotate", threads.status());
  bo.threads = *threads;
  const bool tty = isatty(fileno(stderr)) == 1;
  const auto start = std::chrono::steady_clock::now();
  std::size_t last_line = 0;
  if (!p.flagSet("quiet")) {
    // A live line on a terminal; on a pipe or a log file, a line every 5 %.
    bo.progress = [&](std::size_t done, std::size_t total) {
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (tty) {
        std::fprintf(stderr, "\rannotate: %zu/%zu frames, %.1f s", done, total, s);
        if (done == total) std::fputc('\n', stderr);
      } else if (done == total || (done - last_line) * 20 >= total) {
        std::fprintf(stderr, "annotate: %zu/%zu frames, %.1f s\n", done, total, s);
        last_line = done;
      }
      std::fflush(stderr);
    };
  }
  auto summary = annotate::annotateSequence(**annotator, p.get("out"), bo);
  if (!summary.isOk()) return reportError("annotate", summary.status());
  std::printf("wrote %zu frames to %s in %.1f s\n", summary->frames, p.get("out").c_str(),
              summary->seconds);
  std::printf("%-4s %-14s %9s  skipped (reason: frames)\n", "op", "tool", "applied");
  const auto& ops = setup->script.operations;
  for (std::size_t k = 0; k < ops.size(); ++k) {
    std::string skipped;
    for (int r = 1; r < annotate::kNumSeedSkips; ++r) {
      const std::size_t n = summary->outcomes[k][r];
      if (n == 0) continue;
      skipped += (skipped.empty() ? "" : ", ") +
                 std::string(annotate::toString(static_cast<annotate::SeedSkip>(r))) + ": " +
                 std::to_string(n);
    }
    std::printf("%-4zu %-14s %9zu  %s\n", k, std::string(annotate::toString(ops[k].tool)).c_str(),
                summary->outcomes[k][0], skipped.c_str());
  }
  if (bo.evaluate) {
    if (!summary->confusion) {
      std::printf("no evaluation: the dataset has no labels with this class table\n");
    } else {
      const SegmentationReport r = annotate::strictReport(*summary->confusion, setup->classes);
      std::printf("%s", formatReport(r, "annotation vs the dataset's labels over " +
                                            std::to_string(summary->frames_evaluated) +
                                            " frames (unlabelled output counts as a miss)")
                            .c_str());
    }
  }
  return kExitOk;
}

const CommandRegistration kRegistration(
    {"annotate", "label a posed sequence from a few operations (batch or --interactive)",
     &runAnnotate});

}  // namespace
}  // namespace semmap::cli
