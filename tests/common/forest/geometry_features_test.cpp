// The geometric feature families (issue 23): normals, curvature and height
// above the floor on synthetic depth images of known geometry, the feature
// values the reference evaluates, and the families' names.
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/forest/geometry_test.h"
#include "forest_test_util.h"
#include "semmap/camera/normals.h"
#include "semmap/forest/feature_image.h"
#include "semmap/forest/features.h"
#include "testing/test_util.h"

namespace semmap {
namespace {

using testing::cylinderDepth;
using testing::floorFrame;
using testing::geometryCamera;
using testing::planeDepth;

TEST(GeometryNormals, TiltedPlaneGivesItsNormalAndNoVariation) {
  const PinholeCamera cam = geometryCamera();
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, -1.0).normalized();  // faces the camera
  const cv::Mat depth = planeDepth(cam, n, n.dot(Eigen::Vector3d(0.0, 0.0, 1.5)));
  NormalOptions o;
  o.block_px = 9;
  auto images = blockSmoothedNormalsAndVariation(depth, cam, o);
  ASSERT_OK(images.status());
  int checked = 0;
  for (int v = 10; v < cam.height() - 10; v += 3) {
    for (int u = 10; u < cam.width() - 10; u += 3) {
      const cv::Vec3f got = images->normals_C.at<cv::Vec3f>(v, u);
      ASSERT_NEAR(got[0], n.x(), 1e-3) << u << "," << v;
      ASSERT_NEAR(got[1], n.y(), 1e-3) << u << "," << v;
      ASSERT_NEAR(got[2], n.z(), 1e-3) << u << "," << v;
      ASSERT_LT(images->variation.at<float>(v, u), 1e-5f) << u << "," << v;
      ASSERT_GE(images->variation.at<float>(v, u), 0.0f);
      ++checked;
    }
  }
  EXPECT_GT(checked, 500);
  // The annotation tool's entry point is the same implementation.
  auto plain = blockSmoothedNormals(depth, cam, o);
  ASSERT_OK(plain.status());
  EXPECT_EQ(cv::norm(*plain, images->normals_C, cv::NORM_INF), 0.0);
}

TEST(GeometryNormals, CylinderCurvesWherePlaneDoesNot) {
  const PinholeCamera cam = geometryCamera();
  const double radius = 0.1, axis_z = 1.0;
  const cv::Mat depth = cylinderDepth(cam, radius, axis_z);
  NormalOptions o;
  o.block_px = 9;
  auto cyl = blockSmoothedNormalsAndVariation(depth, cam, o);
  ASSERT_OK(cyl.status());
  const int cu = cam.width() / 2, cv = cam.height() / 2;
  // Facing the camera at the centre column, turning left and right away from it.
  const cv::Vec3f centre = cyl->normals_C.at<cv::Vec3f>(cv, cu);
  EXPECT_NEAR(centre[2], -1.0f, 0.01f);
  EXPECT_LT(cyl->normals_C.at<cv::Vec3f>(cv, cu - 5)[0], -0.1f);
  EXPECT_GT(cyl->normals_C.at<cv::Vec3f>(cv, cu + 5)[0], 0.1f);
  // The normal's x follows the surface: n_x = p_x / R on the cylinder.
  for (int du : {-6, -3, 0, 3, 6}) {
    const float d = depth.at<float>(cv, cu + du);
    const double px = d * cam.rayAtUnitDepth(cu + du, cv).x();
    EXPECT_NEAR(cyl->normals_C.at<cv::Vec3f>(cv, cu + du)[0], px / radius, 0.05) << du;
  }
  const cv::Mat flat =
      planeDepth(cam, Eigen::Vector3d(0.0, 0.0, -1.0), -(axis_z - radius));  // the front plane
  auto plane = blockSmoothedNormalsAndVariation(flat, cam, o);
  ASSERT_OK(plane.status());
  const float curved = cyl->variation.at<float>(cv, cu);
  const float straight = plane->variation.at<float>(cv, cu);
  EXPECT_GT(curved, 0.005f);
  EXPECT_LT(straight, 1e-5f);
  EXPECT_GT(curved, 100.0f * std::max(straight, 1e-7f));
  // Curvature is high across the whole cylinder, not only at its centre.
  for (int du = -6; du <= 6; du += 3) EXPECT_GT(cyl->variation.at<float>(cv, cu + du), 0.004f);
  // No normal where there is no surface.
  EXPECT_EQ(cyl->variation.at<float>(cv, 2), -1.0f);
}

TEST(GeometryFeatureImage, HeightAboveAGivenFloorAndWorldNormals) {
  const RgbdFrame frame = floorFrame(0.2, 1.7, 0.5, 70, 90, 60, 75);
  GeometrySpec spec;
  spec.planes = kGeometryHeight | kGeometryNormalWorld | kGeometryNormalCamera;
  spec.normals.block_px = 5;
  spec.floor.up_W = Eigen::Vector3d(0.0, 0.0, 2.0);  // normalised on use
  spec.floor.floor_height_m = 0.2;
  auto img = FeatureImage::create(frame, spec);
  ASSERT_OK(img.status());
  const float* height = img->geometry(GeometryPlane::kHeight);
  const float* wz = img->geometry(GeometryPlane::kNormalWorldZ);
  ASSERT_NE(height, nullptr);
  ASSERT_NE(wz, nullptr);
  EXPECT_EQ(img->geometry(GeometryPlane::kVariation), nullptr) << "not requested";
  int floor_px = 0, box_px = 0;
  for (int v = 0; v < frame.height(); ++v) {
    for (int u = 0; u < frame.width(); ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * frame.width() + u;
      if (!(frame.depth_m.at<float>(v, u) > 0.0f)) {
        EXPECT_EQ(height[i], kInvalidProbeValue);
        continue;
      }
      const bool box = frame.labels.at<std::uint16_t>(v, u) == 1;
      EXPECT_NEAR(height[i], box ? 0.3f : 0.0f, 1e-3f) << u << "," << v;
      (box ? box_px : floor_px)++;
      // Away from the box's edges the world normal is up.
      const bool interior =
          u > 5 && u < 155 && v > 5 && v < 115 && (u < 64 || u > 96) && (v < 54 || v > 81);
      if (interior) {
        EXPECT_NEAR(wz[i], 1.0f, 1e-3f) << u << "," << v;
      }
    }
  }
  EXPECT_GT(floor_px, 5000);
  EXPECT_GT(box_px, 200);
  // The feature value: height at q minus the zero channel.
  Feature f;
  f.kind = FeatureKind::kHeightPoint;
  f.channel_u = 0;
  f.channel_v = kZeroChannel;
  EXPECT_NEAR(evaluateFeature(*img, f, 80, 68, 1.0f), 0.3f, 1e-3f);
  EXPECT_NEAR(evaluateFeature(*img, f, 20, 100, 1.0f), 0.0f, 1e-3f);
  f.ux = 1000;  // outside the image
  EXPECT_EQ(evaluateFeature(*img, f, 20, 100, 1.0f), kInvalidProbeValue);
}

TEST(GeometryFeatureImage, FloorIsEstimatedFromTheDominantPlane) {
  // World frame with an unknown up: the estimate finds the floor, not the box.
  const RgbdFrame frame = floorFrame(0.2, 1.7, 0.5, 70, 90, 60, 75);
  GeometrySpec spec;
  spec.planes = kGeometryHeight;
  spec.normals.block_px = 5;
  auto img = FeatureImage::create(frame, spec);
  ASSERT_OK(img.status());
  EXPECT_GT(img->upAxisW().z(), std::cos(1.0 * M_PI / 180.0)) << img->upAxisW().transpose();
  EXPECT_NEAR(img->floorHeightM(), 0.2, 0.01);
  const float* height = img->geometry(GeometryPlane::kHeight);
  ASSERT_NE(height, nullptr);
  EXPECT_NEAR(height[100 * 160 + 20], 0.0f, 0.01f);
  EXPECT_NEAR(height[68 * 160 + 80], 0.3f, 0.01f);
  // A given up axis with an estimated floor height.
  spec.floor.up_W = Eigen::Vector3d::UnitZ();
  auto img2 = FeatureImage::create(frame, spec);
  ASSERT_OK(img2.status());
  EXPECT_NEAR(img2->floorHeightM(), 0.2, 0.01);
}

TEST(GeometryFeatureImage, WorldFramePlanesNeedAPose) {
  RgbdFrame frame = floorFrame(0.2, 1.7, 0.5, 70, 90, 60, 75);
  frame.T_W_C.reset();
  frame.name = "learn7";
  for (unsigned planes : {kGeometryHeight, kGeometryNormalWorld}) {
    GeometrySpec spec;
    spec.planes = planes;
    auto img = FeatureImage::create(frame, spec);
    ASSERT_EQ(img.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(img.status().message().find("no pose"), std::string::npos) << img.status();
    EXPECT_NE(img.status().message().find("learn7"), std::string::npos) << img.status();
  }
  // The camera-frame planes work without one.
  GeometrySpec spec;
  spec.planes = kGeometryNormalCamera | kGeometryVariation;
  auto img = FeatureImage::create(frame, spec);
  ASSERT_OK(img.status());
  EXPECT_NE(img->geometry(GeometryPlane::kNormalCameraZ), nullptr);
  EXPECT_NE(img->geometry(GeometryPlane::kVariation), nullptr);
  EXPECT_EQ(img->geometry(GeometryPlane::kHeight), nullptr);
  // A camera that does not match the image is refused, not read out of bounds.
  frame.camera = geometryCamera(80, 60);
  EXPECT_STATUS_CODE(FeatureImage::create(frame, spec).status(), StatusCode::kInvalidArgument);
  // Without geometry nothing but colour and depth is needed (the thesis's cost).
  EXPECT_OK(FeatureImage::create(frame, GeometrySpec{}).status());
}

TEST(GeometryFeatureImage, FloorOptionsValidate) {
  FloorOptions f;
  EXPECT_OK(f.validate());
  f.floor_height_m = 0.1;
  EXPECT_STATUS_CODE(f.validate(), StatusCode::kInvalidArgument);  // a height needs an up axis
  f.up_W = Eigen::Vector3d::Zero();
  EXPECT_STATUS_CODE(f.validate(), StatusCode::kInvalidArgument);
  f.up_W = Eigen::Vector3d::UnitY();
  EXPECT_OK(f.validate());
  f.floor_height_m = std::nan("");
  EXPECT_STATUS_CODE(f.validate(), StatusCode::kInvalidArgument);
  f.floor_height_m.reset();
  f.max_plane_angle_deg = 90.0;
  EXPECT_STATUS_CODE(f.validate(), StatusCode::kInvalidArgument);
}

TEST(FeatureFamiliesTest, OldNamesKeepTheirMeaningAndListsCombine) {
  EXPECT_EQ(parseFeatureFamilies("color").value(), FeatureFamilies::kColor);
  EXPECT_EQ(parseFeatureFamilies("colour").value(), FeatureFamilies::kColor);
  EXPECT_EQ(parseFeatureFamilies("depth").value(), FeatureFamilies::kDepth);
  EXPECT_EQ(parseFeatureFamilies("both").value(), FeatureFamilies::kColorAndDepth);
  EXPECT_EQ(parseFeatureFamilies("color+depth").value(), FeatureFamilies::kColorAndDepth);
  EXPECT_EQ(toString(FeatureFamilies::kColorAndDepth), "both");
  EXPECT_EQ(toString(FeatureFamilies::kColor), "color");
  auto all = parseFeatureFamilies("both,normal,world-normal,height,curvature");
  ASSERT_OK(all.status());
  EXPECT_EQ(static_cast<unsigned>(*all), kAllFeatureFamilyBits);
  EXPECT_EQ(toString(*all), "color,depth,normal,world-normal,height,curvature");
  EXPECT_EQ(parseFeatureFamilies(toString(*all)).value(), *all);
  EXPECT_EQ(toString(parseFeatureFamilies("depth,curvature").value()), "depth,curvature");
  EXPECT_TRUE(needsPose(parseFeatureFamilies("both,height").value()));
  EXPECT_FALSE(needsPose(parseFeatureFamilies("both,normal,curvature").value()));
  EXPECT_EQ(geometryPlanesOf(parseFeatureFamilies("normal,curvature").value()),
            kGeometryNormalCamera | kGeometryVariation);
  EXPECT_EQ(geometryPlanesOf(FeatureFamilies::kColorAndDepth), 0u);
  for (const char* bad : {"sound", "both,", "normal,,depth", ""}) {
    SCOPED_TRACE(bad);
    EXPECT_STATUS_CODE(parseFeatureFamilies(bad).status(), StatusCode::kInvalidArgument);
  }
  FeatureParams p;
  p.families = static_cast<FeatureFamilies>(64);
  EXPECT_STATUS_CODE(p.validate(), StatusCode::kInvalidArgument);
  p.families = static_cast<FeatureFamilies>(0);
  EXPECT_STATUS_CODE(p.validate(), StatusCode::kInvalidArgument);
}

TEST(GeometryFeatures, NormalFeatureReadsComponentsAndTheZeroChannel) {
  const PinholeCamera cam = geometryCamera();
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, -1.0).normalized();
  RgbdFrame frame;
  frame.camera = cam;
  frame.depth_m = planeDepth(cam, n, n.dot(Eigen::Vector3d(0.0, 0.0, 1.5)));
  frame.color = cv::Mat(cam.height(), cam.width(), CV_8UC3, cv::Scalar(10, 20, 30));
  GeometrySpec spec;
  spec.planes = kGeometryNormalCamera | kGeometryVariation;
  spec.normals.block_px = 9;
  auto img = FeatureImage::create(frame, spec);
  ASSERT_OK(img.status());
  Feature f;
  f.kind = FeatureKind::kNormalPoint;
  f.channel_u = 0;  // n_x
  f.channel_v = 2;  // n_z
  EXPECT_NEAR(evaluateFeature(*img, f, 80, 60, 1.0f), n.x() - n.z(), 1e-3);
  f.channel_v = kZeroChannel;
  EXPECT_NEAR(evaluateFeature(*img, f, 80, 60, 1.0f), n.x(), 1e-3);
  f.kind = FeatureKind::kCurvaturePoint;
  f.channel_u = 0;
  EXPECT_NEAR(evaluateFeature(*img, f, 80, 60, 1.0f), 0.0, 1e-5);
  // A plane the image does not hold reads the invalid value (no crash).
  f.kind = FeatureKind::kHeightPoint;
  EXPECT_EQ(evaluateFeature(*img, f, 80, 60, 1.0f), kInvalidProbeValue);
}

// A floor frame of size w×h with Kinect-like noise and holes (so the normals,
// variation and floor estimate see every case), optionally through a camera
// with distortion (the point-image path of the normals).
RgbdFrame noisyFloorFrame(int w, int h, bool distortion, unsigned seed) {
  RgbdFrame f = floorFrame(0.2, 1.7, 0.5, w * 7 / 16, w * 9 / 16, h / 2, h * 5 / 8, w, h);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> noise(-0.004f, 0.004f);
  std::uniform_int_distribution<int> hole(0, 40);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      float& d = f.depth_m.at<float>(v, u);
      d = hole(rng) == 0 ? 0.0f : d * (1.0f + noise(rng));
    }
  }
  if (distortion) {
    PinholeCamera::Intrinsics k = f.camera.intrinsics();
    k.distortion = {0.05, -0.02, 0.001, -0.001, 0.0};
    f.camera = PinholeCamera::create(k).value();
  }
  return f;
}

