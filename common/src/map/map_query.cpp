#include "semmap/map/map_query.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>

#include <Eigen/Eigenvalues>

#include "semmap/core/check.h"
#include "semmap/map/planner_query.h"

namespace semmap {

namespace {

std::uint32_t findRoot(std::vector<std::uint32_t>& parent, std::uint32_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

void unite(std::vector<std::uint32_t>& parent, std::uint32_t a, std::uint32_t b) {
  a = findRoot(parent, a);
  b = findRoot(parent, b);
  if (a == b) return;
  if (a < b) std::swap(a, b);
  parent[a] = b;  // the smaller index is the root: deterministic
}

/// Half of the neighbourhood (the offsets that are lexicographically
/// positive), so each adjacent pair is visited once.
std::vector<std::array<int, 3>> forwardOffsets(int connectivity) {
  std::vector<std::array<int, 3>> offsets;
  for (int dz = -1; dz <= 1; ++dz) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int manhattan = std::abs(dx) + std::abs(dy) + std::abs(dz);
        if (manhattan == 0) continue;
        if (connectivity == 6 && manhattan > 1) continue;
        if (connectivity == 18 && manhattan > 2) continue;
        const bool positive = dz > 0 || (dz == 0 && (dy > 0 || (dy == 0 && dx > 0)));
        if (positive) offsets.push_back({dx, dy, dz});
      }
    }
  }
  return offsets;
}

}  // namespace

Status ObjectQueryOptions::validate() const {
  if (!(min_belief >= 0.0f && min_belief <= 1.0f)) {
    return invalidArgumentError("object query min_belief " + std::to_string(min_belief) +
                                " is not in [0, 1]");
  }
  if (min_voxels < 1) {
    return invalidArgumentError("object query min_voxels " + std::to_string(min_voxels) +
                                " is not ≥ 1");
  }
  if (connectivity != 6 && connectivity != 18 && connectivity != 26) {
    return invalidArgumentError("object query connectivity " + std::to_string(connectivity) +
                                " is not 6, 18 or 26");
  }
  if (!(min_margin >= 0.0f && min_margin <= 1.0f)) {
    return invalidArgumentError("object query min_margin " + std::to_string(min_margin) +
                                " is not in [0, 1]");
  }
  if (!(core_belief >= 0.0f && core_belief <= 1.0f)) {
    return invalidArgumentError("object query core_belief " + std::to_string(core_belief) +
                                " is not in [0, 1]");
  }
  if (!(split_valley >= 0.0f && std::isfinite(split_valley))) {
    return invalidArgumentError("object query split_valley " + std::to_string(split_valley) +
                                " is not ≥ 0");
  }
  if (!(std::isfinite(split_extent_m) && split_extent_m >= 0.0)) {
    return invalidArgumentError("object query split_extent_m " + std::to_string(split_extent_m) +
                                " is not ≥ 0");
  }
  if (halo_voxels < 0) {
    return invalidArgumentError("object query halo_voxels " + std::to_string(halo_voxels) +
                                " is not ≥ 0");
  }
  if (!(std::isfinite(min_extent_m) && min_extent_m >= 0.0)) {
    return invalidArgumentError("object query min_extent_m " + std::to_string(min_extent_m) +
                                " is not ≥ 0");
  }
  if (!(std::isfinite(max_extent_m) && max_extent_m >= 0.0)) {
    return invalidArgumentError("object query max_extent_m " + std::to_string(max_extent_m) +
                                " is not ≥ 0");
  }
  if (!(std::isfinite(min_thickness_m) && min_thickness_m >= 0.0)) {
    return invalidArgumentError("object query min_thickness_m " + std::to_string(min_thickness_m) +
                                " is not ≥ 0");
  }
  if (max_extent_m > 0.0 && max_extent_m < min_extent_m) {
    return invalidArgumentError("object query max_extent_m " + std::to_string(max_extent_m) +
                                " is below min_extent_m " + std::to_string(min_extent_m));
  }
  return okStatus();
}

