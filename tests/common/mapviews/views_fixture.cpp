#include "views_fixture.h"

#include <memory>

#include "semmap/core/check.h"

namespace semmap::testing {

ClassProbabilityImage softTruth(const RgbdFrame& frame, int num_classes, float p_true) {
  ClassProbabilityImage image =
      ClassProbabilityImage::create(frame.labels.cols, frame.labels.rows, num_classes);
  const float p_other = (1.0f - p_true) / static_cast<float>(num_classes - 1);
  for (int y = 0; y < frame.labels.rows; ++y) {
    for (int x = 0; x < frame.labels.cols; ++x) {
      const ClassId c = frame.labels.at<std::uint16_t>(y, x);
      if (c == kIgnoreLabel || !(frame.depth_m.at<float>(y, x) > 0.0f)) continue;
      float* p = image.pixel(x, y);
      for (int k = 0; k < num_classes; ++k) p[k] = k == c ? p_true : p_other;
      image.setPrediction(x, y);
    }
  }
  return image;
}

namespace {

std::unique_ptr<FusedScene> buildScene(int width_px, int height_px) {
  synth::SequenceOptions options;
  options.width_px = width_px;
  options.height_px = height_px;
  options.noise = synth::SensorNoise::exact();
  options.trajectory.kind = synth::TrajectoryKind::kOrbit;
  options.trajectory.num_frames = 24;
  options.scene.num_objects = 6;
  auto sequence = synth::makeSequence(options, 3);
  SEMMAP_CHECK(sequence.isOk()) << sequence.status().toString();
  auto frames = synth::renderAll(*sequence);
  SEMMAP_CHECK(frames.isOk()) << frames.status().toString();
  MapOptions map_options;
  map_options.max_range_m = 10.0f;
  auto map = SemanticMap::create(map_options, synth::classTable());
  SEMMAP_CHECK(map.isOk()) << map.status().toString();
  for (const RgbdFrame& frame : *frames) {
    const Status s = map->integrate(frame, softTruth(frame, synth::kNumClasses, 0.8f));
    SEMMAP_CHECK(s.isOk()) << s.toString();
  }
  auto scene = std::unique_ptr<FusedScene>(
      new FusedScene{std::move(*sequence), std::move(*frames), std::move(*map), std::nullopt});
  // The index points into the map it was built from: build it only once the
  // map has its final address.
  scene->index.emplace(MapIndex::build(scene->map));
  return scene;
}

}  // namespace

const FusedScene& fusedScene() {
  static const std::unique_ptr<FusedScene> scene = buildScene(160, 120);
  return *scene;
}

const FusedScene& fusedRenderScene() {
  static const std::unique_ptr<FusedScene> scene = buildScene(320, 240);
  return *scene;
}

}  // namespace semmap::testing
