// The object query of a real server with and without a calibration beside
// the session's model (MODEL.calib, docs/views.md "Calibrated object
// confidence"): the same frames streamed into sessions of three copies of
// the tiny forest, one calibrated, one without a calibration and one whose
// calibration file is broken.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

#include "semmap/map/object_calibration.h"
#include "service_fixture.h"

namespace semmap::testing {
namespace {

// A calibration whose pooled regression depends on the voxel count alone:
// confidence = sigmoid(log n − log kHalfVoxels) = n / (n + kHalfVoxels), so
// the expected confidence of every object follows from its voxel count.
constexpr double kHalfVoxels = 40.0;

std::string voxelCountCalibration(const std::vector<std::string>& class_names) {
  std::ostringstream text;
  text.precision(17);
  auto list = [&](const char* name, double first, double rest, int at) {
    text << ' ' << name;
    for (int i = 0; i < kObjectFeatureCountV1; ++i) text << ' ' << (i == at ? first : rest);
  };
  // Format 1 (11 features), as calibrations were written before the
  // free-space feature: the server still reads it.
  text << "semmap-object-calibration 1\nfeatures " << kObjectFeatureCountV1 << '\n';
  for (const std::string& name : class_names) {
    // No regression of its own: the class is known, the pooled model scores it.
    text << "class " << name << " extents 0 0 0 fitted 0 positives 0 negatives 0 bias 0";
    list("mean", 0, 0, -1);
    list("scale", 1, 1, -1);
    list("weights", 0, 0, -1);
    text << '\n';
  }
  text << "pooled fitted 1 positives 20 negatives 20 bias " << -std::log(kHalfVoxels);
  list("mean", 0, 0, -1);
  list("scale", 1, 1, -1);
  list("weights", 1, 0, 2);  // feature 2: log voxel count
  text << '\n';
  return text.str();
}

class CalibratedQueryTest : public ServiceTest {
 protected:
  // Streams the test sequence into a new session of `model`; returns its id.
  std::string streamInto(const std::string& model, const TestSequence& seq) {
    v1::MapOptions map;
    map.set_voxel_size_m(0.02);
    auto info = client_->createSession(model, "", map);
    EXPECT_OK(info.status());
    if (!info.isOk()) return "";
    auto acks = client_->streamFrames(info->session_id(), seq.frames, v1::LABELLING_NONE);
    EXPECT_OK(acks.status());
    return info->session_id();
  }

  Result<v1::QueryObjectsResponse> byClass(const std::string& session, const std::string& name,
                                           std::optional<double> min_confidence = std::nullopt,
                                           bool all = false) {
    v1::QueryObjectsRequest q;
    q.set_session_id(session);
    q.mutable_by_class()->set_class_name(name);
    if (min_confidence) q.mutable_by_class()->set_min_confidence(*min_confidence);
    q.mutable_by_class()->set_all(all);
    return client_->queryObjects(q);
  }
};

TEST_F(CalibratedQueryTest, ConfidenceRanksAndFiltersOnlyWithACalibration) {
  auto seq = testSequence(kFullStreamSeed, 16);
  ASSERT_OK(seq.status());
  std::vector<std::string> names;
  for (const auto& truth : seq->sequence.groundTruth()) names.push_back(truth.class_name);
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  ASSERT_FALSE(names.empty());

  // The same forest three times: calibrated, plain, and with a broken
  // calibration (reported, and the model serves without one).
  std::filesystem::copy_file(model_dir_ + "/tiny.forest", model_dir_ + "/plain.forest");
  std::filesystem::copy_file(model_dir_ + "/tiny.forest", model_dir_ + "/broken.forest");
  std::ofstream(model_dir_ + "/tiny.forest.calib") << voxelCountCalibration(names);
  std::ofstream(model_dir_ + "/broken.forest.calib") << "semmap-object-calibration 1\nclass\n";
  startServer();

  const std::string calibrated = streamInto("tiny", *seq);
  const std::string plain = streamInto("plain", *seq);
  const std::string broken = streamInto("broken", *seq);
  ASSERT_FALSE(calibrated.empty() || plain.empty() || broken.empty());

  std::size_t objects_seen = 0, dropped_seen = 0;
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    // Without a calibration: no confidence, and min_confidence is ignored
    // (the same objects in the same order as without it).
    auto uncal = byClass(plain, name);
    ASSERT_OK(uncal.status());
    for (const std::string& session : {plain, broken}) {
      auto r = byClass(session, name, 0.99);
      ASSERT_OK(r.status());
      EXPECT_FALSE(r->calibrated());
      ASSERT_EQ(r->objects_size(), uncal->objects_size());
      for (int i = 0; i < r->objects_size(); ++i) {
        EXPECT_FALSE(r->objects(i).has_confidence());
        EXPECT_EQ(r->objects(i).voxel_count(), uncal->objects(i).voxel_count());
      }
    }

    // With it: every object carries n / (n + kHalfVoxels), ranked by it.
    auto everything = byClass(calibrated, name, std::nullopt, /*all=*/true);
    ASSERT_OK(everything.status());
    EXPECT_TRUE(everything->calibrated());
    // The same map objects (same frames, same forest), ranked differently.
    EXPECT_EQ(everything->objects_size(), uncal->objects_size());
    std::size_t passing = 0;
    for (int i = 0; i < everything->objects_size(); ++i) {
      const v1::MapObject& o = everything->objects(i);
      ASSERT_TRUE(o.has_confidence());
      const double n = static_cast<double>(o.voxel_count());
      EXPECT_NEAR(o.confidence(), n / (n + kHalfVoxels), 1e-6);  // carried as float
      if (i > 0) {
        EXPECT_GE(everything->objects(i - 1).confidence(), o.confidence());
      }
      if (o.confidence() >= 0.5) ++passing;
    }
    // Default threshold 0.5: exactly the objects of ≥ kHalfVoxels voxels.
    auto by_default = byClass(calibrated, name);
    ASSERT_OK(by_default.status());
    EXPECT_TRUE(by_default->calibrated());
    EXPECT_EQ(static_cast<std::size_t>(by_default->objects_size()), passing);
    for (const v1::MapObject& o : by_default->objects()) {
      EXPECT_GE(o.voxel_count(), static_cast<std::uint64_t>(kHalfVoxels));
    }
    // A stricter threshold keeps a prefix of the ranking.
    auto strict = byClass(calibrated, name, 0.8);
    ASSERT_OK(strict.status());
    ASSERT_LE(strict->objects_size(), by_default->objects_size());
    for (int i = 0; i < strict->objects_size(); ++i) {
      EXPECT_GE(strict->objects(i).confidence(), 0.8);
      EXPECT_EQ(strict->objects(i).voxel_count(), by_default->objects(i).voxel_count());
    }
    objects_seen += everything->objects_size();
    dropped_seen += everything->objects_size() - by_default->objects_size();
  }
  // The scene has both large objects and small fragments, so both the kept
  // and the dropped side of the threshold were exercised.
  EXPECT_GT(objects_seen, dropped_seen);
  EXPECT_GT(dropped_seen, 0u);

  // A bad threshold is the caller's error, calibrated or not.
  EXPECT_STATUS_CODE(byClass(calibrated, names.front(), 1.5).status(),
                     StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap::testing
