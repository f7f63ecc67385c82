// Calibrated object confidence (issue 22): the logistic regression recovers
// a known probability, survives its text form, and the query ranking uses
// it (and without it nothing changes).
#include "semmap/map/object_calibration.h"

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace semmap {
namespace {

ClassTable table() {
  return ClassTable::create(
             {{0, "background", {0, 0, 0}}, {1, "table", {1, 1, 1}}, {2, "mug", {2, 2, 2}}})
      .value();
}

/// A mug-like object: belief b, n voxels, principal extents e.
MapObject object(float belief, std::size_t voxels, const Eigen::Vector3d& e) {
  MapObject o;
  o.class_id = 2;
  o.class_name = "mug";
  o.mean_belief = belief;
  o.mean_margin = 2.0f * belief - 1.0f;
  o.voxel_count = voxels;
  o.observations = voxels * 10;
  o.max_voxel_observations = 20;
  o.principal_extents_m = e;
  return o;
}

const Eigen::Vector3d kMugExtents(0.14, 0.12, 0.10);

/// Samples whose true probability of being real is a logistic function of
/// the size mismatch (real mugs have the class's size, false objects are
/// flat patches) with label noise: the regression must recover it.
std::vector<CalibrationSample> samples(std::size_t n, std::uint64_t seed,
                                       std::vector<double>* truth_p,
                                       std::vector<MapObject>* objects) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<CalibrationSample> out;
  for (std::size_t i = 0; i < n; ++i) {
    const double thin = 0.02 + 0.10 * u(rng);  // thinnest extent, 2-12 cm
    const Eigen::Vector3d e(0.14, 0.12, thin);
    const MapObject o = object(0.9f, 100, e);
    const ObjectFeatures f = objectFeatures(o, kMugExtents);
    const double p = 1.0 / (1.0 + std::exp(-(3.0 + 4.0 * f[6])));
    CalibrationSample s;
    s.class_id = 2;
    s.features = f;
    s.positive = u(rng) < p;
    out.push_back(s);
    if (truth_p) truth_p->push_back(p);
    if (objects) objects->push_back(o);
  }
  return out;
}

TEST(ObjectCalibration, RecoversAKnownProbability) {
  const std::vector<Eigen::Vector3d> extents = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                                kMugExtents};
  auto cal = ObjectCalibration::fit(table(), extents, samples(4000, 1, nullptr, nullptr));
  ASSERT_TRUE(cal.isOk()) << cal.status().message();
  ASSERT_TRUE(cal->classes()[2].regression.fitted);
  EXPECT_FALSE(cal->classes()[1].regression.fitted) << "no table samples: pooled model";
  std::vector<double> p;
  std::vector<MapObject> objects;
  samples(500, 2, &p, &objects);
  double worst = 0.0;
  for (std::size_t i = 0; i < objects.size(); ++i)
    worst = std::max(worst, std::abs(*cal->confidence(objects[i]) - p[i]));
  EXPECT_LT(worst, 0.08);
  // A flat patch is unlikely, a mug-sized object likely.
  EXPECT_LT(*cal->confidence(object(0.9f, 100, {0.14, 0.12, 0.02})), 0.3);
  EXPECT_GT(*cal->confidence(object(0.9f, 100, {0.14, 0.12, 0.11})), 0.9);
  MapObject chair = object(0.9f, 100, kMugExtents);
  chair.class_name = "chair";
  EXPECT_FALSE(cal->confidence(chair).has_value());
}

TEST(ObjectCalibration, TextRoundTripAndBadFiles) {
  const std::vector<Eigen::Vector3d> extents(3, kMugExtents);
  auto cal = ObjectCalibration::fit(table(), extents, samples(300, 3, nullptr, nullptr));
  ASSERT_TRUE(cal.isOk());
  auto back = ObjectCalibration::parse(cal->toText(), "mem");
  ASSERT_TRUE(back.isOk()) << back.status().message();
  const MapObject o = object(0.8f, 50, {0.15, 0.1, 0.05});
  EXPECT_DOUBLE_EQ(*back->confidence(o), *cal->confidence(o));
  EXPECT_FALSE(ObjectCalibration::parse("", "mem").isOk());
  EXPECT_FALSE(ObjectCalibration::parse("something else 1\n", "mem").isOk());
  EXPECT_FALSE(ObjectCalibration::parse("semmap-object-calibration 2\n", "mem").isOk());
  std::string text = cal->toText();
  EXPECT_FALSE(ObjectCalibration::parse(text.substr(0, text.size() / 2), "mem").isOk());
  EXPECT_FALSE(ObjectCalibration::parse("semmap-object-calibration 1\nfeatures 3\n", "mem").isOk());
  EXPECT_EQ(ObjectCalibration::load("/nonexistent/x.calib").status().code(), StatusCode::kNotFound);
  // Needs both labels.
  std::vector<CalibrationSample> only_true(10);
  for (auto& s : only_true) s.positive = true;
  EXPECT_FALSE(ObjectCalibration::fit(table(), extents, only_true).isOk());
}