namespace {

/// findObjects(), optionally also returning each object's voxel indices.
/// The object's views from the map's block records (one lookup per
/// distinct block of its voxels).
// MapObject::free_front_fraction: six leaf lookups a voxel, on the objects
// the query returns only.
void addFreeFront(const MapIndex& index, const std::vector<std::uint32_t>& voxels, MapObject* o) {
  const SemanticMap& map = index.map();
  if (map.options().activeFreeSpaceMode() != FreeSpaceMode::kFullRayCast || voxels.empty()) return;
  const double s = index.voxelSizeM();
  const std::array<Eigen::Vector3d, 6> steps = {
      Eigen::Vector3d(s, 0, 0),  Eigen::Vector3d(-s, 0, 0), Eigen::Vector3d(0, s, 0),
      Eigen::Vector3d(0, -s, 0), Eigen::Vector3d(0, 0, s),  Eigen::Vector3d(0, 0, -s)};
  std::size_t fronted = 0;
  for (const std::uint32_t v : voxels) {
    const Eigen::Vector3d c = index.voxels()[v].center_W.cast<double>();
    for (const Eigen::Vector3d& d : steps) {
      const Result<PointState> state = queryPoint(map, c + d);
      if (state.isOk() && state->state == CellState::kFree) {
        ++fronted;
        break;
      }
    }
  }
  o->free_front_fraction =
      static_cast<float>(static_cast<double>(fronted) / static_cast<double>(voxels.size()));
}

void addViews(const MapIndex& index, const std::vector<std::uint32_t>& voxels, MapObject* o) {
  const SemanticMap& map = index.map();
  if (map.blockViews().empty()) return;
  std::vector<std::uint64_t> blocks;
  blocks.reserve(voxels.size() / 8 + 1);
  for (const std::uint32_t v : voxels) {
    const auto& key = index.voxels()[v].key;
    blocks.push_back(SemanticMap::blockKey(key[0], key[1], key[2]));
  }
  std::sort(blocks.begin(), blocks.end());
  blocks.erase(std::unique(blocks.begin(), blocks.end()), blocks.end());
  double direction[3] = {0.0, 0.0, 0.0};
  double range = 0.0, views = 0.0;
  for (const std::uint64_t b : blocks) {
    const auto it = map.blockViews().find(b);
    if (it == map.blockViews().end()) continue;
    const BlockViews& bv = it->second;
    o->views = std::max(o->views, bv.views);
    for (int a = 0; a < 3; ++a) direction[a] += bv.direction_sum[a];
    range += bv.range_sum_m;
    views += bv.views;
    if (bv.last_sequence > o->last_seen_sequence) {
      o->last_seen_sequence = bv.last_sequence;
      o->last_seen_time_s = bv.last_time_s;
    }
  }
  if (views <= 0.0) return;
  const double mean_length = std::sqrt(direction[0] * direction[0] + direction[1] * direction[1] +
                                       direction[2] * direction[2]) /
                             views;
  o->view_spread_deg =
      static_cast<float>(std::acos(std::clamp(mean_length, 0.0, 1.0)) * 180.0 / M_PI);
  o->mean_range_m = static_cast<float>(range / views);
}

Result<std::vector<MapObject>> computeObjects(
    const MapIndex& index, ClassId class_id, const ObjectQueryOptions& options,
    std::vector<std::vector<std::uint32_t>>* object_voxels) {
  SEMMAP_RETURN_IF_ERROR(options.validate());
  if (class_id >= index.numClasses()) {
    return invalidArgumentError("object query class " + std::to_string(class_id) +
                                " is not in the map's " + std::to_string(index.numClasses()) +
                                " classes");
  }
  const auto& voxels = index.voxels();
  std::vector<std::uint32_t> members;
  for (const std::uint32_t i : index.voxelsOfClass(class_id)) {
    if (voxels[i].confidence < options.min_belief || voxels[i].margin < options.min_margin)
      continue;
    members.push_back(i);
  }
  if (members.empty()) return std::vector<MapObject>{};

  // A member's position from its voxel index: a dense table when the
  // members are a sizeable part of the map (one array read per neighbour),
  // else a binary search (members are in voxel order), so a small class in a
  // big map does not pay for a table the size of the map.
  std::vector<std::int32_t> dense_position;
  if (members.size() * 64 >= voxels.size()) {
    dense_position.assign(voxels.size(), -1);
    for (std::size_t m = 0; m < members.size(); ++m)
      dense_position[members[m]] = static_cast<std::int32_t>(m);
  }
  auto memberPosition = [&](std::int32_t voxel) -> std::int64_t {
    if (!dense_position.empty()) return dense_position[static_cast<std::size_t>(voxel)];
    const auto it =
        std::lower_bound(members.begin(), members.end(), static_cast<std::uint32_t>(voxel));
    if (it == members.end() || *it != static_cast<std::uint32_t>(voxel)) return -1;
    return it - members.begin();
  };
  // Calls visit(position) for each member adjacent to member m through the
  // given offsets.
  MapIndex::Neighbourhood lookup(index);
  auto forEachNeighbour = [&](std::size_t m, const std::vector<std::array<int, 3>>& offsets,
                              auto&& visit) {
    const IndexedVoxel& v = voxels[members[m]];
    for (const auto& d : offsets) {
      const std::int32_t nv = lookup.find(v.key, d[0], d[1], d[2]);
      if (nv < 0) continue;
      if (dense_position.empty()) {
        // Reject cheaply before the binary search.
        const IndexedVoxel& w = voxels[static_cast<std::size_t>(nv)];
        if (w.label != class_id || w.confidence < options.min_belief) continue;
      }
      const std::int64_t pos = memberPosition(nv);
      if (pos >= 0) visit(static_cast<std::size_t>(pos));
    }
  };

  // Without a core threshold every member is a core and this is plain
  // connected components.
  const bool core_halo = options.core_belief > options.min_belief;
  std::vector<char> is_core(members.size(), 1);
  if (core_halo) {
    for (std::size_t m = 0; m < members.size(); ++m)
      is_core[m] = voxels[members[m]].confidence >= options.core_belief;
  }
  std::vector<std::uint32_t> parent(members.size());
  std::iota(parent.begin(), parent.end(), 0u);
  const auto forward = forwardOffsets(options.connectivity);
  const bool valley = !core_halo && options.split_valley > 0.0f;
  std::vector<float> h;     // logit of Bel(c) per member (valley split)
  std::vector<float> peak;  // per group root: the highest logit
  if (valley) {
    // Persistence clustering on the logit of Bel(c): voxels in falling
    // belief order; a voxel joins its processed neighbours' groups, and two
    // groups merge only when the lower peak stands less than split_valley
    // above this (saddle) voxel.
    std::vector<std::array<int, 3>> all = forward;
    for (const auto& d : forward) all.push_back({-d[0], -d[1], -d[2]});
    h.resize(members.size());
    for (std::size_t m = 0; m < members.size(); ++m) {
      const double b = std::clamp<double>(voxels[members[m]].confidence, 4.5e-5, 1.0 - 4.5e-5);
      h[m] = static_cast<float>(std::log(b / (1.0 - b)));
    }
    std::vector<std::uint32_t> order(members.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return h[a] > h[b]; });
    std::vector<char> done(members.size(), 0);
    peak.assign(members.size(), 0.0f);
    std::vector<std::uint32_t> roots;
    for (const std::uint32_t m : order) {
      done[m] = 1;
      roots.clear();
      forEachNeighbour(m, all, [&](std::size_t pos) {
        if (done[pos]) roots.push_back(findRoot(parent, static_cast<std::uint32_t>(pos)));
      });
      std::sort(roots.begin(), roots.end());
      roots.erase(std::unique(roots.begin(), roots.end()), roots.end());
      if (roots.empty()) {
        peak[m] = h[m];
        continue;
      }
      std::stable_sort(roots.begin(), roots.end(),
                       [&](std::uint32_t a, std::uint32_t b) { return peak[a] > peak[b]; });
      const std::uint32_t main_root = roots.front();
      const float main_peak = peak[main_root];
      parent[m] = main_root;
      for (std::size_t r = 1; r < roots.size(); ++r) {
        if (peak[roots[r]] - h[m] < options.split_valley) {
          parent[roots[r]] = main_root;  // a shallow valley: one object
        }
      }
      peak[main_root] = main_peak;
    }
  }
  for (std::size_t m = 0; m < members.size() && !valley; ++m) {
    if (!is_core[m]) continue;
    forEachNeighbour(m, forward, [&](std::size_t pos) {
      if (is_core[pos])
        unite(parent, static_cast<std::uint32_t>(m), static_cast<std::uint32_t>(pos));
    });
  }
  // owner[m]: the member whose root names m's component; -1 = unreached.
  std::vector<std::int32_t> owner(members.size(), -1);
  for (std::size_t m = 0; m < members.size(); ++m) {
    if (is_core[m])
      owner[m] = static_cast<std::int32_t>(findRoot(parent, static_cast<std::uint32_t>(m)));
  }
  if (valley) {
    // A group keeps the voxels within split_valley of its peak: the weak
    // voxels around it (a mug's label smeared onto its table) are the
    // valley's other side, not the object.
    for (std::size_t m = 0; m < members.size(); ++m) {
      const auto r = static_cast<std::size_t>(owner[m]);
      if (h[m] < peak[r] - options.split_valley) owner[m] = -1;
    }
  }
  if (core_halo) {
    // Multi-source breadth-first growth from all cores at once, so a weak
    // voxel joins the core nearest to it in voxel steps (ties: the core
    // reached first in voxel order, deterministic), up to halo_voxels steps.
    std::vector<std::array<int, 3>> all = forward;
    for (const auto& d : forward) all.push_back({-d[0], -d[1], -d[2]});
    std::vector<std::size_t> frontier;
    for (std::size_t m = 0; m < members.size(); ++m) {
      if (is_core[m]) frontier.push_back(m);
    }
    std::vector<std::size_t> next;
    for (int step = 0; step < options.halo_voxels && !frontier.empty(); ++step) {
      next.clear();
      for (const std::size_t m : frontier) {
        forEachNeighbour(m, all, [&](std::size_t pos) {
          if (owner[pos] >= 0) return;
          owner[pos] = owner[m];
          next.push_back(pos);
        });
      }
      frontier.swap(next);
    }
  }

