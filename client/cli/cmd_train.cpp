// `semmap train`: trains a random forest from labelled datasets (SPEC §3).
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include "cli/cli_util.h"
#include "cli/forest_cli.h"
#include "semmap/forest/forest_io.h"
#include "semmap/forest/forest_trainer.h"

namespace semmap::cli {
namespace {

int runTrain(const std::vector<std::string>& args) {
  ArgParser p("semmap train", "Train a random decision forest on labelled RGB-D frames (SPEC §3).");
  addDatasetOptions(p);
  p.option("out", "MODEL", "model file to write");
  addTrainOptions(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (!p.has("out"))
    return reportError("train", invalidArgumentError("--out: a model file is required"));
  // --out's folder is made now: a missing one found after minutes of
  // training would lose them.
  if (const std::filesystem::path out(p.get("out")); out.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(out.parent_path(), ec);
    if (ec) {
      std::string message = "--out: cannot make the folder ";
      message += out.parent_path().string();
      message += ": ";
      message += ec.message();
      return reportError("train", invalidArgumentError(message));
    }
  }
  auto options = readTrainOptions(p);
  if (!options.isOk()) return reportError("train", options.status());
  auto sources = openDatasets(p);
  if (!sources.isOk()) return reportError("train", sources.status());
  std::vector<const FrameSource*> raw;
  std::size_t frames = 0;
  for (const auto& s : *sources) {
    raw.push_back(s.get());
    frames += s->size();
  }
  auto data = trainingDataFromSources(raw);
  if (!data.isOk()) return reportError("train", data.status());
  std::fprintf(stderr, "training %d trees on %zu frames, %d classes\n", options->trees.num_trees,
               frames, data->classes.size());
  auto forest = trainForest(*data, *options);
  if (!forest.isOk()) return reportError("train", forest.status());
  if (const Status s = saveForest(*forest, p.get("out")); !s.isOk()) return reportError("train", s);
  int nodes = 0;
  int depth = 0;
  for (const auto& t : forest->trees()) {
    nodes += t.numNodes();
    depth = std::max(depth, t.depth());
  }
  std::printf("wrote %s: %d trees, %d nodes, depth %d, %llu training pixels, %.1f s\n",
              p.get("out").c_str(), forest->numTrees(), nodes, depth,
              static_cast<unsigned long long>(forest->trainingStats().num_samples),
              forest->trainingStats().training_time_s);
  return kExitOk;
}

const CommandRegistration kRegistration({"train", "train a random forest on labelled frames",
                                         &runTrain});

}  // namespace
}  // namespace semmap::cli
