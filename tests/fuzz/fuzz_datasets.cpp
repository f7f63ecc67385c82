// The dataset text parsers fed from memory, exactly as the readers use them
// on a file's contents: TUM list files (rgb.txt, depth.txt, label.txt) and
// the timestamp association over them, TUM trajectories (groundtruth.txt),
// our camera.txt, the 3x3 intrinsics matrix and the 4x4 pose matrix of the
// frame-NNNNNN layout. The first byte picks the parser; the rest is the file.
#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "fuzz_target.h"
#include "semmap/core/check.h"
#include "semmap/datasets/camera_file.h"
#include "semmap/datasets/frames_reader.h"
#include "semmap/datasets/tum_reader.h"

namespace {
using namespace semmap;

void checkRotation(const Eigen::Isometry3d& T, const char* what) {
  const Eigen::Matrix3d R = T.linear();
  SEMMAP_CHECK(T.translation().allFinite()) << what << ": accepted a non-finite translation";
  SEMMAP_CHECK(((R.transpose() * R) - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6)
      << what << ": accepted a rotation that is not orthonormal";
  SEMMAP_CHECK(std::abs(R.determinant() - 1.0) < 1e-6) << what << ": accepted a reflection";
}

void fuzzList(std::string_view text) {
  Result<std::vector<TumListEntry>> list = parseTumList(text, "fuzz.txt");
  if (!list.isOk()) return;
  std::vector<double> stamps;
  for (const TumListEntry& e : *list) {
    SEMMAP_CHECK(std::isfinite(e.timestamp_s)) << "accepted a non-finite timestamp";
    SEMMAP_CHECK(!e.file.empty() && e.line >= 1) << "an entry without file or line";
    stamps.push_back(e.timestamp_s);
  }
  SEMMAP_CHECK(std::is_sorted(stamps.begin(), stamps.end())) << "entries not sorted";
  // Associate the list with itself shifted by 10 ms, as depth to colour: every
  // match is in range, within the tolerance, and one-to-one when asked.
  std::vector<double> shifted = stamps;
  for (double& s : shifted) s += 0.01;
  constexpr double kTolerance = 0.02;
  for (bool one_to_one : {false, true}) {
    const auto match = associateTimestamps(stamps, shifted, kTolerance, one_to_one);
    SEMMAP_CHECK(match.size() == stamps.size()) << "one answer per reference stamp";
    std::set<std::size_t> used;
    for (std::size_t i = 0; i < match.size(); ++i) {
      if (!match[i]) continue;
      SEMMAP_CHECK(*match[i] < shifted.size()) << "match out of range";
      SEMMAP_CHECK(std::abs(shifted[*match[i]] - stamps[i]) <= kTolerance + 1e-6)
          << "match beyond the tolerance";
      if (one_to_one) SEMMAP_CHECK(used.insert(*match[i]).second) << "candidate used twice";
    }
  }
}

void fuzzTrajectory(std::string_view text) {
  Result<std::vector<TumPoseEntry>> poses = parseTumTrajectory(text, "groundtruth.txt");
  if (!poses.isOk()) return;
  for (std::size_t i = 0; i < poses->size(); ++i) {
    SEMMAP_CHECK(std::isfinite((*poses)[i].timestamp_s)) << "accepted a non-finite timestamp";
    if (i > 0) SEMMAP_CHECK((*poses)[i - 1].timestamp_s <= (*poses)[i].timestamp_s) << "unsorted";
    checkRotation((*poses)[i].T_W_C, "trajectory");
  }
}

void fuzzCameraText(std::string_view text) {
  Result<PinholeCamera> camera = parseCameraText(text, "camera.txt");
  if (!camera.isOk()) return;
  // What the writer makes of an accepted camera reads back as the same camera.
  Result<PinholeCamera> again = parseCameraText(cameraToText(*camera), "again");
  SEMMAP_CHECK(again.isOk()) << "an accepted camera does not round-trip: "
                             << again.status().toString();
  const auto& a = camera->intrinsics();
  const auto& b = again->intrinsics();
  SEMMAP_CHECK(a.width_px == b.width_px && a.height_px == b.height_px && a.fx == b.fx &&
               a.fy == b.fy && a.cx == b.cx && a.cy == b.cy && a.distortion == b.distortion)
      << "camera.txt round trip changed the intrinsics";
}

void fuzzIntrinsicsMatrix(std::string_view text) {
  Result<PinholeCamera> camera = parseIntrinsicsMatrix(text, 640, 480, "camera-intrinsics.txt");
  if (!camera.isOk()) return;
  SEMMAP_CHECK(camera->width() == 640 && camera->height() == 480) << "size not the caller's";
  SEMMAP_CHECK(std::isfinite(camera->fx()) && camera->fx() > 0 && std::isfinite(camera->fy()) &&
               camera->fy() > 0)
      << "accepted a focal length that is not finite and positive";
}

void fuzzPoseMatrix(std::string_view text) {
  Result<Eigen::Isometry3d> T = parsePoseMatrix(text, "frame-000000.pose.txt");
  if (!T.isOk()) return;
  checkRotation(*T, "pose matrix");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view text = semmap::fuzz::asText(data + 1, size - 1);
  switch (data[0] % 5) {
    case 0:
      fuzzList(text);
      break;
    case 1:
      fuzzTrajectory(text);
      break;
    case 2:
      fuzzCameraText(text);
      break;
    case 3:
      fuzzIntrinsicsMatrix(text);
      break;
    default:
      fuzzPoseMatrix(text);
      break;
  }
  return 0;
}
