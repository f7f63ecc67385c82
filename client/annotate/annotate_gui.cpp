// semmap-annotate-gui: the interactive annotation window (SPEC §7), started
// by `semmap annotate --interactive`. The only program that links OpenCV
// HighGUI (and through it Qt5); the CLI, the server and the runtime image
// do not.
//
// The window (created with WINDOW_GUI_NORMAL | WINDOW_AUTOSIZE, so the
// image sits at the window's origin 1:1 and a click's coordinates are the
// image's) shows the current frame in the depth grid (colour read through
// the colour offset) with the annotation over it, and below it a strip of
// other frames with the operations re-applied, then a status line.
//
// Keys: 1 rectangle (two clicks), 2 extract plane, 3 colour grow, 4 depth
// grow, 5 pixel; f / b foreground / background target; c next class,
// a assign the class to the foreground (all frames); + / - double / halve
// the thresholds; n / p next / previous frame; u undo, r redo; s save the
// operations (--save) and write the labels (--out); q or Esc quit.
#include <atomic>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>

#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include "cli/annotate_cli.h"
#include "cli/cli_util.h"
#include "semmap/annotate/batch.h"

namespace semmap::cli {
namespace {

constexpr const char* kWindow = "semmap annotate";
constexpr int kStripFrames = 4;
constexpr int kStatusPx = 22;

struct Click {
  int x = 0, y = 0;
};

std::mutex g_mu;
std::deque<Click> g_clicks;

void onMouse(int event, int x, int y, int, void*) {
  // Callbacks only queue; the main loop does the work.
  if (event != cv::EVENT_LBUTTONDOWN) return;
  std::lock_guard<std::mutex> lock(g_mu);
  g_clicks.push_back({x, y});
}

class Session {
 public:
  Session(AnnotateSetup setup, std::unique_ptr<annotate::Annotator> annotator, std::string save,
          std::string out)
      : setup_(std::move(setup)),
        annotator_(std::move(annotator)),
        save_(std::move(save)),
        out_(std::move(out)) {
    ops_ = setup_.script.operations;
    class_id_ = setup_.classes.size() > 1 ? 1 : 0;
  }

  Status start() {
    SEMMAP_RETURN_IF_ERROR(annotator_->setOperations(ops_));
    return refresh();
  }

  const RgbdFrame* frame(std::size_t index) {
    auto it = frames_.find(index);
    if (it != frames_.end()) return &it->second;
    auto f = setup_.source->read(index);
    if (!f.isOk()) {
      status_ = f.status().toString();
      return nullptr;
    }
    return &frames_.emplace(index, std::move(*f)).first->second;
  }

  std::vector<std::size_t> stripFrames() const {
    std::vector<std::size_t> out;
    const std::size_t n = setup_.source->size();
    for (int k = 1; k <= kStripFrames && n > 1; ++k) {
      const std::size_t i = (current_ + k * std::max<std::size_t>(1, n / (kStripFrames + 1))) % n;
      if (i != current_) out.push_back(i);
    }
    return out;
  }

  Status refresh() {
    views_.clear();
    std::vector<std::size_t> shown{current_};
    for (std::size_t i : stripFrames()) shown.push_back(i);
    for (std::size_t i : shown) {
      const RgbdFrame* f = frame(i);
      if (!f) continue;
      SEMMAP_ASSIGN_OR_RETURN(annotate::FrameAnnotation a, annotator_->annotate(*f, i));
      views_.emplace(i, std::move(a));
    }
    return okStatus();
  }

