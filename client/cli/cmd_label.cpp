// `semmap label`: soft-labels every frame of a dataset with a forest.
//
// Per frame NAME it writes into --out:
//   NAME-label.png    class index per pixel (uint8, or uint16 beyond 255
//                     classes); the model's ignore value (255) = no
//                     prediction (invalid depth)
//   NAME-overlay.png  the colour image blended with the class colours;
//                     pixels without prediction are shown darkened grey
//   NAME-prob-CLASS.png  one 8-bit heat map per class, p(c|q)·255; 0 where
//                     there is no prediction
//   NAME.prob         raw probabilities for tools (little-endian):
//                     8 bytes "SMPROB01", u32 width, u32 height,
//                     u32 num_classes, then width·height·num_classes f32,
//                     row-major, the classes of one pixel contiguous; a
//                     pixel whose values are all 0 has no prediction.
// plus classes.txt (the model's class table).
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "cli/cli_util.h"
#include "cli/forest_cli.h"
#include "cli/remote_label.h"
#include "semmap/core/timer.h"
#include "semmap/forest/fast_labeller.h"
#include "semmap/forest/forest_io.h"

namespace semmap::cli {
namespace {

std::string safeName(const std::string& name) {
  std::string s = name;
  for (char& c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  }
  return s;
}

Status writeProbFile(const std::string& path, const ClassProbabilityImage& out) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return internalError("cannot write " + path);
  f.write("SMPROB01", 8);
  const std::uint32_t dims[3] = {static_cast<std::uint32_t>(out.width),
                                 static_cast<std::uint32_t>(out.height),
                                 static_cast<std::uint32_t>(out.num_classes)};
  f.write(reinterpret_cast<const char*>(dims), sizeof(dims));
  f.write(reinterpret_cast<const char*>(out.probabilities.data()),
          static_cast<std::streamsize>(out.probabilities.size() * sizeof(float)));
  if (!f) return internalError("write failed for " + path);
  return okStatus();
}

Status writeOutputs(const std::string& dir, const RgbdFrame& frame,
                    const ClassProbabilityImage& out, const ClassTable& classes) {
  const std::string base = dir + "/" + safeName(frame.name);
  SEMMAP_RETURN_IF_ERROR(writeImage(base + "-label.png", labelsToFile(out.labels, classes)));
  cv::Mat overlay(frame.height(), frame.width(), CV_8UC3);
  for (int y = 0; y < frame.height(); ++y) {
    for (int x = 0; x < frame.width(); ++x) {
      const cv::Vec3b rgb = frame.color.at<cv::Vec3b>(y, x);
      const std::uint16_t l = out.labels.at<std::uint16_t>(y, x);
      cv::Vec3b bgr;
      if (l == kIgnoreLabel) {
        const int grey = (rgb[0] + rgb[1] + rgb[2]) / 6;
        bgr = cv::Vec3b(static_cast<std::uint8_t>(grey), static_cast<std::uint8_t>(grey),
                        static_cast<std::uint8_t>(grey));
      } else {
        const auto c = classes.color(l);
        for (int k = 0; k < 3; ++k)
          bgr[k] = static_cast<std::uint8_t>((rgb[2 - k] + 2 * c[2 - k]) / 3);
      }
      overlay.at<cv::Vec3b>(y, x) = bgr;
    }
  }
  SEMMAP_RETURN_IF_ERROR(writeImage(base + "-overlay.png", overlay));
  for (int c = 0; c < out.num_classes; ++c) {
    cv::Mat heat(out.height, out.width, CV_8UC1);
    for (int y = 0; y < out.height; ++y) {
      for (int x = 0; x < out.width; ++x) {
        heat.at<std::uint8_t>(y, x) =
            static_cast<std::uint8_t>(std::lround(255.0f * out.pixel(x, y)[c]));
      }
    }
    SEMMAP_RETURN_IF_ERROR(writeImage(
        base + "-prob-" + safeName(classes.name(static_cast<ClassId>(c))) + ".png", heat));
  }
  return writeProbFile(base + ".prob", out);
}

int runLabel(const std::vector<std::string>& args) {
  ArgParser p("semmap label",
              "Soft-label the frames of a dataset with a forest: label, overlay and per-class "
              "probability PNGs plus a raw .prob file per frame.");
  p.option("model", "MODEL", "forest model file");
  addDatasetOptions(p);
  p.option("out", "DIR", "output folder (created)");
  p.option("threads", "N", "worker threads, 0 = all cores", "0");
  p.option("stride", "K",
           "label every K-th pixel in x and y and upsample the rest (1 = every pixel)", "1");
  addFloorOptions(p);
  addRemoteLabelOptions(p);
  addProgressOptions(p);
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  if (!p.has("model"))
    return reportError("label", invalidArgumentError("--model: a model file is required"));
  if (!p.has("out"))
    return reportError("label", invalidArgumentError("--out: an output folder is required"));
  if (p.has("server")) return runRemoteLabel(p, p.get("out"), &writeOutputs);
  auto forest = loadForest(p.get("model"));
  if (!forest.isOk()) return reportError("label", forest.status());
  auto threads = p.getInt("threads");
  if (!threads.isOk()) return reportError("label", threads.status());
  auto stride = p.getInt("stride");
  if (!stride.isOk()) return reportError("label", stride.status());
  FastLabellerOptions lo;
  lo.threads = *threads;
  lo.stride = *stride;
  auto floor = readFloorOptions(p);
  if (!floor.isOk()) return reportError("label", floor.status());
  lo.floor = *floor;
  auto labeller = FastLabeller::create(*forest, lo);
  if (!labeller.isOk()) return reportError("label", labeller.status());
  auto sources = openDatasets(p);
  if (!sources.isOk()) return reportError("label", sources.status());
  const std::string dir = p.get("out");
  if (const Status s = ensureDirectory(dir); !s.isOk()) return reportError("label", s);
  const ClassTable& classes = (*forest)->classes();
  if (const Status s = classes.writeFile(dir + "/classes.txt"); !s.isOk())
    return reportError("label", s);
  Stopwatch clock;
  std::size_t frames = 0, total = 0;
  for (const auto& source : *sources) total += source->size();
  ProgressReporter progress("label", total, "frames", progressOptions(p));
  std::size_t seen = 0;
  for (const auto& source : *sources) {
    for (std::size_t i = 0; i < source->size(); ++i) {
      progress.update(seen++);  // frames finished before this one
      auto frame = source->read(i);
      if (!frame.isOk()) return reportError("label", frame.status());
      auto out = labeller->label(*frame);
      if (!out.isOk()) return reportError("label", out.status().withContext(frame->name));
      if (const Status s = writeOutputs(dir, *frame, *out, classes); !s.isOk())
        return reportError("label", s);
      ++frames;
    }
  }
  progress.update(seen);
  progress.finish();
  std::printf("labelled %zu frames into %s in %.1f s\n", frames, dir.c_str(), clock.elapsedS());
  return kExitOk;
}

const CommandRegistration kRegistration({"label", "soft-label dataset frames with a forest",
                                         &runLabel});

}  // namespace
}  // namespace semmap::cli
