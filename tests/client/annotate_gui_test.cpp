// The interactive annotation window under a virtual X server, driven by
// real X input events (xdotool through XTEST: pointer moves, button
// presses and key presses arrive at the window like a user's), not by
// calling the callbacks and not through an offscreen Qt platform. Checks
// the operations the window recorded and saved, the labels it wrote, and
// keeps a screenshot (annotate_gui_screenshot.png in the test's build
// folder). Skips when Xvfb or xdotool is missing (scripts/install-deps.sh
// installs them).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "semmap/annotate/operation_script.h"
#include "semmap/datasets/frame_source.h"
#include "semmap/synth/sequence.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

namespace fs = std::filesystem;

bool onPath(const std::string& tool) {
  return std::system(("command -v " + tool + " > /dev/null 2>&1").c_str()) == 0;
}

std::string run(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) out += buf;
  pclose(p);
  return out;
}

/// Starts a program (argv) with extra environment, stdout/stderr to `log`.
pid_t spawn(const std::vector<std::string>& argv, const std::string& display,
            const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (!display.empty()) setenv("DISPLAY", display.c_str(), 1);
    setenv("QT_QPA_PLATFORM", "xcb", 1);
    FILE* f = std::fopen(log.c_str(), "w");
    if (f) {
      dup2(fileno(f), 1);
      dup2(fileno(f), 2);
    }
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }
  return pid;
}

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool waitFor(const std::function<bool()>& cond, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return cond();
}

/// An XWD dump (xwd -root) of a 24/32-bit TrueColor screen as a BGR image.
cv::Mat readXwd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::istreambuf_iterator<char> begin(in), end;
  const std::vector<unsigned char> d(begin, end);
  if (d.size() < 100) return {};
  auto be = [&](std::size_t off) {
    return (std::uint32_t(d[off]) << 24) | (std::uint32_t(d[off + 1]) << 16) |
           (std::uint32_t(d[off + 2]) << 8) | d[off + 3];
  };
  const std::uint32_t header = be(0), width = be(16), height = be(20), bpp = be(44),
                      bytes_per_line = be(48), ncolors = be(76), byte_order = be(28);
  // Pixels are bits_per_pixel / 8 bytes (Xvfb's 24-bit screen packs 3),
  // rows bytes_per_line apart.
  const std::uint32_t bytes_pp = bpp / 8;
  if (bytes_pp < 3 || bytes_pp > 4) return {};
  const std::size_t start = header + ncolors * 12;
  if (d.size() < start + std::size_t(bytes_per_line) * height) return {};
  cv::Mat img(int(height), int(width), CV_8UC3);
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; ++x) {
      const unsigned char* p = &d[start + y * bytes_per_line + x * bytes_pp];
      // LSBFirst (0): B G R [X] in memory.
      img.at<cv::Vec3b>(int(y), int(x)) =
          byte_order == 0 ? cv::Vec3b(p[0], p[1], p[2])
                          : cv::Vec3b(p[bytes_pp - 1], p[bytes_pp - 2], p[bytes_pp - 3]);
    }
  return img;
}

