// The `semmap` client commands against a real semmap-server on 127.0.0.1
// (port 0): a tiny synthetic sequence, a tiny forest trained on it, the
// server library in this process and the CLI executable run as a child
// process, exactly as a user runs it.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <sstream>
#include <string>

#include <google/protobuf/descriptor.h>
#include <gtest/gtest.h>

#include "cli/remote_cli.h"
#include "common/forest/forest_test_util.h"
#include "semmap/forest/forest_io.h"
#include "semmap/forest/forest_trainer.h"
#include "semmap/server/server.h"
#include "semmap/synth/sequence.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

namespace fs = std::filesystem;
constexpr int kFrames = 8;

std::string readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

class CliRemoteTest : public ::testing::Test {
 protected:
  void SetUp() override {
    synth::SequenceOptions so;
    so.width_px = 160;
    so.height_px = 120;
    so.trajectory.num_frames = kFrames;
    auto sequence = synth::makeSequence(so, 3);
    ASSERT_OK(sequence.status());
    data_dir_ = tmp_.file("data");
    ASSERT_OK(synth::writeSequence(*sequence, data_dir_).status());
    auto frames = synth::renderAll(*sequence);
    ASSERT_OK(frames.status());
    const TrainOptions to = testing::quickTrainOptions(2, 400, 30, 8);
    auto forest = trainForest(trainingDataFromFrames(std::move(*frames), synth::classTable()), to);
    ASSERT_OK(forest.status());
    fs::create_directories(tmp_.file("models"));
    model_file_ = tmp_.file("models/tiny.forest");
    ASSERT_OK(saveForest(*forest, model_file_));

    server::ServerOptions options;
    options.listen_address = "127.0.0.1:0";
    options.metrics_address = "";
    options.model_dir = tmp_.file("models");
    options.map_dir = tmp_.file("maps");
    fs::create_directories(options.map_dir);
    auto server = server::Server::start(options);
    ASSERT_OK(server.status());
    server_ = std::move(*server);
    address_ = server_->address();
  }

  /// Runs `semmap ARGS` with stdout and stderr captured.
  RunResult run(const std::string& args) {
    return runCommand(std::string(SEMMAP_CLI_PATH) + " " + args);
  }
  /// Runs a shell command line with stdout and stderr captured.
  RunResult runCommand(const std::string& command) {
    const std::string out = tmp_.file("stdout.txt"), err = tmp_.file("stderr.txt");
    const std::string cmd = command + " > " + out + " 2> " + err;
    const int status = std::system(cmd.c_str());
    RunResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = readFile(out);
    r.err = readFile(err);
    return r;
  }
  std::string server() const { return "--server " + address_; }

  testing::TempDir tmp_;
  std::string data_dir_;
  std::string model_file_;
  std::unique_ptr<server::Server> server_;
  std::string address_;
};

#define EXPECT_EXIT_OK(r) \
  EXPECT_EQ((r).exit_code, 0) << "stdout:\n" << (r).out << "\nstderr:\n" << (r).err

TEST_F(CliRemoteTest, ModelsSessionsAndStats) {
  RunResult r = run("models " + server() + " --json");
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("\"name\": \"tiny\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"mug\""), std::string::npos) << r.out;

  r = run("sessions " + server() +
          " --create tiny --session s1 --stride 2 --voxel-size 0.04 --json");
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("\"label_stride\": 2"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"voxel_size_m\": 0.04"), std::string::npos) << r.out;
  // Taken ids are refused with the server's code.
  r = run("sessions " + server() + " --create tiny --session s1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("ALREADY_EXISTS"), std::string::npos) << r.err;
  // The clamping floor has a flag named after its proto field (issue 21),
  // and the server checks it: out of range is the server's INVALID_ARGUMENT.
  r = run("sessions " + server() +
          " --create tiny --session floor --log-belief-floor -5 --voxel-size-m 0.03 --json");
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("\"voxel_size_m\": 0.03"), std::string::npos) << r.out;
  r = run("sessions " + server() + " --create tiny --session low --log-belief-floor 5");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("INVALID_ARGUMENT"), std::string::npos) << r.err;

  r = run("sessions " + server());
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("s1"), std::string::npos) << r.out;

  r = run("stats " + server());
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("SERVING"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("CreateSession"), std::string::npos) << r.out;

  r = run("sessions " + server() + " --close s1");
  EXPECT_EXIT_OK(r);
  r = run("sessions " + server() + " --info s1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("NOT_FOUND"), std::string::npos) << r.err;
}

