#include "semmap/synth/scene.h"

#include <fstream>
#include <iterator>
#include <set>

#include <gtest/gtest.h>

#include "synth_test_util.h"
#include "testing/test_util.h"

namespace semmap::synth {
namespace {

TEST(SynthSceneTest, DefaultOptionsAreValid) {
  EXPECT_OK(SceneOptions{}.validate());
  SceneOptions bad;
  bad.num_objects = SceneOptions::kMaxObjects + 1;
  EXPECT_STATUS_CODE(bad.validate(), StatusCode::kInvalidArgument);
  bad = {};
  bad.min_gap_m = -0.1;
  EXPECT_STATUS_CODE(bad.validate(), StatusCode::kInvalidArgument);
  EXPECT_STATUS_CODE(generateScene(bad, 1).status(), StatusCode::kInvalidArgument);
}

TEST(SynthSceneTest, ClassTableHasTheFiveClasses) {
  const ClassTable& t = classTable();
  ASSERT_EQ(t.size(), kNumClasses);
  EXPECT_EQ(t.name(kBackgroundClass), "background");
  EXPECT_EQ(t.name(kMugClass), "mug");
  EXPECT_EQ(t.name(kBowlClass), "bowl");
  EXPECT_EQ(t.name(kBoxClass), "box");
  EXPECT_EQ(t.name(kCanClass), "can");
  EXPECT_EQ(t.fileIgnoreValue(), 255);
}

TEST(SynthSceneTest, SameSeedSameSceneDifferentSeedDifferentScene) {
  auto a = generateScene({}, 7);
  auto b = generateScene({}, 7);
  auto c = generateScene({}, 8);
  ASSERT_OK(a.status());
  ASSERT_OK(b.status());
  ASSERT_OK(c.status());
  ASSERT_EQ(a->objects.size(), b->objects.size());
  for (std::size_t i = 0; i < a->objects.size(); ++i) {
    EXPECT_EQ(a->objects[i].position_W, b->objects[i].position_W);
    EXPECT_EQ(a->objects[i].yaw_rad, b->objects[i].yaw_rad);
    EXPECT_EQ(a->objects[i].shape.radius_m, b->objects[i].shape.radius_m);
    EXPECT_EQ(a->objects[i].material.albedo_a, b->objects[i].material.albedo_a);
  }
  EXPECT_EQ(a->table.top_half_extent_m, b->table.top_half_extent_m);
  EXPECT_NE(a->table.top_half_extent_m, c->table.top_half_extent_m);
  EXPECT_NE(a->objects[0].position_W, c->objects[0].position_W);
}

TEST(SynthSceneTest, ObjectsRestOnTheTableWithoutOverlapAndCoverAllClasses) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SceneOptions options;
    options.num_objects = 8;
    auto scene = generateScene(options, seed);
    ASSERT_OK(scene.status());
    ASSERT_EQ(scene->objects.size(), 8u);
    std::set<ClassId> classes;
    std::set<int> ids;
    for (const auto& o : scene->objects) {
      classes.insert(o.class_id);
      ids.insert(o.instance_id);
      EXPECT_EQ(o.class_id, shapeClass(o.shape.kind));
      EXPECT_DOUBLE_EQ(o.position_W.z(), scene->table.top_z_m);
      const double r = o.shape.footprintRadius();
      EXPECT_LE(std::abs(o.position_W.x()) + r, scene->table.top_half_extent_m.x())
          << "seed " << seed;
      EXPECT_LE(std::abs(o.position_W.y()) + r, scene->table.top_half_extent_m.y())
          << "seed " << seed;
      for (const auto& other : scene->objects) {
        if (&other == &o) continue;
        const double dist = (other.position_W - o.position_W).head<2>().norm();
        EXPECT_GE(dist, r + other.shape.footprintRadius() + options.min_gap_m - 1e-12);
      }
    }
    EXPECT_EQ(classes.size(), 4u) << "seed " << seed;
    EXPECT_EQ(ids, (std::set<int>{1, 2, 3, 4, 5, 6, 7, 8}));
  }
}

TEST(SynthSceneTest, ColourDistributionIsSharedByAllClasses) {
  // Mean albedo per class over many scenes: no class may stand out, or a
  // colour-only classifier could separate it.
  std::array<double, kNumClasses> sum{};
  std::array<int, kNumClasses> count{};
  for (std::uint64_t seed = 0; seed < 150; ++seed) {
    auto scene = generateScene({}, seed);
    ASSERT_OK(scene.status());
    auto add = [&](ClassId c, const Material& m) {
      sum[c] += (m.albedo_a[0] + m.albedo_a[1] + m.albedo_a[2]) / 3.0;
      ++count[c];
    };
    add(kBackgroundClass, scene->table.material);
    add(kBackgroundClass, scene->room.walls);
    for (const auto& o : scene->objects) add(o.class_id, o.material);
  }
  const double bg_mean = sum[0] / count[0];
  for (int c = 1; c < kNumClasses; ++c) {
    ASSERT_GT(count[c], 100);
    EXPECT_NEAR(sum[c] / count[c], bg_mean, 0.06) << classTable().name(static_cast<ClassId>(c));
  }
}

