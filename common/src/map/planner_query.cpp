#include "semmap/map/planner_query.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>
#include "key_table.h"

namespace semmap {

std::string_view toString(CellState state) {
  switch (state) {
    case CellState::kUnknown:
      return "unknown";
    case CellState::kFree:
      return "free";
    case CellState::kOccupied:
      return "occupied";
  }
  return "?";
}

std::string_view toString(RayOutcome outcome) {
  switch (outcome) {
    case RayOutcome::kOccupied:
      return "occupied";
    case RayOutcome::kUnknown:
      return "unknown";
    case RayOutcome::kMaxRange:
      return "max_range";
    case RayOutcome::kLeftMap:
      return "left_map";
  }
  return "?";
}

Status RayCastOptions::validate() const {
  if (!std::isfinite(max_range_m) || max_range_m <= 0.0 || max_range_m > kMaxMaxRangeM) {
    return invalidArgumentError("ray cast max_range_m = " + std::to_string(max_range_m) +
                                " is not in (0, 1000]");
  }
  return okStatus();
}

namespace {

using internal::kTreeDepth;
constexpr std::int64_t kKeyCenter = 32768;
constexpr std::int64_t kKeyLimit = 65536;

using Key = std::array<std::int64_t, 3>;

/// OctoMap's coordToKey (floor(c / resolution) + 2^15) for a double
/// coordinate; false outside the addressable cube.
bool toKey(const Eigen::Vector3d& p, double resolution, Key& key) {
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(p[a])) return false;
    const double k = std::floor(p[a] / resolution) + static_cast<double>(kKeyCenter);
    if (!(k >= 0.0 && k < static_cast<double>(kKeyLimit))) return false;
    key[static_cast<std::size_t>(a)] = static_cast<std::int64_t>(k);
  }
  return true;
}

/// The node holding leaf cell `key` (a leaf or a pruned node above it) and
/// its depth; nullptr when the cell is unknown.
const SemanticOcTreeNode* lookup(const SemanticMap& map, const Key& key, unsigned& depth) {
  const SemanticOcTreeNode* node = map.root();
  depth = 0;
  while (node != nullptr && node->hasChildren()) {
    const unsigned bit = kTreeDepth - 1 - depth;
    const unsigned child = static_cast<unsigned>(
        ((key[0] >> bit) & 1) | (((key[1] >> bit) & 1) << 1) | (((key[2] >> bit) & 1) << 2));
    node = node->child(child);
    if (node == nullptr) return nullptr;
    ++depth;
  }
  return node;
}

Eigen::Vector3d cellCenter(const Key& key, double resolution) {
  return {(static_cast<double>(key[0] - kKeyCenter) + 0.5) * resolution,
          (static_cast<double>(key[1] - kKeyCenter) + 0.5) * resolution,
          (static_cast<double>(key[2] - kKeyCenter) + 0.5) * resolution};
}

// Counts the box's cells under `node`, which covers keys [base, base + size)
// on each axis.
void countRecurs(const SemanticMap& map, const SemanticOcTreeNode* node, const Key& base,
                 std::int64_t size, const Key& lo, const Key& hi, BoxCellCounts& out) {
  std::uint64_t overlap = 1;
  for (std::size_t a = 0; a < 3; ++a) {
    const std::int64_t first = std::max(base[a], lo[a]);
    const std::int64_t last = std::min(base[a] + size - 1, hi[a]);
    if (first > last) return;
    overlap *= static_cast<std::uint64_t>(last - first + 1);
  }
  if (!node->hasChildren()) {
    (map.isOccupied(*node) ? out.occupied : out.free) += overlap;
    return;
  }
  const std::int64_t half = size / 2;
  for (unsigned i = 0; i < 8; ++i) {
    const SemanticOcTreeNode* child_node = node->child(i);
    if (child_node == nullptr) continue;
    const Key child{base[0] + ((i & 1u) ? half : 0), base[1] + ((i & 2u) ? half : 0),
                    base[2] + ((i & 4u) ? half : 0)};
    countRecurs(map, child_node, child, half, lo, hi, out);
  }
}

}  // namespace

Result<PointState> queryPoint(const SemanticMap& map, const Eigen::Vector3d& p_W) {
  const double res = map.voxelSizeM();
  Key key{};
  if (!p_W.allFinite()) return invalidArgumentError("point query: the point is not finite");
  if (!toKey(p_W, res, key)) {
    return invalidArgumentError("point query: the point lies outside the map's addressable cube (" +
                                std::to_string(32768.0 * res) + " m from the origin)");
  }
  PointState out;
  out.free_space_mode = map.options().activeFreeSpaceMode();
  unsigned depth = 0;
  const SemanticOcTreeNode* node = lookup(map, key, depth);
  if (node == nullptr || depth == 0) {
    // depth 0 with a node: an empty root (a map before its first frame).
    out.center_W = cellCenter(key, res);
    out.size_m = res;
    return out;
  }
  out.state = map.isOccupied(*node) ? CellState::kOccupied : CellState::kFree;
  out.occupancy_probability = static_cast<float>(node->getOccupancy());
  const std::int64_t size = std::int64_t{1} << (kTreeDepth - depth);
  Key base{};
  for (std::size_t a = 0; a < 3; ++a) base[a] = key[a] & ~(size - 1);
  out.size_m = static_cast<double>(size) * res;
  for (int a = 0; a < 3; ++a) {
    out.center_W[a] =
        (static_cast<double>(base[static_cast<std::size_t>(a)] - kKeyCenter) + 0.5 * size) * res;
  }
  out.has_observations = node->hasObservations();
  if (out.has_observations) {
    std::vector<float> p(static_cast<std::size_t>(map.numClasses()));
    out.label = map.probabilities(*node, p.data());
    out.label_probability = p[static_cast<std::size_t>(out.label)];
  }
  return out;
}