TEST_F(CliRemoteTest, UnreachableServerFailsQuicklyWithUnavailable) {
  // Port 1 on loopback: nothing listens there.
  const RunResult r = run("models --server 127.0.0.1:1 --deadline 1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("UNAVAILABLE"), std::string::npos) << r.err;
}

TEST_F(CliRemoteTest, StreamEvaluatesQueriesAndRoundTripsTheMap) {
  const std::string labels = tmp_.file("stream-labels");
  const std::string eval_json = tmp_.file("eval.json");
  RunResult r = run("stream " + server() + " --data " + data_dir_ +
                    " --model tiny --session demo --rate 0 --eval --quiet --eval-json " +
                    eval_json + " --save-labels " + labels);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("streamed 8 frames"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("8 fused"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mean w/o bg"), std::string::npos) << r.out;
  const std::string json = readFile(eval_json);
  EXPECT_NE(json.find("\"common_3d\""), std::string::npos) << json;
  std::size_t label_files = 0;
  for (const auto& e : fs::directory_iterator(labels))
    label_files += e.path().string().ends_with("-label.png");
  EXPECT_EQ(label_files, static_cast<std::size_t>(kFrames));

  r = run("sessions " + server() + " --info demo --json");
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("\"frames_fused\": 8"), std::string::npos) << r.out;
  // Lists are arrays, as in `models --json` (issue 21: a comma-joined string).
  EXPECT_NE(r.out.find("\"classes\": [\"" + synth::classTable().name(0) + "\", \""),
            std::string::npos)
      << r.out;

  // Streaming a second time into the same, existing session adds to it.
  r = run("stream " + server() + " --data " + data_dir_ +
          " --session demo --rate 0 --quiet --frames 0:1");
  EXPECT_EXIT_OK(r);
  r = run("sessions " + server() + " --info demo --json");
  EXPECT_NE(r.out.find("\"frames_fused\": 10"), std::string::npos) << r.out;

  // Back-projection with the frames' depth gives most pixels a belief.
  r = run("backproject " + server() + " --session demo --data " + data_dir_ +
          " --frames 0:2 --out " + tmp_.file("bp"));
  EXPECT_EXIT_OK(r);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, std::regex("([0-9.]+) % of pixels have a belief")))
      << r.out;
  EXPECT_GT(std::stod(m[1]), 30.0) << r.out;
  std::size_t map_labels = 0;
  for (const auto& e : fs::directory_iterator(tmp_.file("bp")))
    map_labels += e.path().string().ends_with("-map-label.png");
  EXPECT_EQ(map_labels, 3u);

  // Export, import as a new session: the same answers.
  const std::string smap = tmp_.file("demo.smap");
  r = run("export " + server() + " --session demo --format smap --out " + smap + " --chunk-kib 16");
  EXPECT_EXIT_OK(r);
  ASSERT_GT(fs::file_size(smap), 1000u);
  r = run("import " + server() + " --file " + smap + " --session copy");
  EXPECT_EXIT_OK(r);
  const std::string truth = " --truth " + data_dir_ + "/objects.csv";
  const RunResult a =
      run("query " + server() + " --session demo --class box --max 0 --json" + truth);
  const RunResult b =
      run("query " + server() + " --session copy --class box --max 0 --json" + truth);
  EXPECT_EXIT_OK(a);
  EXPECT_EXIT_OK(b);
  // The proto's field names (MapObject), not the CLI's own.
  for (const char* field : {"\"class_index\": ", "\"class_name\": \"box\"", "\"centroid_W\": [",
                            "\"box_W\": {\"min\": [", "\"voxel_count\": "}) {
    EXPECT_NE(a.out.find(field), std::string::npos) << field << " in " << a.out;
  }
  const auto objects = [](const std::string& s) { return s.substr(s.find("\"objects\"")); };
  EXPECT_EQ(objects(a.out), objects(b.out));
  // The forest was trained on these very frames, so the map finds a box
  // where a true box is (within a few voxels of 2 cm).
  double best_m = 1e9;
  const std::regex distance("\"truth\": \\{\"id\": \"[0-9]+\", \"distance_m\": ([0-9.e-]+)");
  for (auto it = std::sregex_iterator(a.out.begin(), a.out.end(), distance);
       it != std::sregex_iterator(); ++it) {
    best_m = std::min(best_m, std::stod((*it)[1]));
  }
  EXPECT_LT(best_m, 0.10) << a.out;

  // The other query kinds answer in their own form.
  r = run("query " + server() + " --session demo --box -5,-5,-5,5,5,5 --json");
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("\"histogram\": {\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"class_counts\": [{\"class_index\": 0, \"class_name\": \"" +
                       synth::classTable().name(0) + "\""),
            std::string::npos)
      << r.out;
  // The text forms (issue 21): the histogram in class-index order, and the
  // objects with their boxes, not only with --json.
  r = run("query " + server() + " --session demo --box -5,-5,-5,5,5,5");
  EXPECT_EXIT_OK(r);
  {
    std::size_t at = 0;
    for (int c = 0; c < synth::classTable().size(); ++c) {
      const std::regex line("\\n +" + std::to_string(c) + " " +
                            synth::classTable().name(static_cast<ClassId>(c)) + " +[0-9]+\\n");
      std::smatch found;
      const std::string rest = r.out.substr(at);
      ASSERT_TRUE(std::regex_search(rest, found, line)) << "class " << c << " in\n" << r.out;
      at += static_cast<std::size_t>(found.position(0)) + 1;
    }
  }
  r = run("query " + server() + " --session demo --class box --max 1");
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("box min .. max (m)"), std::string::npos) << r.out;
  EXPECT_TRUE(std::regex_search(r.out, std::regex("\\) \\.\\. \\((-| )[0-9]"))) << r.out;
  r = run("query " + server() + " --session nosuch --class mug");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("NOT_FOUND"), std::string::npos) << r.err;

  r = run("export " + server() + " --session demo --format png --out " + tmp_.file("top.png"));
  EXPECT_EXIT_OK(r);
  EXPECT_EQ(readFile(tmp_.file("top.png")).substr(1, 3), "PNG");

  // The OctoMap exports open in a program that links stock liboctomap alone
  // (issue 21: "ot" used to be the SemanticOcTree_v1 stock OctoMap refuses,
  // and "bt" was INVALID_ARGUMENT).
  for (const char* format : {"ot", "bt", "semantic-ot", "npz"}) {
    r = run("export " + server() + " --session demo --format " + format + " --out " +
            tmp_.file(std::string("demo.") + format));
    EXPECT_EXIT_OK(r);
  }
  r = runCommand(std::string(SEMMAP_STOCK_OCTOMAP_READER) + " --any " + tmp_.file("demo.ot") + " " +
                 tmp_.file("demo.bt"));
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("stock OctoMap read"), std::string::npos) << r.out;
  const std::string semantic_ot = readFile(tmp_.file("demo.semantic-ot"));
  const std::size_t id_line = semantic_ot.find("\nid SemanticOcTree");
  ASSERT_NE(id_line, std::string::npos);
  EXPECT_EQ(semantic_ot.substr(semantic_ot.find('\n', id_line + 1) - 3, 3), "_v2");
  r = run("export --help");
  EXPECT_NE(r.out.find("smap, ot, bt, semantic-ot, ply, npz, json, png"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("stock OctoMap refuses"), std::string::npos) << r.out;

  // Occupancy: the demo session has no free space, a full_ray_cast session
  // of the same frames has free cells, and both say their mode.
  r = run("occupancy " + server() + " --session demo --box -5,-5,-5,5,5,5 --json");
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("\"free_space_mode\": \"off\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"free\": 0,"), std::string::npos) << r.out;
  r = run("stream " + server() + " --data " + data_dir_ +
          " --model tiny --session occ --rate 0 --quiet --frames 0:3 --voxel-size 0.05 "
          "--free-space-mode full_ray_cast");
  EXPECT_EXIT_OK(r);
  r = run("occupancy " + server() + " --session occ --box -5,-5,-5,5,5,5 --json");
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("\"free_space_mode\": \"full_ray_cast\""), std::string::npos) << r.out;
  ASSERT_TRUE(std::regex_search(r.out, m, std::regex("\"free\": ([0-9]+)"))) << r.out;
  EXPECT_GT(std::stoull(m[1]), 1000u) << r.out;
  r = run("occupancy " + server() + " --session occ --point 40,40,40");
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.out.find("unknown"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("never crossed by a ray"), std::string::npos) << r.out;
  r = run("occupancy " + server() + " --session occ --ray-from 0,0,1");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  r = run("occupancy " + server() + " --session occ --ray-from 0,0,1 --ray-dir 0,0,0");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.err.find("INVALID_ARGUMENT"), std::string::npos) << r.err;
}