  /// Colour in the depth grid, the annotation blended over it.
  cv::Mat render(std::size_t index) {
    const RgbdFrame* f = frame(index);
    if (!f) return cv::Mat(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
    const Eigen::Vector2i off = setup_.options.color_offset_px;
    cv::Mat bgr(f->height(), f->width(), CV_8UC3, cv::Scalar(0, 0, 0));
    for (int v = 0; v < f->height(); ++v)
      for (int u = 0; u < f->width(); ++u) {
        const int cu = u + off.x(), cv_ = v + off.y();
        if (cu < 0 || cv_ < 0 || cu >= f->color.cols || cv_ >= f->color.rows) continue;
        const cv::Vec3b rgb = f->color.at<cv::Vec3b>(cv_, cu);
        bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(rgb[2], rgb[1], rgb[0]);
      }
    const auto it = views_.find(index);
    if (it == views_.end()) return bgr;
    const annotate::LabelState& s = it->second.state;
    for (int v = 0; v < f->height(); ++v)
      for (int u = 0; u < f->width(); ++u) {
        cv::Vec3b& px = bgr.at<cv::Vec3b>(v, u);
        const std::uint16_t l = it->second.labels.at<std::uint16_t>(v, u);
        const std::uint16_t w = s.labels.empty() ? l : s.labels.at<std::uint16_t>(v, u);
        if (w == annotate::kForegroundMark) {
          px = cv::Vec3b(px[0] / 2, 128 + px[1] / 2, px[2] / 2);  // green: foreground
        } else if (l != kIgnoreLabel && l != 0 && l < setup_.classes.size()) {
          const auto c = setup_.classes.color(l);
          px = cv::Vec3b((px[0] + c[2]) / 2, (px[1] + c[1]) / 2, (px[2] + c[0]) / 2);
        } else if (l == 0 && w != annotate::kUnset) {
          px = cv::Vec3b(px[0] / 3, px[1] / 3, px[2] / 3);  // background: dark
        }
      }
    return bgr;
  }

  cv::Mat canvas() {
    const cv::Mat main = render(current_);
    const int W = main.cols, H = main.rows;
    const int sw = W / kStripFrames, sh = H / kStripFrames;
    cv::Mat out(H + sh + kStatusPx, W, CV_8UC3, cv::Scalar(30, 30, 30));
    main.copyTo(out(cv::Rect(0, 0, W, H)));
    if (pending_corner_) {
      cv::circle(out, cv::Point(pending_corner_->x(), pending_corner_->y()), 3,
                 cv::Scalar(0, 255, 255), 1);
    }
    int k = 0;
    for (std::size_t i : stripFrames()) {
      cv::Mat small;
      cv::resize(render(i), small, cv::Size(sw, sh), 0, 0, cv::INTER_AREA);
      small.copyTo(out(cv::Rect(k * sw, H, sw, sh)));
      cv::putText(out, std::to_string(i), cv::Point(k * sw + 3, H + 12), cv::FONT_HERSHEY_PLAIN,
                  0.8, cv::Scalar(255, 255, 255), 1);
      ++k;
    }
    const std::string line =
        "frame " + std::to_string(current_) + "  tool " + std::string(annotate::toString(tool_)) +
        " " + std::string(annotate::toString(target_)) + "  class " +
        setup_.classes.name(class_id_) + "  ops " + std::to_string(ops_.size()) + "  " + status_;
    cv::putText(out, line, cv::Point(4, H + sh + 15), cv::FONT_HERSHEY_PLAIN, 0.9,
                cv::Scalar(230, 230, 230), 1);
    return out;
  }

  void push(annotate::Operation op) {
    std::vector<annotate::Operation> next = ops_;
    next.push_back(op);
    if (const Status s = annotator_->setOperations(next); !s.isOk()) {
      status_ = s.message();
      std::fprintf(stderr, "annotate: %s\n", s.toString().c_str());
      return;
    }
    ops_ = std::move(next);
    redo_.clear();
    std::printf("op %zu: %s on frame %zu at (%d, %d)\n", ops_.size() - 1,
                std::string(annotate::toString(op.tool)).c_str(), op.image, op.seed_px.x(),
                op.seed_px.y());
    std::fflush(stdout);
    status_.clear();
    (void)refresh();
  }

  void setOps(std::vector<annotate::Operation> ops) {
    if (const Status s = annotator_->setOperations(ops); !s.isOk()) {
      status_ = s.message();
      return;
    }
    ops_ = std::move(ops);
    (void)refresh();
  }

  void click(const Click& c) {
    const RgbdFrame* f = frame(current_);
    if (!f || c.x < 0 || c.y < 0 || c.x >= f->width() || c.y >= f->height()) return;  // the strip
    annotate::Operation op = templ_;
    op.image = current_;
    op.tool = tool_;
    op.target = target_;
    op.seed_px = {c.x, c.y};
    if (tool_ == annotate::Tool::kRectangle) {
      if (!pending_corner_) {
        pending_corner_ = Eigen::Vector2i(c.x, c.y);
        return;
      }
      op.seed_px = *pending_corner_;
      op.corner_px = {c.x, c.y};
      pending_corner_.reset();
    }
    push(op);
  }

  Status save() {
    annotate::OperationScript script = setup_.script;
    script.operations = ops_;
    script.propagation = setup_.options.propagation;
    script.color_offset_px = setup_.options.color_offset_px;
    {
      std::ofstream f(save_ + ".tmp", std::ios::trunc);
      f << annotate::operationScriptToJson(script, setup_.classes);
      if (!f) return internalError("cannot write " + save_);
    }
    std::error_code ec;
    std::filesystem::rename(save_ + ".tmp", save_, ec);
    if (ec) return internalError("cannot write " + save_ + ": " + ec.message());
    std::printf("saved %zu operations to %s\n", ops_.size(), save_.c_str());
    if (!out_.empty()) {
      annotate::BatchOptions bo;
      bo.overwrite = true;
      SEMMAP_ASSIGN_OR_RETURN(const annotate::BatchSummary s,
                              annotate::annotateSequence(*annotator_, out_, bo));
      std::printf("wrote %zu frames to %s in %.1f s\n", s.frames, out_.c_str(), s.seconds);
    }
    std::fflush(stdout);
    status_ = "saved";
    return okStatus();
  }

  /// false = quit.
  bool key(int k) {
    // One line per key taken, so a driver (the GUI test, a recorded session)
    // can tell when the window has consumed it: events that arrive while an
    // operation runs would otherwise be dispatched together, and a click
    // queued behind a key could be applied before it.
    if (k >= 32 && k < 127) std::printf("key %c\n", static_cast<char>(k));
    std::fflush(stdout);
    const std::size_t n = setup_.source->size();
    switch (k) {
      case '1':
        tool_ = annotate::Tool::kRectangle;
        break;
      case '2':
        tool_ = annotate::Tool::kExtractPlane;
        target_ = annotate::Target::kBackground;
        break;
      case '3':
        tool_ = annotate::Tool::kColorGrow;
        break;
      case '4':
        tool_ = annotate::Tool::kDepthGrow;
        break;
      case '5':
        tool_ = annotate::Tool::kPixel;
        break;
      case 'f':
        target_ = annotate::Target::kForeground;
        break;
      case 'b':
        target_ = annotate::Target::kBackground;
        break;
      case 'c':
        class_id_ = static_cast<ClassId>((class_id_ + 1) % setup_.classes.size());
        break;
      case 'a': {
        annotate::Operation op;
        op.image = current_;
        op.tool = annotate::Tool::kAssignClass;
        op.class_id = class_id_;
        push(op);
        break;
      }
      case '+':
      case '-': {
        const float s = k == '+' ? 2.0f : 0.5f;
        for (float& t : templ_.color_low) t = std::min(255.0f, t * s);
        for (float& t : templ_.color_high) t = std::min(255.0f, t * s);
        templ_.depth_low_m *= s;
        templ_.depth_high_m *= s;
        templ_.plane_distance_m = std::min(10.0f, templ_.plane_distance_m * s);
        break;
      }
      case 'n':
        current_ = (current_ + 1) % n;
        (void)refresh();
        break;
      case 'p':
        current_ = (current_ + n - 1) % n;
        (void)refresh();
        break;
      case 'u':
        if (!ops_.empty()) {
          std::vector<annotate::Operation> ops = ops_;
          redo_.push_back(ops.back());
          ops.pop_back();
          setOps(std::move(ops));
        }
        break;
      case 'r':
        if (!redo_.empty()) {
          std::vector<annotate::Operation> ops = ops_;
          ops.push_back(redo_.back());
          redo_.pop_back();
          setOps(std::move(ops));
        }
        break;
      case 's':
        if (const Status s = save(); !s.isOk()) {
          status_ = s.message();
          std::fprintf(stderr, "annotate: %s\n", s.toString().c_str());
        }
        break;
      case 'q':
      case 27:
        return false;
      default:
        break;
    }
    return true;
  }

 private:
  AnnotateSetup setup_;
  std::unique_ptr<annotate::Annotator> annotator_;
  std::string save_, out_;
  std::vector<annotate::Operation> ops_, redo_;
  std::map<std::size_t, RgbdFrame> frames_;
  std::map<std::size_t, annotate::FrameAnnotation> views_;
  std::size_t current_ = 0;
  annotate::Tool tool_ = annotate::Tool::kDepthGrow;
  annotate::Target target_ = annotate::Target::kForeground;
  ClassId class_id_ = 0;
  annotate::Operation templ_;
  std::optional<Eigen::Vector2i> pending_corner_;
  std::string status_;
};

int run(const std::vector<std::string>& args) {
  ArgParser p("semmap annotate --interactive",
              "The annotation window (SPEC §7): keys 1-5 pick a tool, f/b the target, c the "
              "class, a assigns it; click to apply; u/r undo/redo; n/p change frame; s saves.");
  addAnnotateOptions(p);
  p.option("save", "FILE",
           "where s writes the recorded operations (default: --ops, else ops.json)");
  p.option("out", "DIR", "where s writes the labels (optional)");
  p.option("start", "N", "frame shown first", "0");
  if (const int rc = parseOrExit(p, args); rc >= 0) return rc;
  auto setup = openAnnotateSetup(p, false);
  if (!setup.isOk()) return reportError("annotate", setup.status());
  auto annotator = annotate::Annotator::create(*setup->source, setup->classes, setup->options);
  if (!annotator.isOk()) return reportError("annotate", annotator.status());
  const std::string save = p.has("save") ? p.get("save") : p.has("ops") ? p.get("ops") : "ops.json";
  Session session(std::move(*setup), std::move(*annotator), save, p.get("out"));
  if (const Status s = session.start(); !s.isOk()) return reportError("annotate", s);
  cv::namedWindow(kWindow, cv::WINDOW_GUI_NORMAL | cv::WINDOW_AUTOSIZE);
  cv::setMouseCallback(kWindow, onMouse);
  std::printf("window ready\n");
  std::fflush(stdout);
  for (;;) {
    cv::imshow(kWindow, session.canvas());
    const int k = cv::waitKey(30);
    std::deque<Click> clicks;
    {
      std::lock_guard<std::mutex> lock(g_mu);
      clicks.swap(g_clicks);
    }
    for (const Click& c : clicks) session.click(c);
    if (k >= 0 && !session.key(k & 0xFF)) break;
  }
  cv::destroyAllWindows();
  return kExitOk;
}

}  // namespace
}  // namespace semmap::cli

int main(int argc, char** argv) {
  try {
    return semmap::cli::run(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semmap annotate: unexpected error: %s\n", e.what());
    return semmap::cli::kExitFailure;
  }
}