TEST(SynthSceneTest, MoveAndRemoveObjects) {
  auto scene = generateScene({}, 3);
  ASSERT_OK(scene.status());
  const Eigen::Vector3d target = scene->objects[1].position_W + Eigen::Vector3d(0.1, -0.05, 0.0);
  auto moved = withObjectMoved(*scene, scene->objects[1].instance_id, target);
  ASSERT_OK(moved.status());
  EXPECT_EQ(moved->objects[1].position_W, target);
  EXPECT_EQ(moved->objects[0].position_W, scene->objects[0].position_W);
  EXPECT_EQ(moved->objects[1].yaw_rad, scene->objects[1].yaw_rad);
  EXPECT_STATUS_CODE(withObjectMoved(*scene, 99, target).status(), StatusCode::kNotFound);
  EXPECT_STATUS_CODE(withObjectMoved(*scene, 1, Eigen::Vector3d(NAN, 0, 0)).status(),
                     StatusCode::kInvalidArgument);

  auto removed = withObjectRemoved(*scene, 2);
  ASSERT_OK(removed.status());
  EXPECT_EQ(removed->objects.size(), scene->objects.size() - 1);
  EXPECT_EQ(removed->findObject(2), nullptr);
  EXPECT_NE(removed->findObject(1), nullptr);
  EXPECT_STATUS_CODE(withObjectRemoved(*scene, 42).status(), StatusCode::kNotFound);
}

TEST(SynthSceneTest, SceneValidationNamesTheProblem) {
  auto scene = generateScene({}, 5);
  ASSERT_OK(scene.status());
  Scene bad = *scene;
  bad.objects[0].class_id = kBackgroundClass;
  EXPECT_STATUS_CODE(bad.validate(), StatusCode::kInvalidArgument);
  bad = *scene;
  bad.objects[1].instance_id = bad.objects[0].instance_id;
  EXPECT_STATUS_CODE(bad.validate(), StatusCode::kInvalidArgument);
  bad = *scene;
  bad.objects[0].shape.radius_m = -1.0;
  const Status s = bad.validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("object 1"), std::string::npos) << s.message();
}

// The box must contain the solid and be tight: every face of the box touches
// the shape (checked by sampling points of the shape's surface near each face).
TEST(SynthSceneTest, ObjectBoxContainsTheSolidTightly) {
  auto scene = generateScene({}, 11);
  ASSERT_OK(scene.status());
  for (const auto& o : scene->objects) {
    const Eigen::AlignedBox3d box = objectBoxW(o);
    const Eigen::Isometry3d T_O_W = o.T_W_O().inverse();
    const Eigen::Vector3d lo = box.min(), hi = box.max();
    int inside = 0;
    Eigen::Vector3d seen_lo = hi, seen_hi = lo;
    constexpr int kN = 40;
    for (int i = 0; i <= kN; ++i)
      for (int j = 0; j <= kN; ++j)
        for (int k = 0; k <= kN; ++k) {
          const Eigen::Vector3d p = lo + (hi - lo).cwiseProduct(Eigen::Vector3d(i, j, k) / kN);
          if (testing::sdfShape(o.shape, T_O_W * p) <= 0.0) {
            ++inside;
            seen_lo = seen_lo.cwiseMin(p);
            seen_hi = seen_hi.cwiseMax(p);
          }
        }
    ASSERT_GT(inside, 0);
    // The grid step bounds how close the sampled extremes get to the faces.
    const Eigen::Vector3d step = (hi - lo) / kN;
    const double slack = o.shape.kind == ShapeKind::kMug ? 0.25 : 0.0;  // handle box is rotated
    for (int a = 0; a < 3; ++a) {
      EXPECT_LE(seen_lo[a] - lo[a], 1.01 * step[a] + slack * (hi[a] - lo[a]))
          << shapeName(o.shape.kind) << " axis " << a;
      EXPECT_LE(hi[a] - seen_hi[a], 1.01 * step[a] + slack * (hi[a] - lo[a]))
          << shapeName(o.shape.kind) << " axis " << a;
    }
  }
}

TEST(SynthSceneTest, ObjectsCsvRoundTripAndJsonIsWritten) {
  semmap::testing::TempDir dir;
  auto scene = generateScene({}, 9);
  ASSERT_OK(scene.status());
  ASSERT_OK(writeObjectsCsv(*scene, dir.file("objects.csv")));
  ASSERT_OK(writeObjectsJson(*scene, dir.file("objects.json")));
  auto read = readObjectsCsv(dir.file("objects.csv"));
  ASSERT_OK(read.status());
  const auto truth = groundTruthObjects(*scene);
  ASSERT_EQ(read->size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    EXPECT_EQ((*read)[i].instance_id, truth[i].instance_id);
    EXPECT_EQ((*read)[i].class_id, truth[i].class_id);
    EXPECT_EQ((*read)[i].class_name, truth[i].class_name);
    EXPECT_LT(((*read)[i].centroid_W - truth[i].centroid_W).norm(), 2e-6);
    EXPECT_LT(((*read)[i].box_W.min() - truth[i].box_W.min()).norm(), 2e-6);
    EXPECT_LT(((*read)[i].box_W.max() - truth[i].box_W.max()).norm(), 2e-6);
  }
  std::ifstream json(dir.file("objects.json"));
  const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"instance\": 1"), std::string::npos);
  EXPECT_NE(text.find("\"box_min_W\""), std::string::npos);
  EXPECT_NE(text.find("\"seed\": 9"), std::string::npos);

  {
    std::ofstream broken(dir.file("bad.csv"));
    broken << "instance,class_id,class,cx,cy,cz,min_x,min_y,min_z,max_x,max_y,max_z\n1,1,mug,0,0\n";
  }
  const auto bad = readObjectsCsv(dir.file("bad.csv"));
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("bad.csv:2"), std::string::npos) << bad.status().message();
  EXPECT_STATUS_CODE(readObjectsCsv(dir.file("missing.csv")).status(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace semmap::synth
