// The annotation tools on hand-built images, the seed projection of eq.
// 4.11 against the geometry, and operation files.
#include <cmath>

#include <gtest/gtest.h>

#include "semmap/annotate/normals.h"
#include "semmap/annotate/operation_script.h"
#include "semmap/annotate/projection.h"
#include "semmap/annotate/tools.h"
#include "testing/test_util.h"

namespace semmap::annotate {
namespace {

constexpr int kW = 64, kH = 48;

PinholeCamera camera() {
  return PinholeCamera::create(kW, kH, 50.0, 50.0, (kW - 1) / 2.0, (kH - 1) / 2.0).value();
}

RgbdFrame frame(float depth_m = 1.0f, cv::Vec3b rgb = {40, 40, 200}) {
  RgbdFrame f;
  f.name = "hand-built";
  f.camera = camera();
  f.depth_m = cv::Mat(kH, kW, CV_32FC1, cv::Scalar(depth_m));
  f.color = cv::Mat(kH, kW, CV_8UC3, cv::Scalar(rgb[0], rgb[1], rgb[2]));
  f.T_W_C = Eigen::Isometry3d::Identity();
  return f;
}

int count(const cv::Mat& labels, std::uint16_t value) {
  return cv::countNonZero(labels == value);
}

Operation op(Tool tool, Target target = Target::kForeground, Eigen::Vector2i seed = {0, 0}) {
  Operation o;
  o.tool = tool;
  o.target = target;
  o.seed_px = seed;
  return o;
}

TEST(Normals, TiltedPlaneGivesItsNormalFacingTheCamera) {
  // Plane n·p = c with n tilted 30° about x: depth from the ray geometry.
  const PinholeCamera cam = camera();
  const Eigen::Vector3d n = Eigen::Vector3d(0, std::sin(M_PI / 6), -std::cos(M_PI / 6));
  const double c = -1.0;  // n·p = c, p at z ≈ 1.15
  cv::Mat depth(kH, kW, CV_32FC1);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const Eigen::Vector3d ray = cam.rayAtUnitDepth(u, v);
      depth.at<float>(v, u) = static_cast<float>(c / n.dot(ray));
    }
  depth.at<float>(10, 10) = 0.0f;  // a hole: no normal there, neighbours still fine
  NormalOptions o;
  o.block_px = 9;
  auto normals = blockSmoothedNormals(depth, cam, o);
  ASSERT_TRUE(normals.isOk()) << normals.status().toString();
  int checked = 0;
  for (int v = 5; v < kH - 5; ++v)
    for (int u = 5; u < kW - 5; ++u) {
      if (u == 10 && v == 10) {
        EXPECT_EQ(normals->at<cv::Vec3f>(v, u), cv::Vec3f(0, 0, 0));
        continue;
      }
      const cv::Vec3f m = normals->at<cv::Vec3f>(v, u);
      const double cosang = m[0] * n.x() + m[1] * n.y() + m[2] * n.z();
      EXPECT_GT(cosang, std::cos(M_PI / 180.0)) << u << "," << v;
      ++checked;
    }
  EXPECT_GT(checked, 1000);
  o.block_px = 4;
  EXPECT_FALSE(blockSmoothedNormals(depth, cam, o).isOk());
  EXPECT_FALSE(blockSmoothedNormals(cv::Mat(3, 3, CV_32FC1), cam).isOk());
}

TEST(Tools, RectangleMakesOutsideBackgroundAndLocksIt) {
  RgbdFrame f = frame();
  ToolImage image(f);
  LabelState s = LabelState::create(kW, kH);
  Operation r = op(Tool::kRectangle);
  const cv::Rect box(10, 8, 20, 15);
  auto res = applyTool(r, {0, 0}, box, image, s);
  ASSERT_TRUE(res.isOk());
  EXPECT_EQ(res->changed_pixels, static_cast<std::size_t>(kW * kH - box.area()));
  EXPECT_EQ(count(s.labels, 0), kW * kH - box.area());
  EXPECT_EQ(count(s.labels, kUnset), box.area());
  // A foreground colour grow over the uniform image stays inside the box,
  // and a pixel outside cannot be changed any more.
  auto grow =
      applyTool(op(Tool::kColorGrow, Target::kForeground, {15, 10}), {15, 10}, {}, image, s);
  ASSERT_TRUE(grow.isOk());
  EXPECT_EQ(count(s.labels, kForegroundMark), box.area());
  Operation px = op(Tool::kPixel, Target::kForeground, {2, 2});
  ASSERT_TRUE(applyTool(px, {2, 2}, {}, image, s).isOk());
  EXPECT_EQ(s.labels.at<std::uint16_t>(2, 2), 0);
  EXPECT_FALSE(applyTool(r, {0, 0}, cv::Rect(50, 40, 30, 30), image, s).isOk());
}

TEST(Tools, ColorGrowFollowsTheThresholdsAndEightNeighbours) {
  RgbdFrame f = frame();
  // A red square, a red pixel touching it only diagonally, and a darker
  // red pixel inside the square beyond the lower threshold.
  f.color(cv::Rect(10, 10, 10, 10)).setTo(cv::Scalar(200, 30, 30));
  f.color.at<cv::Vec3b>(20, 20) = {210, 25, 40};
  f.color.at<cv::Vec3b>(15, 15) = {150, 30, 30};
  ToolImage image(f);
  LabelState s = LabelState::create(kW, kH);
  Operation g = op(Tool::kColorGrow, Target::kForeground, {12, 12});
  g.color_low = {20, 20, 20};
  g.color_high = {20, 20, 20};
  auto res = applyTool(g, g.seed_px, {}, image, s);
  ASSERT_TRUE(res.isOk());
  EXPECT_EQ(count(s.labels, kForegroundMark), 100 - 1 + 1);
  EXPECT_EQ(s.labels.at<std::uint16_t>(20, 20), kForegroundMark);  // diagonal neighbour
  EXPECT_EQ(s.labels.at<std::uint16_t>(15, 15), kUnset);           // 200-150 > 20
  // Thresholds are per channel and asymmetric: low 60 takes the dark pixel in.
  LabelState s2 = LabelState::create(kW, kH);
  g.color_low = {60, 20, 20};
  ASSERT_TRUE(applyTool(g, g.seed_px, {}, image, s2).isOk());
  EXPECT_EQ(s2.labels.at<std::uint16_t>(15, 15), kForegroundMark);
  // Background grow from the blue part covers everything else.
  Operation b = op(Tool::kColorGrow, Target::kBackground, {40, 40});
  ASSERT_TRUE(applyTool(b, b.seed_px, {}, image, s).isOk());
  EXPECT_EQ(count(s.labels, 0), kW * kH - 101);
  EXPECT_EQ(s.labels.at<std::uint16_t>(15, 15), kUnset);  // enclosed, and not blue
}

TEST(Tools, ColorOffsetReadsTheShiftedColour) {
  RgbdFrame f = frame();
  f.color(cv::Rect(5, 5, 10, 10)).setTo(cv::Scalar(200, 30, 30));  // sits up-left by 5 px
  ToolImage image(f, {-5, -5});
  LabelState s = LabelState::create(kW, kH);
  Operation g = op(Tool::kColorGrow, Target::kForeground, {12, 12});
  ASSERT_TRUE(applyTool(g, g.seed_px, {}, image, s).isOk());
  EXPECT_EQ(count(s.labels(cv::Rect(10, 10, 10, 10)), kForegroundMark), 100);
  EXPECT_EQ(count(s.labels, kForegroundMark), 100);
}

TEST(Tools, DepthGrowUsesThresholdsAroundTheSeedAndTheStepLimit) {
  RgbdFrame f = frame(2.0f);
  f.depth_m(cv::Rect(10, 10, 20, 10)).setTo(1.0f);
  // A ramp from 1.0 to 1.09 m continuing the object to the right.
  for (int u = 30; u < 40; ++u) f.depth_m(cv::Rect(u, 10, 1, 10)).setTo(1.0f + 0.01f * (u - 30));
  f.depth_m.at<float>(12, 12) = 0.0f;  // no depth: never grown into
  ToolImage image(f);
  LabelState s = LabelState::create(kW, kH);
  Operation g = op(Tool::kDepthGrow, Target::kForeground, {15, 15});
  g.depth_low_m = 0.05f;
  g.depth_high_m = 0.055f;
  ASSERT_TRUE(applyTool(g, g.seed_px, {}, image, s).isOk());
  EXPECT_EQ(count(s.labels, kForegroundMark), 200 - 1 + 6 * 10);  // ramp up to 1.05
  EXPECT_EQ(s.labels.at<std::uint16_t>(12, 12), kUnset);
  // A step limit of 5 mm stops at the first 1 cm step of the ramp.
  LabelState s2 = LabelState::create(kW, kH);
  g.depth_step_m = 0.005f;
  ASSERT_TRUE(applyTool(g, g.seed_px, {}, image, s2).isOk());
  EXPECT_EQ(count(s2.labels, kForegroundMark), 200 - 1 + 10);  // the 1.00 m column only
  // A seed without depth cannot start a depth grow.
  auto none = applyTool(g, {12, 12}, {}, image, s2);
  ASSERT_TRUE(none.isOk());
  EXPECT_TRUE(none->seed_unusable);
  // Background grows do not enter foreground-classed pixels... but do
  // re-label unclassed foreground.
  Operation b = op(Tool::kDepthGrow, Target::kBackground, {15, 15});
  ASSERT_TRUE(applyTool(b, b.seed_px, {}, image, s2).isOk());
  EXPECT_EQ(count(s2.labels, kForegroundMark), 0);
}

TEST(Tools, ExtractPlaneRemovesTheSupportPlaneButNotTheObject) {
  // Looking straight at a wall at 1.5 m with a box 20 cm in front of it.
  RgbdFrame f = frame(1.5f);
  f.depth_m(cv::Rect(20, 15, 16, 14)).setTo(1.3f);
  ToolImage image(f);
  LabelState s = LabelState::create(kW, kH);
  Operation p = op(Tool::kExtractPlane, Target::kBackground, {5, 5});
  p.normal_block_px = 5;
  auto res = applyTool(p, p.seed_px, {}, image, s);
  ASSERT_TRUE(res.isOk());
  // The box's front face is parallel to the wall but 20 cm off its plane.
  EXPECT_EQ(count(s.labels(cv::Rect(22, 17, 12, 10)), 0), 0);
  EXPECT_EQ(count(s.labels(cv::Rect(0, 0, kW, 10)), 0), kW * 10);
  // Then the object by depth, then its class.
  Operation g = op(Tool::kDepthGrow, Target::kForeground, {28, 22});
  ASSERT_TRUE(applyTool(g, g.seed_px, {}, image, s).isOk());
  Operation a = op(Tool::kAssignClass);
  a.class_id = 2;
  ASSERT_TRUE(applyTool(a, {}, {}, image, s).isOk());
  EXPECT_EQ(count(s.labels, 2), 16 * 14 - count(s.labels(cv::Rect(20, 15, 16, 14)), 0));
  EXPECT_GT(count(s.labels, 2), 12 * 10);
  EXPECT_EQ(cv::countNonZero(s.instances == 1), count(s.labels, 2));
  // A second object gets the next instance id.
  ASSERT_TRUE(
      applyTool(op(Tool::kPixel, Target::kForeground, {60, 45}), {60, 45}, {}, image, s).isOk());
  ASSERT_TRUE(applyTool(a, {}, {}, image, s).isOk());
  EXPECT_EQ(s.instances.at<std::uint16_t>(45, 60), 2);
  EXPECT_EQ(count(s.finalLabels(true), kIgnoreLabel), 0);
  // Untouched pixels are background or unlabelled as asked; unclassed
  // foreground is always unlabelled.
  LabelState fresh = LabelState::create(kW, kH);
  fresh.labels.at<std::uint16_t>(0, 0) = kForegroundMark;
  EXPECT_EQ(count(fresh.finalLabels(true), 0), kW * kH - 1);
  EXPECT_EQ(count(fresh.finalLabels(false), kIgnoreLabel), kW * kH);
}

TEST(Tools, ExtractPlaneAsForegroundLabelsAPlanarClass) {
  RgbdFrame f = frame(1.5f);
  f.depth_m(cv::Rect(20, 15, 16, 14)).setTo(1.3f);
  ToolImage image(f);
  LabelState s = LabelState::create(kW, kH);
  s.labels.at<std::uint16_t>(0, 0) = 0;  // background stays background
  Operation p = op(Tool::kExtractPlane, Target::kForeground, {5, 5});
  p.normal_block_px = 5;
  ASSERT_TRUE(applyTool(p, p.seed_px, {}, image, s).isOk());
  EXPECT_EQ(s.labels.at<std::uint16_t>(0, 0), 0);
  EXPECT_EQ(count(s.labels(cv::Rect(0, 0, kW, 10)), kForegroundMark), kW * 10 - 1);
  EXPECT_EQ(count(s.labels(cv::Rect(22, 17, 12, 10)), kForegroundMark), 0);
  Operation a = op(Tool::kAssignClass);
  a.class_id = 4;
  ASSERT_TRUE(applyTool(a, {}, {}, image, s).isOk());
  EXPECT_GT(count(s.labels, 4), kW * kH / 2);
}

TEST(Tools, PixelToolPaintsADisc) {
  RgbdFrame f = frame();
  ToolImage image(f);
  LabelState s = LabelState::create(kW, kH);
  Operation p = op(Tool::kPixel, Target::kBackground, {30, 20});
  p.radius_px = 2;
  ASSERT_TRUE(applyTool(p, p.seed_px, {}, image, s).isOk());
  EXPECT_EQ(count(s.labels, 0), 13);  // disc of radius 2
  p.radius_px = 0;
  p.target = Target::kForeground;
  ASSERT_TRUE(applyTool(p, p.seed_px, {}, image, s).isOk());
  EXPECT_EQ(s.labels.at<std::uint16_t>(20, 30), kForegroundMark);
  EXPECT_FALSE(applyTool(p, {kW, 0}, {}, image, s).isOk());
}

TEST(Projection, SeedProjectsWhereTheGeometrySaysAndSkipsAreCounted) {
  const PinholeCamera cam = camera();
  // Camera 2 is 0.2 m to the right of camera 1 and turned 10° about y.
  const Eigen::Isometry3d T_W_1 = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_W_2 = Eigen::Isometry3d::Identity();
  T_W_2.translation() = Eigen::Vector3d(0.2, 0.0, 0.0);
  T_W_2.linear() = Eigen::AngleAxisd(-10.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()).matrix();
  cv::Mat depth1(kH, kW, CV_32FC1, cv::Scalar(2.0f));
  const Eigen::Vector2i seed(20, 30);
  const auto p_W = seedPointW(seed, depth1, cam, T_W_1);
  ASSERT_TRUE(p_W);
  // Expected: p_2 = T_W_2⁻¹ T_W_1 p_1, then u = fx x/z + cx.
  const Eigen::Vector3d p_1 = cam.backProject(20, 30, 2.0);
  const Eigen::Vector3d p_2 = T_W_2.inverse() * (T_W_1 * p_1);
  const double u = cam.fx() * p_2.x() / p_2.z() + cam.cx();
  const double v = cam.fy() * p_2.y() / p_2.z() + cam.cy();
  cv::Mat depth2(kH, kW, CV_32FC1, cv::Scalar(0.0f));
  const int ui = static_cast<int>(std::lround(u)), vi = static_cast<int>(std::lround(v));
  ASSERT_TRUE(cam.inImage(ui, vi));
  depth2.at<float>(vi, ui) = static_cast<float>(p_2.z());
  ProjectedSeed s = projectSeed(*p_W, cam, T_W_2, depth2, {});
  EXPECT_EQ(s.skip, SeedSkip::kNone);
  EXPECT_EQ(s.px, Eigen::Vector2i(ui, vi));
  EXPECT_NEAR(s.z_m, p_2.z(), 1e-9);
  // Something 30 cm nearer is a different surface (the seed is hidden).
  depth2.at<float>(vi, ui) = static_cast<float>(p_2.z() - 0.3);
  EXPECT_EQ(projectSeed(*p_W, cam, T_W_2, depth2, {}).skip, SeedSkip::kDifferentSurface);
  depth2.at<float>(vi, ui) = 0.0f;
  EXPECT_EQ(projectSeed(*p_W, cam, T_W_2, depth2, {}).skip, SeedSkip::kNoDepthThere);
  // Turned around: behind. Shifted far right: outside.
  Eigen::Isometry3d back = Eigen::Isometry3d::Identity();
  back.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).matrix();
  EXPECT_EQ(projectSeed(*p_W, cam, back, depth2, {}).skip, SeedSkip::kBehindCamera);
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3.0, 0.0, 0.0);
  EXPECT_EQ(projectSeed(*p_W, cam, far, depth2, {}).skip, SeedSkip::kOutsideImage);
  // No depth at the seed: no point.
  depth1.at<float>(30, 20) = 0.0f;
  EXPECT_FALSE(seedPointW(seed, depth1, cam, T_W_1));
}