// The pooled, threaded geometry path (one FeatureImage reused over frames
// of changing size, as a labeller's workspace) gives every plane bit for
// bit as a fresh single-threaded image does, and the camera normals and
// variation bit for bit as the cv::Mat entry point.
TEST(GeometryFeatureImage, ThreadedReusedPlanesMatchSingleThreadedBitForBit) {
  struct Case {
    int w, h;
    bool distortion;
  };
  const std::vector<Case> frames = {{160, 120, false}, {97, 61, false}, {160, 120, true},
                                    {211, 143, false}, {9, 7, false},   {160, 120, false}};
  std::vector<GeometrySpec> specs(4);
  const unsigned all =
      kGeometryNormalCamera | kGeometryNormalWorld | kGeometryHeight | kGeometryVariation;
  specs[0].planes = all;  // floor estimated
  specs[1].planes = all;
  specs[1].normals.block_px = 5;
  specs[1].normals.step_px = 1;
  specs[1].floor.up_W = Eigen::Vector3d(0.0, 0.1, 1.0);
  specs[2].planes = kGeometryHeight;  // no normals: the floor is given
  specs[2].floor.up_W = Eigen::Vector3d::UnitZ();
  specs[2].floor.floor_height_m = 0.2;
  specs[3].planes = kGeometryHeight | kGeometryVariation;
  specs[3].normals.step_px = 3;
  specs[3].normals.max_relative_jump = 0.2f;
  for (int threads : {2, 3, 7}) {
    for (std::size_t s = 0; s < specs.size(); ++s) {
      FeatureImage pooled;
      for (std::size_t k = 0; k < frames.size(); ++k) {
        SCOPED_TRACE("threads " + std::to_string(threads) + ", spec " + std::to_string(s) +
                     ", frame " + std::to_string(k));
        const RgbdFrame frame = noisyFloorFrame(frames[k].w, frames[k].h, frames[k].distortion,
                                                static_cast<unsigned>(k + 1));
        auto single = FeatureImage::create(frame, specs[s], 1);
        ASSERT_OK(single.status());
        ASSERT_OK(pooled.assign(frame, specs[s], threads));
        ASSERT_EQ(pooled.geometryPlanes(), single->geometryPlanes());
        const std::size_t n = static_cast<std::size_t>(frame.depth_m.total());
        // The colour and depth integral image too (built on the threads as well).
        const std::size_t cells = (n / frame.depth_m.rows + 1) * (frame.depth_m.rows + 1);
        ASSERT_EQ(std::memcmp(pooled.integral(), single->integral(), cells * sizeof(IntegralCell)),
                  0);
        ASSERT_EQ(std::memcmp(pooled.depth(), single->depth(), n * sizeof(float)), 0);
        int compared = 0;
        for (int p = 0; p < kNumGeometryPlanes; ++p) {
          const auto plane = static_cast<GeometryPlane>(p);
          const float* a = single->geometry(plane);
          const float* b = pooled.geometry(plane);
          ASSERT_EQ(a == nullptr, b == nullptr) << "plane " << p;
          if (a == nullptr) continue;
          ++compared;
          for (std::size_t i = 0; i < n; ++i) {
            ASSERT_EQ(std::memcmp(a + i, b + i, sizeof(float)), 0)
                << "plane " << p << " pixel " << i << ": " << a[i] << " vs " << b[i];
          }
        }
        const unsigned g = specs[s].planes;
        EXPECT_EQ(compared,
                  ((g & kGeometryNormalCamera) ? 3 : 0) + ((g & kGeometryNormalWorld) ? 3 : 0) +
                      ((g & kGeometryHeight) ? 1 : 0) + ((g & kGeometryVariation) ? 1 : 0));
        if ((specs[s].planes & kGeometryHeight) != 0) {
          EXPECT_EQ(pooled.floorHeightM(), single->floorHeightM());
          EXPECT_EQ(pooled.upAxisW(), single->upAxisW());
        }
        if ((specs[s].planes & kGeometryNormalCamera) == 0) continue;
        auto mats = blockSmoothedNormalsAndVariation(frame.depth_m, frame.camera, specs[s].normals);
        ASSERT_OK(mats.status());
        for (int v = 0; v < frame.depth_m.rows; ++v) {
          for (int u = 0; u < frame.depth_m.cols; ++u) {
            const std::size_t i = static_cast<std::size_t>(v) * frame.depth_m.cols + u;
            const cv::Vec3f m = mats->normals_C.at<cv::Vec3f>(v, u);
            const bool none = m[0] == 0.0f && m[1] == 0.0f && m[2] == 0.0f;
            for (int c = 0; c < 3; ++c) {
              const float want = none ? kInvalidProbeValue : m[c];
              const float got = pooled.geometry(static_cast<GeometryPlane>(c))[i];
              ASSERT_EQ(std::memcmp(&want, &got, sizeof(float)), 0) << u << "," << v;
            }
            const float var = mats->variation.at<float>(v, u);
            const float want = var >= 0.0f ? var : kInvalidProbeValue;
            const float got = pooled.geometry(GeometryPlane::kVariation)[i];
            ASSERT_EQ(std::memcmp(&want, &got, sizeof(float)), 0) << u << "," << v;
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace semmap