  std::size_t owner_ids = members.size();  // owner values are < this
  if (options.split_extent_m > 0.0) {
    // Geometric split: groups longer than split_extent_m along their
    // principal axis are cut by 2-means, recursively; parts get new ids.
    std::vector<std::vector<std::uint32_t>> groups(members.size());
    for (std::size_t m = 0; m < members.size(); ++m) {
      if (owner[m] >= 0)
        groups[static_cast<std::size_t>(owner[m])].push_back(static_cast<std::uint32_t>(m));
    }
    std::vector<std::vector<std::uint32_t>> todo;
    for (auto& g : groups) {
      if (!g.empty()) todo.push_back(std::move(g));
    }
    std::vector<std::vector<std::uint32_t>> parts;
    while (!todo.empty()) {
      std::vector<std::uint32_t> g = std::move(todo.back());
      todo.pop_back();
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const std::uint32_t m : g) mean += voxels[members[m]].center_W.cast<double>();
      mean /= static_cast<double>(g.size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (const std::uint32_t m : g) {
        const Eigen::Vector3d d = voxels[members[m]].center_W.cast<double>() - mean;
        cov += d * d.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      const Eigen::Vector3d axis = eig.eigenvectors().col(2);
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const std::uint32_t m : g) {
        const double t = axis.dot(voxels[members[m]].center_W.cast<double>() - mean);
        lo = std::min(lo, t);
        hi = std::max(hi, t);
      }
      if (hi - lo + index.voxelSizeM() <= options.split_extent_m ||
          g.size() < 2 * static_cast<std::size_t>(options.min_voxels)) {
        parts.push_back(std::move(g));
        continue;
      }
      // 2-means from the two halves along the axis.
      std::vector<std::uint8_t> side(g.size());
      for (std::size_t i = 0; i < g.size(); ++i)
        side[i] = axis.dot(voxels[members[g[i]]].center_W.cast<double>() - mean) > 0.0 ? 1 : 0;
      for (int iter = 0; iter < 20; ++iter) {
        Eigen::Vector3d c[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
        std::size_t n[2] = {0, 0};
        for (std::size_t i = 0; i < g.size(); ++i) {
          c[side[i]] += voxels[members[g[i]]].center_W.cast<double>();
          ++n[side[i]];
        }
        if (n[0] == 0 || n[1] == 0) break;
        c[0] /= static_cast<double>(n[0]);
        c[1] /= static_cast<double>(n[1]);
        bool changed = false;
        for (std::size_t i = 0; i < g.size(); ++i) {
          const Eigen::Vector3d p = voxels[members[g[i]]].center_W.cast<double>();
          const std::uint8_t s2 = (p - c[1]).squaredNorm() < (p - c[0]).squaredNorm() ? 1 : 0;
          changed |= s2 != side[i];
          side[i] = s2;
        }
        if (!changed) break;
      }
      std::vector<std::uint32_t> a, b;
      for (std::size_t i = 0; i < g.size(); ++i) (side[i] ? b : a).push_back(g[i]);
      if (a.empty() || b.empty()) {
        parts.push_back(std::move(g));
        continue;
      }
      todo.push_back(std::move(a));
      todo.push_back(std::move(b));
    }
    // Parts in the order of their first member, so ids are deterministic.
    std::sort(parts.begin(), parts.end(), [](const auto& x, const auto& y) {
      return *std::min_element(x.begin(), x.end()) < *std::min_element(y.begin(), y.end());
    });
    for (std::size_t k = 0; k < parts.size(); ++k) {
      for (const std::uint32_t m : parts[k]) owner[m] = static_cast<std::int32_t>(k);
    }
    owner_ids = std::max(owner_ids, parts.size());
  }

  struct Accumulator {
    std::size_t count = 0;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::AlignedBox3d box;
    double belief_sum = 0.0;
    float belief_max = 0.0f;
    double margin_sum = 0.0;
    std::uint64_t observations = 0;
    std::uint32_t max_observations = 0;
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();  // Σ c cᵀ
  };
  std::vector<std::int32_t> component_of(owner_ids, -1);
  std::vector<Accumulator> components;
  const double half = 0.5 * index.voxelSizeM();
  for (std::size_t m = 0; m < members.size(); ++m) {
    if (owner[m] < 0) continue;
    const auto root = static_cast<std::size_t>(owner[m]);
    if (component_of[root] < 0) {
      component_of[root] = static_cast<std::int32_t>(components.size());
      components.emplace_back();
    }
    Accumulator& acc = components[static_cast<std::size_t>(component_of[root])];
    const IndexedVoxel& v = voxels[members[m]];
    const Eigen::Vector3d c = v.center_W.cast<double>();
    ++acc.count;
    acc.sum += c;
    acc.box.extend(c - Eigen::Vector3d::Constant(half));
    acc.box.extend(c + Eigen::Vector3d::Constant(half));
    acc.belief_sum += v.confidence;
    acc.belief_max = std::max(acc.belief_max, v.confidence);
    acc.margin_sum += v.margin;
    acc.observations += v.observations;
    acc.max_observations = std::max<std::uint32_t>(acc.max_observations, v.observations);
    acc.outer += c * c.transpose();
  }
  std::vector<std::vector<std::uint32_t>> component_voxels(components.size());
  for (std::size_t m = 0; m < members.size(); ++m) {
    if (owner[m] < 0) continue;
    component_voxels[static_cast<std::size_t>(component_of[static_cast<std::size_t>(owner[m])])]
        .push_back(members[m]);
  }
  // Extents along the principal axes of the centres (largest first): the
  // spread of the projections plus one voxel, as box_W adds the cubes.
  auto principalExtents = [&](const Accumulator& acc,
                              const std::vector<std::uint32_t>& of_component) {
    const Eigen::Vector3d mean = acc.sum / static_cast<double>(acc.count);
    const Eigen::Matrix3d cov =
        acc.outer / static_cast<double>(acc.count) - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
    const Eigen::Matrix3d axes = solver.eigenvectors();  // columns, eigenvalues ascending
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (const std::uint32_t i : of_component) {
      const Eigen::Vector3d p = axes.transpose() * (voxels[i].center_W.cast<double>() - mean);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    // Sorted by length, not by variance: a thin shell can spread more along
    // an axis of lower variance.
    Eigen::Vector3d e = (hi - lo).array() + index.voxelSizeM();
    std::sort(e.data(), e.data() + 3, std::greater<double>());
    return e;
  };
  const std::string name = index.map().classTable().name(class_id);
  const double voxel_volume = std::pow(index.voxelSizeM(), 3);
  std::vector<MapObject> objects;
  std::vector<std::size_t> source;  // component of each object
  for (std::size_t k = 0; k < components.size(); ++k) {
    const Accumulator& acc = components[k];
    if (acc.count < static_cast<std::size_t>(options.min_voxels)) continue;
    const double extent = acc.box.sizes().maxCoeff();
    if (extent < options.min_extent_m) continue;
    if (options.max_extent_m > 0.0 && extent > options.max_extent_m) continue;
    const Eigen::Vector3d principal = principalExtents(acc, component_voxels[k]);
    if (principal.z() < options.min_thickness_m) continue;
    source.push_back(k);
    MapObject o;
    o.class_id = class_id;
    o.class_name = name;
    o.centroid_W = acc.sum / static_cast<double>(acc.count);
    o.box_W = acc.box;
    o.voxel_count = acc.count;
    o.volume_m3 = static_cast<double>(acc.count) * voxel_volume;
    o.mean_belief = static_cast<float>(acc.belief_sum / static_cast<double>(acc.count));
    o.max_belief = acc.belief_max;
    o.score = acc.belief_sum;
    o.mean_margin = static_cast<float>(acc.margin_sum / static_cast<double>(acc.count));
    o.observations = acc.observations;
    o.principal_extents_m = principal;
    o.max_voxel_observations = acc.max_observations;
    addViews(index, component_voxels[k], &o);
    addFreeFront(index, component_voxels[k], &o);
    objects.push_back(std::move(o));
  }
  std::vector<std::size_t> order(objects.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t ia, std::size_t ib) {
    const MapObject& a = objects[ia];
    const MapObject& b = objects[ib];
    if (a.score != b.score) return a.score > b.score;
    return std::lexicographical_compare(a.centroid_W.data(), a.centroid_W.data() + 3,
                                        b.centroid_W.data(), b.centroid_W.data() + 3);
  });
  if (options.max_objects > 0 && order.size() > options.max_objects)
    order.resize(options.max_objects);
  std::vector<MapObject> sorted;
  sorted.reserve(order.size());
  for (const std::size_t i : order) {
    sorted.push_back(std::move(objects[i]));
    if (object_voxels != nullptr) object_voxels->push_back(std::move(component_voxels[source[i]]));
  }
  return sorted;
}

}  // namespace