TEST_F(CliRemoteTest, RemoteLabellingWritesTheOfflineFiles) {
  RunResult r = run("label --server " + address_ + " --model tiny --data " + data_dir_ +
                    " --frames 0:2 --batch 2 --out " + tmp_.file("remote"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  r = run("label --model " + model_file_ + " --data " + data_dir_ + " --frames 0:2 --out " +
          tmp_.file("local"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  std::size_t compared = 0;
  for (const auto& e : fs::directory_iterator(tmp_.file("local"))) {
    const std::string name = e.path().filename().string();
    if (!name.ends_with("-label.png") && !name.ends_with(".prob")) continue;
    const std::string remote = tmp_.file("remote/" + name);
    ASSERT_TRUE(fs::exists(remote)) << remote;
    EXPECT_EQ(readFile(e.path().string()), readFile(remote)) << name;
    ++compared;
  }
  EXPECT_EQ(compared, 6u);  // 3 frames x (label png, prob)
}

// Issue 21: with stderr not a terminal (a pipe, a CI log), the long commands
// print whole progress lines at each tenth of the work, with rate and ETA,
// through the one shared reporter; --quiet silences them.
TEST_F(CliRemoteTest, ProgressShowsInLogsWhenStderrIsNoTerminal) {
  const std::regex eval_line(
      "eval: [1-7]/8 frames \\([0-9.]+ %\\), [0-9.e+-]+ frames/s, .* elapsed, ETA ");
  RunResult r = run("eval --model " + model_file_ + " --data " + data_dir_);
  EXPECT_EXIT_OK(r);
  EXPECT_TRUE(std::regex_search(r.err, eval_line)) << r.err;
  EXPECT_NE(r.err.find("eval: 8/8 frames (100.0 %)"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << "no terminal redraws in a log";

  r = run("label --model " + model_file_ + " --data " + data_dir_ + " --out " + tmp_.file("lab"));
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.err.find("label: 8/8 frames (100.0 %)"), std::string::npos) << r.err;

  r = run("train --data " + data_dir_ + " --out " + tmp_.file("t.forest") +
          " --trees 1 --pixels 200 --max-depth 6 --candidates 10 --min-support 5");
  EXPECT_EXIT_OK(r);
  EXPECT_TRUE(
      std::regex_search(r.err, std::regex("training: [0-9]+/[0-9]+ samples \\([0-9.]+ %\\), "
                                          "[0-9.e+-]+ samples/s, .* elapsed")))
      << r.err;

  // The two commands that fuse maps report the same way.
  r = run("map fuse --model " + model_file_ + " --data " + data_dir_ + " --out " +
          tmp_.file("fused.smap"));
  EXPECT_EXIT_OK(r);
  EXPECT_NE(r.err.find("map fuse: 8/8 frames (100.0 %)"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << "no terminal redraws in a log";

  r = run("eval3d --model " + model_file_ + " --data " + data_dir_);
  EXPECT_EXIT_OK(r);
  EXPECT_TRUE(std::regex_search(
      r.err, std::regex("eval3d: fusing: [1-7]/8 frames \\([0-9.]+ %\\), [0-9.e+-]+ frames/s")))
      << r.err;
  EXPECT_NE(r.err.find("eval3d: fusing: 8/8 frames (100.0 %)"), std::string::npos) << r.err;

  r = run("eval --model " + model_file_ + " --data " + data_dir_ + " --quiet");
  EXPECT_EXIT_OK(r);
  EXPECT_EQ(r.err.find("eval: "), std::string::npos) << r.err;
}

TEST_F(CliRemoteTest, TrainMakesTheModelFolderAndRefusesOneItCannotMake) {
  const std::string out = tmp_.file("new/models/t.forest");
  RunResult r =
      run("train --data " + data_dir_ + " --out " + out +
          " --trees 1 --pixels 200 --max-depth 4 --candidates 10 --min-support 5 --quiet");
  EXPECT_EXIT_OK(r);
  EXPECT_TRUE(std::filesystem::is_regular_file(out)) << r.err;
  // A folder under a regular file cannot be made: refused before training.
  r = run("train --data " + data_dir_ + " --out " + out + "/x.forest --trees 1 --quiet");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--out: cannot make the folder"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("training "), std::string::npos) << "refused only after training: " << r.err;
}

TEST_F(CliRemoteTest, LoadtestReportsThroughputLatencyAndMemory) {
  const std::string json = tmp_.file("load.json");
  const RunResult r =
      run("loadtest " + server() + " --sessions 2 --rate 20 --duration 1.5 --warmup 0.3 --data " +
          data_dir_ + " --preload 4 --batch 1 --batch-frames 2 --queries 5 --json " + json);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("errors: none"), std::string::npos) << r.out;
  const std::string j = readFile(json);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      j, m, std::regex("\"kind\": \"frame\", \"count\": ([0-9]+), \"ok\": ([0-9]+)")))
      << j;
  // 2 streams x 20 Hz x 1.5 s = 60 frames when the server keeps up. This
  // test checks the report, not the rate (rates are bench/ and loadtest
  // figures): a machine loaded by parallel builds was seen to fuse only 10,
  // so it asks for at least two frames per stream.
  EXPECT_GE(std::stoi(m[2]), 4) << j;
  EXPECT_EQ(m[1], m[2]);
  EXPECT_NE(j.find("\"kind\": \"batch call\""), std::string::npos) << j;
  EXPECT_NE(j.find("\"kind\": \"query\""), std::string::npos) << j;
  ASSERT_TRUE(std::regex_search(j, m, std::regex("\"max_session_memory_bytes\": ([0-9]+)"))) << j;
  EXPECT_GT(std::stoll(m[1]), 0) << j;
  // The load test closes its sessions.
  const RunResult s = run("sessions " + server() + " --json");
  EXPECT_NE(s.out.find("{\"sessions\": []}"), std::string::npos) << s.out;
}

TEST_F(CliRemoteTest, LoadtestRefusesNonLoopbackAndUnboundedRuns) {
  RunResult r = run("loadtest --server 10.1.2.3:50051 --duration 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("non-loopback"), std::string::npos) << r.err;
  r = run("loadtest " + server() + " --duration 100000");
  EXPECT_EQ(r.exit_code, 2);
  r = run("loadtest " + server() + " --sessions 1000");
  EXPECT_EQ(r.exit_code, 2);
}

// Every map option is a flag named after its v1::MapOptions field; the old
// spellings stay aliases; an absent flag leaves the field unset.
TEST(RemoteCliHelpers, MapOptionFlagsAreTheProtoFields) {
  ArgParser p("semmap test", "map options");
  cli::addMapOptionFlags(p);
  ASSERT_OK(p.parse({"--voxel-size-m",          "0.03",    "--min-range-m",      "0.3",
                     "--max-range-m",           "2",       "--pixel-stride",     "2",
                     "--update-rule",           "thesis",  "--observation-mode", "independent",
                     "--log-belief-floor",      "-7",      "--evidence-cap",     "4",
                     "--voxel-prior",           "uniform", "--free-space-mode",  "full_ray_cast",
                     "--full-ray-pixel-stride", "3"}));
  auto m = cli::mapOptionsFromArgs(p);
  ASSERT_OK(m.status());
  EXPECT_DOUBLE_EQ(m->voxel_size_m(), 0.03);
  EXPECT_DOUBLE_EQ(m->min_range_m(), 0.3);
  EXPECT_DOUBLE_EQ(m->max_range_m(), 2.0);
  EXPECT_EQ(m->pixel_stride(), 2u);
  // Enumerations as the proto's enums, not the deprecated strings.
  EXPECT_EQ(m->update_rule_value(), v1::UPDATE_RULE_THESIS);
  EXPECT_EQ(m->observation_mode_value(), v1::OBSERVATION_MODE_INDEPENDENT);
  EXPECT_FALSE(m->has_update_rule());
  EXPECT_DOUBLE_EQ(m->log_belief_floor(), -7.0);
  EXPECT_EQ(m->evidence_cap(), 4u);
  EXPECT_EQ(m->voxel_prior_value(), v1::VOXEL_PRIOR_UNIFORM);
  EXPECT_TRUE(m->free_space());
  EXPECT_EQ(m->free_space_mode_value(), v1::FREE_SPACE_FULL_RAY_CAST);
  EXPECT_EQ(m->full_ray_pixel_stride(), 3u);
  // Every field of the message has its flag (a new field needs one too);
  // an enum X_value shares the flag of its deprecated string X.
  const auto* descriptor = v1::MapOptions::descriptor();
  for (int i = 0; i < descriptor->field_count(); ++i) {
    std::string flag = descriptor->field(i)->name();
    if (flag.ends_with("_value")) flag.resize(flag.size() - 6);
    std::replace(flag.begin(), flag.end(), '_', '-');
    const std::string help = p.helpText();
    const bool declared = help.find("\n  --" + flag + " ") != std::string::npos ||
                          help.find("\n  --" + flag + "\n") != std::string::npos;
    EXPECT_TRUE(declared) << flag << " in\n" << help;
  }
  ASSERT_OK(p.parse({"--voxel-size", "0.05", "--max-range", "3", "--observation", "average"}));
  m = cli::mapOptionsFromArgs(p);
  ASSERT_OK(m.status());
  EXPECT_DOUBLE_EQ(m->voxel_size_m(), 0.05);
  EXPECT_DOUBLE_EQ(m->max_range_m(), 3.0);
  EXPECT_EQ(m->observation_mode_value(), v1::OBSERVATION_MODE_AVERAGE);
  EXPECT_FALSE(m->has_log_belief_floor());
  EXPECT_FALSE(m->has_free_space());
  // The engine's old name for observation_mode is an alias too.
  ASSERT_OK(p.parse({"--observation-model", "independent"}));
  m = cli::mapOptionsFromArgs(p);
  ASSERT_OK(m.status());
  EXPECT_EQ(m->observation_mode_value(), v1::OBSERVATION_MODE_INDEPENDENT);
}

TEST(RemoteCliHelpers, LoopbackAddresses) {
  for (const char* a : {"127.0.0.1:50051", "localhost:1", "[::1]:5", "127.3.2.1:9",
                        "ipv4:127.0.0.1:5", "dns:///localhost:50051", "unix:/tmp/semmap.sock"}) {
    EXPECT_TRUE(cli::isLoopbackAddress(a)) << a;
  }
  for (const char* a : {"10.0.0.1:50051", "0.0.0.0:50051", "example.com:50051", "128.0.0.1:5",
                        "127.0.0.256:5", "[2001:db8::1]:5", "127.0.0.1.evil.com:5", ""}) {
    EXPECT_FALSE(cli::isLoopbackAddress(a)) << a;
  }
}

TEST(RemoteCliHelpers, Quantiles) {
  std::vector<double> v = {5, 1, 4, 2, 3};
  EXPECT_DOUBLE_EQ(cli::quantile(v, 0.5), 3);
  EXPECT_DOUBLE_EQ(cli::quantile(v, 0.0), 1);
  EXPECT_DOUBLE_EQ(cli::quantile(v, 1.0), 5);
  EXPECT_DOUBLE_EQ(cli::quantile(v, 0.25), 2);
  std::vector<double> empty;
  EXPECT_TRUE(std::isnan(cli::quantile(empty, 0.5)));

  v1::LatencyHistogram h;
  for (double b : {1.0, 10.0, 100.0}) h.add_upper_bounds_ms(b);
  for (int n : {50, 45, 4, 1}) h.add_counts(static_cast<std::uint64_t>(n));
  h.set_count(100);
  EXPECT_DOUBLE_EQ(cli::histogramQuantile(h, 0.5), 1.0);
  EXPECT_DOUBLE_EQ(cli::histogramQuantile(h, 0.95), 10.0);
  EXPECT_DOUBLE_EQ(cli::histogramQuantile(h, 0.99), 100.0);
  EXPECT_TRUE(std::isinf(cli::histogramQuantile(h, 1.0)));
}

TEST(RemoteCliHelpers, ParsesFormsAndEncodings) {
  EXPECT_EQ(*cli::parseLabellingForm("quantised"), v1::LABELLING_QUANTISED);
  EXPECT_FALSE(cli::parseLabellingForm("jpeg").isOk());
  EXPECT_EQ(cli::parseFrameEncoding("png")->depth, v1::DepthImage::PNG_U16);
  EXPECT_FALSE(cli::parseFrameEncoding("bmp").isOk());
  EXPECT_FALSE(cli::parseVec3("1,2", "--at").isOk());
  EXPECT_DOUBLE_EQ((*cli::parseVec3("1, 2.5, -3", "--at")).y(), 2.5);
}

}  // namespace
}  // namespace semmap
