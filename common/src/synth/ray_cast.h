#pragma once

// Analytic ray casting against the scene primitives. Internal to the synth
// module: the public entry point is renderFrame().

#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/synth/scene.h"

namespace semmap::internal {

using synth::kBackgroundClass;
using synth::Material;
using synth::ObjectShape;
using synth::Room;
using synth::Scene;
using synth::SceneObject;
using synth::ShapeKind;
using synth::Table;

struct SurfaceHit {
  double t = std::numeric_limits<double>::infinity();   ///< ray parameter
  Eigen::Vector3d normal_W = Eigen::Vector3d::UnitZ();  ///< unit, outward of the solid
  Eigen::Vector3d p_texture = Eigen::Vector3d::Zero();  ///< point in the texture frame
  const Material* material = nullptr;
  ClassId class_id = kIgnoreLabel;
  std::uint16_t instance_id = 0;
};

/// Prepared scene for repeated ray queries. Holds a reference to `scene`,
/// which must outlive it. cast() is const and thread safe.
class RayCaster {
 public:
  explicit RayCaster(const Scene& scene);

  /// First surface along o_W + t·d_W with t > t_min (d_W need not be unit;
  /// t is in units of |d_W|). False when nothing is hit.
  bool cast(const Eigen::Vector3d& o_W, const Eigen::Vector3d& d_W, double t_min,
            SurfaceHit& hit) const;

 private:
  struct PreparedObject {
    const SceneObject* object;
    Eigen::Matrix3d R_O_W;  ///< world → object rotation
    Eigen::Matrix3d R_W_O;
    Eigen::Vector3d lo_W, hi_W;  ///< world bounding box (ray culling)
  };
  const Scene& scene_;
  std::vector<PreparedObject> objects_;
  Eigen::Vector3d cluster_lo_W_, cluster_hi_W_;  ///< table and objects
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> table_boxes_W_;
};

/// Hit of one object shape in its own frame: nearest t in (t_min, t_max)
/// with the outward normal n_O (not normalised). Exposed for tests.
bool hitShape(const ObjectShape& shape, const Eigen::Vector3d& o_O, const Eigen::Vector3d& d_O,
              double t_min, double t_max, double& t, Eigen::Vector3d& n_O);

}  // namespace semmap::internal