Result<std::vector<MapObject>> findObjects(const MapIndex& index, ClassId class_id,
                                           const ObjectQueryOptions& options) {
  return computeObjects(index, class_id, options, nullptr);
}

Result<std::vector<MapObject>> findObjects(const MapIndex& index, ClassId class_id,
                                           const ObjectQueryOptions& options,
                                           std::vector<std::vector<std::uint32_t>>* object_voxels) {
  SEMMAP_CHECK(object_voxels != nullptr) << "findObjects: object_voxels must not be null";
  object_voxels->clear();
  return computeObjects(index, class_id, options, object_voxels);
}

Result<std::vector<float>> classDistributionAt(const MapIndex& index, const Eigen::Vector3d& p_W) {
  if (!p_W.allFinite()) return invalidArgumentError("class distribution query point is not finite");
  const std::int32_t v = index.findPoint(p_W);
  if (v < 0) {
    return notFoundError("no occupied, observed voxel at (" + std::to_string(p_W.x()) + ", " +
                         std::to_string(p_W.y()) + ", " + std::to_string(p_W.z()) + ")");
  }
  std::vector<float> p(static_cast<std::size_t>(index.numClasses()));
  index.map().probabilities(*index.voxels()[static_cast<std::size_t>(v)].node, p.data());
  return p;
}