// testdata/object_calibration_v1.calib is a format-1 file (11 features,
// before free space in front of an object was one): it loads, scores as
// its 11 weights say, and the new feature does not move its answer.
TEST(ObjectCalibration, FormatOneStillLoads) {
  auto cal = ObjectCalibration::load(std::string(SEMMAP_SOURCE_DIR) +
                                     "/tests/common/mapviews/testdata/object_calibration_v1.calib");
  ASSERT_TRUE(cal.isOk()) << cal.status().message();
  const int mug = cal->findClass("mug");
  ASSERT_GE(mug, 0);
  const ObjectCalibration::Regression& r = cal->classes()[static_cast<std::size_t>(mug)].regression;
  ASSERT_TRUE(r.fitted);
  MapObject o = object(0.85f, 80, {0.15, 0.11, 0.08});
  const ObjectFeatures f = objectFeatures(o, kMugExtents);
  double z = r.bias;
  for (int k = 0; k < kObjectFeatureCountV1; ++k)
    z += r.weights[k] * (f[k] - r.mean[k]) / r.scale[k];
  const double expected = 1.0 / (1.0 + std::exp(-z));
  EXPECT_NEAR(*cal->confidence(o), expected, 1e-12);
  o.free_front_fraction = 0.9f;
  EXPECT_NEAR(*cal->confidence(o), expected, 1e-12);
  // Written again, it is a current-format file with the same answers.
  const std::string text = cal->toText();
  EXPECT_EQ(
      text.rfind("semmap-object-calibration " + std::to_string(ObjectCalibration::kFormatVersion) +
                     "\nfeatures " + std::to_string(kObjectFeatureCount) + "\n",
                 0),
      0u);
  auto again = ObjectCalibration::parse(text, "mem");
  ASSERT_TRUE(again.isOk()) << again.status().message();
  EXPECT_NEAR(*again->confidence(o), expected, 1e-12);
  // A format-1 header with the current feature count is refused.
  std::string wrong = text;
  wrong.replace(0, wrong.find('\n'), "semmap-object-calibration 1");
  EXPECT_FALSE(ObjectCalibration::parse(wrong, "mem").isOk());
}

// Free space in front (feature 11, full_ray_cast maps): when it decides
// which objects are real, the fit learns it.
TEST(ObjectCalibration, LearnsFromFreeSpaceInFront) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<CalibrationSample> s;
  for (int i = 0; i < 3000; ++i) {
    MapObject o = object(0.9f, 100, kMugExtents);
    o.free_front_fraction = static_cast<float>(u(rng));
    const double p = 1.0 / (1.0 + std::exp(-(-4.0 + 8.0 * o.free_front_fraction)));
    s.push_back({2, objectFeatures(o, kMugExtents), u(rng) < p});
  }
  const std::vector<Eigen::Vector3d> extents(3, kMugExtents);
  auto cal = ObjectCalibration::fit(table(), extents, s);
  ASSERT_TRUE(cal.isOk()) << cal.status().message();
  for (const float fff : {0.1f, 0.5f, 0.9f}) {
    MapObject o = object(0.9f, 100, kMugExtents);
    o.free_front_fraction = fff;
    const double p = 1.0 / (1.0 + std::exp(-(-4.0 + 8.0 * fff)));
    EXPECT_NEAR(*cal->confidence(o), p, 0.08) << fff;
  }
}

TEST(RankByConfidence, RanksDropsAndKeepsAll) {
  const std::vector<Eigen::Vector3d> extents(3, kMugExtents);
  auto cal = ObjectCalibration::fit(table(), extents, samples(2000, 4, nullptr, nullptr));
  ASSERT_TRUE(cal.isOk());
  // findObjects' order: the big flat patch first (largest belief mass).
  const std::vector<MapObject> found = {object(0.95f, 400, {0.30, 0.20, 0.02}),
                                        object(0.80f, 60, {0.14, 0.12, 0.11}),
                                        object(0.85f, 80, {0.14, 0.12, 0.07})};
  std::vector<MapObject> none = found;
  auto order = rankByConfidence(nullptr, {}, &none);
  ASSERT_TRUE(order.isOk());
  EXPECT_EQ(*order, (std::vector<std::size_t>{0, 1, 2}));
  EXPECT_FALSE(none[0].confidence.has_value());

  std::vector<MapObject> ranked = found;
  order = rankByConfidence(&*cal, {}, &ranked);
  ASSERT_TRUE(order.isOk());
  ASSERT_FALSE(order->empty());
  EXPECT_EQ(order->front(), 1u) << "the mug-sized object ranks first";
  for (std::size_t k = 0; k < ranked.size(); ++k) {
    EXPECT_GE(*ranked[k].confidence, 0.5f);
    if (k > 0) {
      EXPECT_LE(*ranked[k].confidence, *ranked[k - 1].confidence);
    }
  }
  EXPECT_EQ(std::count(order->begin(), order->end(), 0u), 0) << "the flat patch is dropped";

  ConfidenceOptions all;
  all.all = true;
  std::vector<MapObject> every = found;
  order = rankByConfidence(&*cal, all, &every);
  ASSERT_TRUE(order.isOk());
  EXPECT_EQ(every.size(), 3u);
  EXPECT_EQ(order->back(), 0u);
  ConfidenceOptions bad;
  bad.min_confidence = 1.5;
  EXPECT_FALSE(rankByConfidence(&*cal, bad, &every).isOk());
}

}  // namespace
}  // namespace semmap