TEST(AnnotateGui, RealClicksAndKeysRecordOperationsAndWriteLabels) {
  if (!onPath("Xvfb") || !onPath("xdotool") || !onPath("xwd"))
    GTEST_SKIP() << "Xvfb, xdotool or xwd missing (scripts/install-deps.sh installs them)";
  ASSERT_TRUE(fs::exists(SEMMAP_ANNOTATE_GUI)) << SEMMAP_ANNOTATE_GUI;
  testing::TempDir tmp;

  // A small synthetic sequence and where a user would click: an object's
  // middle and the table top, on frame 0.
  synth::SequenceOptions so;
  so.width_px = 320;
  so.height_px = 240;
  so.scene.num_objects = 2;
  so.trajectory.num_frames = 8;
  so.trajectory.arc_deg = 60.0;
  auto seq = synth::makeSequence(so, 3);
  ASSERT_TRUE(seq.isOk());
  const std::string data = tmp.file("seq");
  ASSERT_TRUE(synth::writeSequence(*seq, data).isOk());
  auto f0 = seq->render(0);
  ASSERT_TRUE(f0.isOk());
  const synth::SceneObject& obj = seq->scene.objects.front();
  cv::Mat mask = (f0->instances == obj.instance_id) & (f0->depth_m > 0), dist;
  ASSERT_GT(cv::countNonZero(mask), 50);
  cv::distanceTransform(mask, dist, cv::DIST_L2, 3);
  cv::Point object_px;
  cv::minMaxLoc(dist, nullptr, nullptr, nullptr, &object_px);
  cv::Mat table(f0->depth_m.size(), CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < f0->height(); ++v)
    for (int u = 0; u < f0->width(); ++u) {
      const float d = f0->depth_m.at<float>(v, u);
      if (!(d > 0.0f) || f0->labels.at<std::uint16_t>(v, u) != 0) continue;
      const Eigen::Vector3d p = *f0->T_W_C * f0->camera.backProject(u, v, d);
      if (std::abs(p.z() - seq->scene.table.top_z_m) < 0.005) table.at<std::uint8_t>(v, u) = 255;
    }
  cv::distanceTransform(table, dist, cv::DIST_L2, 3);
  cv::Point table_px;
  cv::minMaxLoc(dist, nullptr, nullptr, nullptr, &table_px);

  // A display number nobody uses (no socket, no lock file), then wait for
  // the server's socket. The waits below are liveness bounds, not timings:
  // each ends as soon as its condition holds. They are generous because a
  // cold start on a busy CI machine (Qt and OpenCV's libraries read from a
  // cold page cache while another test scans dpkg's file lists) once took
  // over 30 s to open the window.
  int number = 90 + static_cast<int>(getpid() % 100);
  while (fs::exists("/tmp/.X11-unix/X" + std::to_string(number)) ||
         fs::exists("/tmp/.X" + std::to_string(number) + "-lock"))
    ++number;
  const std::string display = ":" + std::to_string(number);
  const pid_t xvfb = spawn({"Xvfb", display, "-screen", "0", "640x480x24", "-nolisten", "tcp"}, "",
                           tmp.file("xvfb.log"));
  struct Killer {
    pid_t pid;
    ~Killer() {
      if (pid > 0) {
        kill(pid, SIGTERM);
        waitpid(pid, nullptr, 0);
      }
    }
  } kill_xvfb{xvfb};
  ASSERT_TRUE(waitFor([&] { return fs::exists("/tmp/.X11-unix/X" + std::to_string(number)); }, 60))
      << readFile(tmp.file("xvfb.log"));

  const std::string ops = tmp.file("ops.json"), out = tmp.file("labels"), log = tmp.file("gui.log");
  const pid_t gui =
      spawn({SEMMAP_CLI, "annotate", "--interactive", "--data", data, "--save", ops, "--out", out},
            display, log);
  Killer kill_gui{gui};
  const std::string env = "DISPLAY=" + display + " ";
  const auto started = std::chrono::steady_clock::now();
  std::string window;
  ASSERT_TRUE(waitFor(
      [&] {
        window = run(env + "xdotool search --name 'semmap annotate' 2>/dev/null | head -1");
        return !window.empty() || waitpid(gui, nullptr, WNOHANG) == gui;
      },
      180))
      << readFile(log);
  ASSERT_FALSE(window.empty()) << "the window did not open:\n" << readFile(log);
  window.erase(window.find_last_not_of("\n ") + 1);
  ASSERT_TRUE(waitFor([&] { return readFile(log).find("window ready") != std::string::npos; }, 60));
  std::printf("the window opened after %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  // Where the image sits on the screen: the window's origin (no window
  // manager, and WINDOW_GUI_NORMAL has no toolbar above the image).
  const std::string geometry = run(env + "xdotool getwindowgeometry --shell " + window);
  int wx = 0, wy = 0;
  std::sscanf(geometry.c_str() + geometry.find("X="), "X=%d", &wx);
  std::sscanf(geometry.c_str() + geometry.find("Y="), "Y=%d", &wy);
  auto xdo = [&](const std::string& args) {
    ASSERT_EQ(std::system((env + "xdotool " + args).c_str()), 0) << args;
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
  };
  // Each key and click waits until the window reports it consumed it
  // ("key K" / "op N" lines), so a loaded machine cannot reorder them.
  auto count = [&](const std::string& prefix) {
    // Built with append: GCC 12 reports a false -Wrestrict on "\n" + string.
    std::string text = "\n";
    text.append(readFile(log));
    std::string needle = "\n";
    needle.append(prefix);
    std::size_t n = 0;
    for (std::size_t at = text.find(needle); at != std::string::npos;
         at = text.find(needle, at + 1))
      ++n;
    return n;
  };
  auto press = [&](const std::string& keys) {
    for (const char k : keys) {
      const std::size_t before = count("key ");
      xdo(std::string("key ") + k);
      ASSERT_TRUE(waitFor([&] { return count("key ") > before; }, 60))
          << "key " << k << " not taken:\n"
          << readFile(log);
    }
  };
  auto clickAt = [&](cv::Point p) {
    const std::size_t before = count("op ");
    xdo("mousemove " + std::to_string(wx + p.x) + " " + std::to_string(wy + p.y) + " click 1");
    ASSERT_TRUE(waitFor([&] { return count("op ") > before; }, 60)) << "click not applied:\n"
                                                                    << readFile(log);
  };
  xdo("windowfocus --sync " + window);
  // Extract the table plane (key 2), depth-grow the object (key 4), give
  // it the class (c until the object's class, then a), add a stray
  // foreground pixel and undo it, then save (s) and quit (q).
  press("2");
  clickAt(table_px);
  press("4f");
  clickAt(object_px);
  for (int c = 1; c < obj.class_id; ++c) press("c");
  press("a5");
  clickAt({2, 2});
  press("us");
  ASSERT_TRUE(waitFor([&] { return readFile(log).find("wrote ") != std::string::npos; }, 60))
      << readFile(log);
  // Screenshot of the whole screen with the window on it.
  const std::string shot = tmp.file("shot.xwd");
  ASSERT_EQ(std::system((env + "xwd -root -silent -out " + shot).c_str()), 0);
  const cv::Mat screen = readXwd(shot);
  ASSERT_FALSE(screen.empty());
  cv::imwrite(SEMMAP_SCREENSHOT, screen);
  xdo("key q");
  int status = 0;
  ASSERT_TRUE(waitFor([&] { return waitpid(gui, &status, WNOHANG) == gui; }, 60)) << readFile(log);
  kill_gui.pid = 0;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << readFile(log);

  // The recorded operations: plane at the table click, grow at the object
  // click, the class; the undone pixel is gone.
  auto script = annotate::readOperationScript(ops, &synth::classTable());
  ASSERT_TRUE(script.isOk()) << script.status().toString() << "\n" << readFile(log);
  ASSERT_EQ(script->operations.size(), 3u) << readFile(ops);
  EXPECT_EQ(script->operations[0].tool, annotate::Tool::kExtractPlane);
  EXPECT_EQ(script->operations[0].seed_px, Eigen::Vector2i(table_px.x, table_px.y));
  EXPECT_EQ(script->operations[1].tool, annotate::Tool::kDepthGrow);
  EXPECT_EQ(script->operations[1].target, annotate::Target::kForeground);
  EXPECT_EQ(script->operations[1].seed_px, Eigen::Vector2i(object_px.x, object_px.y));
  EXPECT_EQ(script->operations[2].tool, annotate::Tool::kAssignClass);
  EXPECT_EQ(script->operations[2].class_id, obj.class_id);

  // The labels it wrote: the object carries its class on frame 0 and on
  // the others (propagated), where the ground truth has it.
  DatasetOptions o;
  o.labels_dir = out;
  auto back = openDataset(data, o);
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  for (std::size_t i : {std::size_t{0}, std::size_t{7}}) {
    auto f = (*back)->read(i);
    ASSERT_TRUE(f.isOk());
    auto truth = seq->render(i);
    ASSERT_TRUE(truth.isOk());
    const cv::Mat t = truth->instances == obj.instance_id;
    const cv::Mat a = f->labels == obj.class_id;
    const double inter = cv::countNonZero(t & a), uni = cv::countNonZero(t | a);
    // The window keeps the thesis defaults (25 px normal blocks at 320x240,
    // ±5 cm depth): a rough but clearly propagated object.
    EXPECT_GT(inter / uni, 0.4) << "frame " << i;
  }
  // The screenshot shows the window: the object tinted with its class
  // colour (the class colour's strongest channel is the pixel's too).
  const auto rgb = synth::classTable().color(obj.class_id);
  const cv::Vec3b at = screen.at<cv::Vec3b>(wy + object_px.y, wx + object_px.x);
  const int class_max = int(std::max_element(rgb.begin(), rgb.end()) - rgb.begin());  // R G B
  const int pixel_max = 2 - int(std::max_element(&at[0], &at[0] + 3) - &at[0]);       // B G R
  EXPECT_EQ(pixel_max, class_max) << "screenshot pixel (BGR) " << at << " vs class colour "
                                  << int(rgb[0]) << "," << int(rgb[1]) << "," << int(rgb[2]);
}

}  // namespace
}  // namespace semmap