Result<MapObject> nearestObject(const MapIndex& index, ClassId class_id, const Eigen::Vector3d& p_W,
                                const ObjectQueryOptions& options, double* distance_m) {
  if (!p_W.allFinite()) return invalidArgumentError("nearest object query point is not finite");
  ObjectQueryOptions all = options;
  all.max_objects = 0;
  std::vector<std::vector<std::uint32_t>> members;
  SEMMAP_ASSIGN_OR_RETURN(std::vector<MapObject> objects,
                          computeObjects(index, class_id, all, &members));
  if (objects.empty()) {
    return notFoundError("the map holds no object of class " +
                         index.map().classTable().name(class_id));
  }
  // Visit objects by the distance to their box (a lower bound of the
  // distance to their voxels) and stop once no box can beat the best.
  std::vector<std::size_t> order(objects.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::vector<double> box_distance(objects.size());
  for (std::size_t o = 0; o < objects.size(); ++o)
    box_distance[o] = objects[o].box_W.exteriorDistance(p_W);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return box_distance[a] != box_distance[b] ? box_distance[a] < box_distance[b] : a < b;
  });
  double best = std::numeric_limits<double>::infinity();
  std::size_t best_object = order.front();
  for (const std::size_t o : order) {
    if (box_distance[o] > best) break;
    for (const std::uint32_t i : members[o]) {
      const double d = (index.voxels()[i].center_W.cast<double>() - p_W).norm();
      if (d < best) {
        best = d;
        best_object = o;
      }
    }
  }
  if (distance_m != nullptr) *distance_m = best;
  return objects[best_object];
}

