// Writes the seed corpora from real files made by the project's own
// writers: a synthetic 160x120 sequence, PNG/JPEG encodings of its frames, a random forest and a
// map built from it, the checked-in map of each older format version, and (with the service)
// serialised frame messages. Usage: make_fuzz_seeds OUTDIR; each target's seeds go into
// OUTDIR/<target>/.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "forest/random_forest_gen.h"
#include "map/map_test_scene.h"
#include "semmap/core/check.h"
#include "semmap/datasets/tum_writer.h"
#include "semmap/forest/feature_image.h"
#include "semmap/forest/forest_io.h"
#include "semmap/map/semantic_map.h"
#include "semmap/persist/journal.h"
#include "semmap/persist/snapshot.h"
#include "semmap/synth/scene.h"
#include "semmap/synth/sequence.h"
#ifdef SEMMAP_FUZZ_WITH_PROTO
#include "convert/convert.h"
#endif

namespace fs = std::filesystem;
using namespace semmap;

namespace {

fs::path g_out;

void put(const std::string& target, const std::string& name, std::string_view bytes) {
  const fs::path dir = g_out / target;
  fs::create_directories(dir);
  std::ofstream f(dir / name, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  SEMMAP_CHECK(static_cast<bool>(f)) << "cannot write seed " << (dir / name).string();
}

std::string readAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  SEMMAP_CHECK(static_cast<bool>(in)) << "cannot read " << path.string();
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string encode(const std::string& ext, const cv::Mat& image) {
  std::vector<uchar> buf;
  SEMMAP_CHECK(cv::imencode(ext, image, buf)) << "encoding " << ext;
  return {buf.begin(), buf.end()};
}

template <typename T>
T orDie(Result<T> r, const char* what) {
  SEMMAP_CHECK(r.isOk()) << what << ": " << r.status().toString();
  return std::move(r).value();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_fuzz_seeds OUTDIR\n");
    return 2;
  }
  g_out = argv[1];
  fs::remove_all(g_out);

  synth::SequenceOptions options;
  options.width_px = 160;
  options.height_px = 120;
  options.trajectory.num_frames = 3;
  const synth::SyntheticSequence sequence = orDie(synth::makeSequence(options, 7), "sequence");
  const std::vector<RgbdFrame> frames = orDie(synth::renderAll(sequence), "render");

  // Images: colour PNG and JPEG, 16-bit depth PNG, 8-bit labels.
  for (std::size_t i = 0; i < frames.size(); ++i) {
    cv::Mat bgr;
    cv::cvtColor(frames[i].color, bgr, cv::COLOR_RGB2BGR);
    const std::string n = std::to_string(i);
    put("fuzz_image_header", "color" + n + ".png", encode(".png", bgr));
    put("fuzz_image_header", "color" + n + ".jpg", encode(".jpg", bgr));
    put("fuzz_image_header", "depth" + n + ".png",
        encode(".png", depthToU16(frames[i].depth_m, 5000)));
  }
  cv::Mat grey;
  cv::cvtColor(frames[0].color, grey, cv::COLOR_RGB2GRAY);
  put("fuzz_image_header", "grey.jpg", encode(".jpg", grey));
  {
    std::vector<uchar> buf;
    cv::Mat bgr;
    cv::cvtColor(frames[0].color, bgr, cv::COLOR_RGB2BGR);
    cv::imencode(".jpg", bgr, buf, {cv::IMWRITE_JPEG_PROGRESSIVE, 1});
    put("fuzz_image_header", "progressive.jpg", std::string(buf.begin(), buf.end()));
  }

  // A random forest with every feature kind, and the model file it makes.
  {
    std::vector<FeatureImage> images;
    for (const RgbdFrame& f : frames) images.push_back(orDie(FeatureImage::create(f), "features"));
    std::vector<const FeatureImage*> samples;
    for (const auto& i : images) samples.push_back(&i);
    testing::RandomForestSpec spec;
    spec.num_trees = 2;
    spec.max_depth = 5;
    spec.num_classes = 4;
    const RandomForest forest = orDie(testing::makeRandomForest(spec, samples), "forest");
    const std::vector<std::uint8_t> bytes = serializeForest(forest);
    put("fuzz_forest_io", "random.forest",
        std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  }

  // Maps: one fused from the sequence (free space on and off), and every
  // checked-in older version.
  for (bool free_space : {false, true}) {
    MapOptions map_options;
    map_options.voxel_size_m = 0.08;
    map_options.free_space = free_space;
    auto map = orDie(SemanticMap::create(map_options, synth::classTable(), {"seed", "v1"}), "map");
    const int classes = synth::classTable().size();
    for (const RgbdFrame& f : frames) {
      SEMMAP_CHECK(map.integrate(f, testing::softFromLabels(f.labels, classes, 0.7f)).isOk())
          << "integrate";
    }
    put("fuzz_map_io", free_space ? "free.smap" : "plain.smap", map.serialize());
    // A snapshot of that map and a journal of three records, as the session
    // store writes them; the first byte selects the reader (fuzz_journal.cpp).
    persist::SessionMetadata meta;
    meta.session_id = "seed";
    meta.owner = "tenant";
    meta.model = "seed";
    meta.frames_fused = frames.size();
    meta.journal_sequence = 7;
    meta.extra["future-key"] = "kept";
    // Built with append: GCC 12 reports a false -Wrestrict on operator+.
    std::string snapshot(1, '\x01');
    snapshot.append(persist::encodeSnapshot(meta, map.serialize()));
    put("fuzz_journal", free_space ? "free.snapshot" : "plain.snapshot", snapshot);
  }
  {
    std::string journal = persist::encodeJournalHeader();
    for (std::uint64_t seq = 8; seq < 11; ++seq) {
      std::string payload = "frame update ";
      payload.append(std::to_string(seq));
      journal += persist::encodeJournalRecord(seq, 1, payload);
    }
    std::string three(1, '\0');
    three.append(journal);
    put("fuzz_journal", "three.journal", three);
    std::string torn(1, '\0');
    torn.append(journal, 0, journal.size() - 5);
    put("fuzz_journal", "torn.journal", torn);
  }
  for (const auto& entry : fs::directory_iterator(fs::path(SEMMAP_SOURCE_DIR) / "tests" / "common" /
                                                  "map" / "testdata")) {
    if (entry.path().extension() == ".smap") {
      put("fuzz_map_io", entry.path().filename().string(), readAll(entry.path()));
    }
  }

  // Dataset text files: the TUM layout as TumWriter writes the sequence
  // (list files, trajectory, camera.txt), and the frame-NNNNNN layout's
  // 3x3 intrinsics and 4x4 pose files in 7-Scenes' own number format. The
  // first byte selects the parser (fuzz_datasets.cpp).
  {
    const fs::path tum = g_out / "tum-sequence";
    auto writer = orDie(TumWriter::open(tum.string(), synth::classTable()), "TumWriter");
    for (const RgbdFrame& f : frames) SEMMAP_CHECK(writer->write(f).isOk()) << "TumWriter";
    SEMMAP_CHECK(writer->close().isOk()) << "TumWriter close";
    const std::pair<const char*, char> files[] = {{"rgb.txt", 0},         {"depth.txt", 0},
                                                  {"label.txt", 0},       {"instance.txt", 0},
                                                  {"groundtruth.txt", 1}, {"camera.txt", 2}};
    for (const auto& [name, selector] : files) {
      if (!fs::exists(tum / name)) continue;
      std::string seed(1, selector);
      seed.append(readAll(tum / name));
      put("fuzz_datasets", name, seed);
    }
    fs::remove_all(tum);
    const auto& k = frames[0].camera;
    char line[256];
    std::string intrinsics(1, '\x03');
    std::snprintf(line, sizeof line, "%.7e %.7e %.7e\n%.7e %.7e %.7e\n%.7e %.7e %.7e\n", k.fx(),
                  0.0, k.cx(), 0.0, k.fy(), k.cy(), 0.0, 0.0, 1.0);
    intrinsics += line;
    put("fuzz_datasets", "camera-intrinsics.txt", intrinsics);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      SEMMAP_CHECK(frames[i].T_W_C.has_value()) << "synthetic frames have poses";
      const Eigen::Matrix4d m = frames[i].T_W_C->matrix();
      std::string pose(1, '\x04');
      for (int r = 0; r < 4; ++r) {
        std::snprintf(line, sizeof line, "%.7e\t%.7e\t%.7e\t%.7e\t\n", m(r, 0), m(r, 1), m(r, 2),
                      m(r, 3));
        pose += line;
      }
      put("fuzz_datasets", "frame-00000" + std::to_string(i) + ".pose.txt", pose);
    }
  }

#ifdef SEMMAP_FUZZ_WITH_PROTO
  // Frames as clients send them, in every encoding pair.
  struct Pair {
    const char* name;
    v1::ColorImage::Encoding color;
    v1::DepthImage::Encoding depth;
  };
  const Pair pairs[] = {{"raw", v1::ColorImage::RAW_RGB8, v1::DepthImage::RAW_U16},
                        {"png", v1::ColorImage::PNG, v1::DepthImage::PNG_U16},
                        {"jpeg", v1::ColorImage::JPEG, v1::DepthImage::RAW_F32}};
  for (const Pair& p : pairs) {
    // 40x30 keeps the seeds within the fuzz target's pixel budget.
    RgbdFrame small = frames[0].clone();
    cv::resize(frames[0].color, small.color, cv::Size(40, 30), 0, 0, cv::INTER_AREA);
    cv::resize(frames[0].depth_m, small.depth_m, cv::Size(40, 30), 0, 0, cv::INTER_NEAREST);
    small.labels.release();
    small.instances.release();
    small.camera = orDie(frames[0].camera.scaled(40, 30), "camera");
    v1::Frame message;
    SEMMAP_CHECK(convert::frameToProto(small, p.color, p.depth, 1000.0, &message).isOk())
        << "frameToProto";
    put("fuzz_frame", std::string(p.name) + ".frame", message.SerializeAsString());
  }
#endif
  std::printf("make_fuzz_seeds: seeds in %s\n", g_out.c_str());
  return 0;
}