TEST(Projection, BoxBecomesTheBoundingBoxOfItsProjectedPixels) {
  const PinholeCamera cam = camera();
  cv::Mat depth(kH, kW, CV_32FC1, cv::Scalar(2.0f));
  const cv::Rect box(10, 10, 20, 10);
  const auto pts = boxPointsW(box, depth, cam, Eigen::Isometry3d::Identity(), 1);
  ASSERT_EQ(pts.size(), static_cast<std::size_t>(box.area()));
  // Camera moved 0.4 m back along z: a plane at 2 m shrinks by 2/2.4
  // around the principal point.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, -0.4);
  SeedSkip why = SeedSkip::kNone;
  const auto r = projectBox(pts, cam, T, 1, &why);
  ASSERT_TRUE(r);
  const double k = 2.0 / 2.4;
  auto map = [&](double x, double c) { return static_cast<int>(std::lround(c + (x - c) * k)); };
  EXPECT_EQ(r->x, map(10, cam.cx()));
  EXPECT_EQ(r->y, map(10, cam.cy()));
  EXPECT_EQ(r->x + r->width - 1, map(29, cam.cx()));
  EXPECT_EQ(r->y + r->height - 1, map(19, cam.cy()));
  Eigen::Isometry3d away = Eigen::Isometry3d::Identity();
  away.translation() = Eigen::Vector3d(0, 0, 5.0);
  EXPECT_FALSE(projectBox(pts, cam, away, 1, &why));
  EXPECT_EQ(why, SeedSkip::kBehindCamera);
}