Result<ClassHistogram> classHistogram(const MapIndex& index, const Eigen::AlignedBox3d& box_W,
                                      float min_belief) {
  if (box_W.isEmpty() || !box_W.min().allFinite() || !box_W.max().allFinite()) {
    return invalidArgumentError("class histogram box is empty or not finite");
  }
  if (!(min_belief >= 0.0f && min_belief <= 1.0f)) {
    return invalidArgumentError("class histogram min_belief " + std::to_string(min_belief) +
                                " is not in [0, 1]");
  }
  ClassHistogram h;
  const std::size_t n = static_cast<std::size_t>(index.numClasses());
  h.voxels.assign(n, 0);
  h.belief_mass.assign(n, 0.0);
  const Eigen::AlignedBox3f box = box_W.cast<float>();
  auto visitBlock = [&](const MapIndex::Block& block) {
    const bool inside = box.contains(block.min_W) && box.contains(block.max_W);
    for (std::uint32_t i = block.first; i < block.first + block.count; ++i) {
      const IndexedVoxel& v = index.voxels()[i];
      if (!inside && !box.contains(v.center_W)) continue;
      if (v.confidence < min_belief) continue;
      ++h.voxels[v.label];
      h.belief_mass[v.label] += v.confidence;
      ++h.total;
    }
  };
  // Enumerate the box's block keys when they are fewer than the map's
  // blocks; otherwise scan the block list.
  std::array<std::uint32_t, 3> kmin, kmax;
  const Eigen::Vector3d lo = box_W.min().cwiseMax(Eigen::Vector3d::Constant(-1e6));
  const Eigen::Vector3d hi = box_W.max().cwiseMin(Eigen::Vector3d::Constant(1e6));
  const bool keys_ok = index.pointToKey(lo, kmin) && index.pointToKey(hi, kmax);
  double box_blocks = 1.0;
  if (keys_ok) {
    for (int a = 0; a < 3; ++a) {
      box_blocks *=
          static_cast<double>((kmax[static_cast<std::size_t>(a)] >> MapIndex::kBlockShift) -
                              (kmin[static_cast<std::size_t>(a)] >> MapIndex::kBlockShift) + 1);
    }
  }
  const auto& blocks = index.blocks();
  if (keys_ok && box_blocks < static_cast<double>(blocks.size())) {
    for (std::uint32_t bz = kmin[2] >> MapIndex::kBlockShift;
         bz <= (kmax[2] >> MapIndex::kBlockShift); ++bz) {
      for (std::uint32_t by = kmin[1] >> MapIndex::kBlockShift;
           by <= (kmax[1] >> MapIndex::kBlockShift); ++by) {
        for (std::uint32_t bx = kmin[0] >> MapIndex::kBlockShift;
             bx <= (kmax[0] >> MapIndex::kBlockShift); ++bx) {
          const std::int32_t* slots = index.blockSlots(bx, by, bz);
          if (slots == nullptr) continue;
          // The first non-empty slot names a voxel of the block; its block
          // record follows from the voxel order.
          for (int s = 0; s < MapIndex::kBlockVoxels; ++s) {
            if (slots[s] < 0) continue;
            const auto it = std::upper_bound(
                blocks.begin(), blocks.end(), static_cast<std::uint32_t>(slots[s]),
                [](std::uint32_t v, const MapIndex::Block& b) { return v < b.first; });
            visitBlock(*(it - 1));
            break;
          }
        }
      }
    }
  } else {
    for (const MapIndex::Block& block : blocks) {
      if (block.max_W.x() < box.min().x() || block.min_W.x() > box.max().x() ||
          block.max_W.y() < box.min().y() || block.min_W.y() > box.max().y() ||
          block.max_W.z() < box.min().z() || block.min_W.z() > box.max().z()) {
        continue;
      }
      visitBlock(block);
    }
  }
  return h;
}

}  // namespace semmap