Result<BoxCellCounts> countCellsInBox(const SemanticMap& map, const Eigen::AlignedBox3d& box_W) {
  if (!box_W.min().allFinite() || !box_W.max().allFinite())
    return invalidArgumentError("box count: the box is not finite");
  if ((box_W.min().array() > box_W.max().array()).any())
    return invalidArgumentError("box count: the box is empty (min > max on an axis)");
  const double res = map.voxelSizeM();
  BoxCellCounts out;
  out.cell_volume_m3 = res * res * res;
  out.free_space_mode = map.options().activeFreeSpaceMode();
  // Cells whose centres (k − 2^15 + 0.5)·res lie in [min, max], clipped to
  // the cube.
  Key lo{};
  Key hi{};
  out.total = 1;
  for (std::size_t a = 0; a < 3; ++a) {
    const int i = static_cast<int>(a);
    const double first = std::ceil(box_W.min()[i] / res - 0.5) + static_cast<double>(kKeyCenter);
    const double last = std::floor(box_W.max()[i] / res - 0.5) + static_cast<double>(kKeyCenter);
    lo[a] = static_cast<std::int64_t>(std::clamp(first, 0.0, static_cast<double>(kKeyLimit)));
    hi[a] = static_cast<std::int64_t>(std::clamp(last, -1.0, static_cast<double>(kKeyLimit - 1)));
    if (lo[a] > hi[a]) {
      out.total = 0;
      return out;
    }
    out.total *= static_cast<std::uint64_t>(hi[a] - lo[a] + 1);
  }
  const SemanticOcTreeNode* root = map.root();
  if (root != nullptr && root->hasChildren())
    countRecurs(map, root, Key{0, 0, 0}, kKeyLimit, lo, hi, out);
  out.unknown = out.total - out.occupied - out.free;
  return out;
}

Result<RayCastResult> castRay(const SemanticMap& map, const Eigen::Vector3d& origin_W,
                              const Eigen::Vector3d& direction_W, const RayCastOptions& options) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (!origin_W.allFinite() || !direction_W.allFinite())
    return invalidArgumentError("ray cast: origin and direction must be finite");
  const double norm = direction_W.norm();
  if (!(norm > 0.0) || !std::isfinite(norm))
    return invalidArgumentError("ray cast: the direction must not be zero");
  const double res = map.voxelSizeM();
  Key cur{};
  if (!toKey(origin_W, res, cur))
    return invalidArgumentError("ray cast: the origin lies outside the map's addressable cube");
  const Eigen::Vector3d dir = direction_W / norm;

  RayCastResult out;
  out.free_space_mode = map.options().activeFreeSpaceMode();
  int step[3];
  double t_max[3];
  double t_delta[3];
  for (int a = 0; a < 3; ++a) {
    const std::size_t i = static_cast<std::size_t>(a);
    if (dir[a] == 0.0) {
      step[a] = 0;
      t_max[a] = std::numeric_limits<double>::infinity();
      t_delta[a] = std::numeric_limits<double>::infinity();
      continue;
    }
    step[a] = dir[a] > 0.0 ? 1 : -1;
    const double border =
        (static_cast<double>(cur[i] - kKeyCenter) + (step[a] > 0 ? 1.0 : 0.0)) * res;
    t_max[a] = (border - origin_W[a]) / dir[a];
    t_delta[a] = res / std::fabs(dir[a]);
  }
  double t_entry = 0.0;
  const auto finish = [&](RayOutcome outcome, double distance) {
    out.outcome = outcome;
    out.distance_m = distance;
    out.end_W = origin_W + distance * dir;
    return out;
  };
  for (;;) {
    ++out.cells_traversed;
    unsigned depth = 0;
    const SemanticOcTreeNode* node = lookup(map, cur, depth);
    if (node != nullptr && depth == 0) node = nullptr;  // an empty root
    if (node != nullptr && map.isOccupied(*node)) {
      out.cell_center_W = cellCenter(cur, res);
      out.occupancy_probability = static_cast<float>(node->getOccupancy());
      return finish(RayOutcome::kOccupied, t_entry);
    }
    if (node == nullptr && options.unknown_stops) {
      out.cell_center_W = cellCenter(cur, res);
      out.occupancy_probability = 0.5f;
      return finish(RayOutcome::kUnknown, t_entry);
    }
    const int a =
        t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    t_entry = t_max[a];
    if (t_entry > options.max_range_m) return finish(RayOutcome::kMaxRange, options.max_range_m);
    cur[static_cast<std::size_t>(a)] += step[a];
    if (cur[static_cast<std::size_t>(a)] < 0 || cur[static_cast<std::size_t>(a)] >= kKeyLimit)
      return finish(RayOutcome::kLeftMap, t_entry);
    t_max[a] += t_delta[a];
  }
}

}  // namespace semmap