TEST(OperationScript, ParsesEveryToolAndRoundTrips) {
  const ClassTable classes =
      ClassTable::create({{0, "background", {0, 0, 0}}, {1, "mug", {255, 0, 0}}}).value();
  const std::string text = R"({"version": 1, "propagation": "seeds", "color_offset_px": [-12, -15],
    "unset": "unlabelled",
    "operations": [
      {"image": 3, "tool": "rectangle", "from": [10, 20], "to": [100, 120]},
      {"image": 3, "tool": "extract_plane", "seed": [50, 60], "distance_m": 0.01, "angle_deg": 10, "block_px": 15},
      {"image": 3, "tool": "depth_grow", "target": "foreground", "seed": [50, 50], "low_m": 0.1, "high_m": 0.2, "step_m": 0.01},
      {"frame": "f7", "tool": "color_grow", "target": "background", "seed": [5, 6], "low": [1, 2, 3], "high": 9},
      {"image": 3, "tool": "assign_class", "class": "Mug"},
      {"image": 3, "tool": "pixel", "target": "bg", "seed": [1, 2], "radius_px": 3}]})";
  auto resolver = [](const std::string& n) -> std::optional<std::size_t> {
    return n == "f7" ? std::optional<std::size_t>(7) : std::nullopt;
  };
  auto s = parseOperationScript(text, "ops.json", &classes, resolver);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  ASSERT_EQ(s->operations.size(), 6u);
  EXPECT_EQ(s->operations[0].corner_px, Eigen::Vector2i(100, 120));
  EXPECT_FLOAT_EQ(s->operations[1].plane_distance_m, 0.01f);
  EXPECT_EQ(s->operations[1].normal_block_px, 15);
  EXPECT_FLOAT_EQ(s->operations[2].depth_high_m, 0.2f);
  EXPECT_EQ(s->operations[3].image, 7u);
  EXPECT_EQ(s->operations[3].target, Target::kBackground);
  EXPECT_FLOAT_EQ(s->operations[3].color_low[2], 3.0f);
  EXPECT_FLOAT_EQ(s->operations[3].color_high[1], 9.0f);
  EXPECT_EQ(s->operations[4].class_id, 1);
  EXPECT_EQ(s->operations[5].radius_px, 3);
  EXPECT_EQ(*s->color_offset_px, Eigen::Vector2i(-12, -15));
  EXPECT_FALSE(*s->unset_is_background);
  const std::string json = operationScriptToJson(*s, classes);
  auto again = parseOperationScript(json, "again.json", &classes);
  ASSERT_TRUE(again.isOk()) << again.status().toString() << "\n" << json;
  EXPECT_EQ(operationScriptToJson(*again, classes), json);
}

TEST(OperationScript, ErrorsNameTheOperationAndTheField) {
  const ClassTable classes =
      ClassTable::create({{0, "background", {0, 0, 0}}, {1, "mug", {255, 0, 0}}}).value();
  auto message = [&](const std::string& ops) {
    auto s = parseOperationScript(R"({"operations": [)" + ops + "]}", "ops.json", &classes);
    EXPECT_FALSE(s.isOk()) << ops;
    return s.isOk() ? std::string() : s.status().message();
  };
  auto has = [](const std::string& m, const std::string& part) {
    return m.find(part) != std::string::npos;
  };
  std::string m = message(R"({"image": 0, "tool": "assign_class", "class": "cup"})");
  EXPECT_TRUE(has(m, "operation 0") && has(m, "\"class\"") && has(m, "cup")) << m;
  m = message(R"({"image": 0, "tool": "pixel", "target": "fg", "seed": [1, 2]},
                 {"image": 0, "tool": "depth_grow", "target": "fg", "seed": "here"})");
  EXPECT_TRUE(has(m, "operation 1") && has(m, "\"seed\"")) << m;
  m = message(R"({"image": 0, "tool": "depth_grow", "target": "fg", "seed": [1, 2], "sead": 1})");
  EXPECT_TRUE(has(m, "unknown field \"sead\"")) << m;
  m = message(R"({"image": "0", "tool": "pixel", "target": "fg", "seed": [1, 2]})");
  EXPECT_TRUE(has(m, "\"image\"") && has(m, "integer")) << m;
  m = message(R"({"image": 0, "tool": "lasso"})");
  EXPECT_TRUE(has(m, "unknown tool \"lasso\"")) << m;
  m = message(R"({"image": 0, "tool": "depth_grow", "seed": [1, 2]})");
  EXPECT_TRUE(has(m, "\"target\" is required")) << m;
  m = message(R"({"image": 0, "tool": "depth_grow", "target": "fg", "seed": [1, 2], "low_m": -1})");
  EXPECT_TRUE(has(m, "operation 0") && has(m, "low_m")) << m;
  m = message(R"({"image": 0, "tool": "extract_plane", "seed": [1, 2], "block_px": 4})");
  EXPECT_TRUE(has(m, "block_px")) << m;
  EXPECT_FALSE(parseOperationScript("{\"operations\": [", "bad.json", &classes).isOk());
  EXPECT_FALSE(
      parseOperationScript(R"({"operations": [], "version": 2})", "v.json", &classes).isOk());
  auto no_table = parseOperationScript(
      R"({"operations": [{"image": 0, "tool": "assign_class", "class": "mug"}]})", "x.json",
      nullptr);
  ASSERT_FALSE(no_table.isOk());
  EXPECT_TRUE(has(no_table.status().message(), "class table"));
  // Image bounds are checked against the sequence.
  Operation o;
  o.tool = Tool::kColorGrow;
  o.seed_px = {640, 3};
  const Status outside = checkOperation(4, o, 640, 480, classes);
  EXPECT_TRUE(has(outside.message(), "operation 4 (color_grow)") && has(outside.message(), "seed"))
      << outside.message();
  o.tool = Tool::kAssignClass;
  o.class_id = 5;
  EXPECT_TRUE(has(checkOperation(2, o, 640, 480, classes).message(), "class 5"));
}

}  // namespace
}  // namespace semmap::annotate
