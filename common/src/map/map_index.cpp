#include "semmap/map/map_index.h"

#include <algorithm>
#include <cmath>

#include <octomap/OcTreeKey.h>
#include "key_table.h"

namespace semmap {

namespace {

using internal::kTreeDepth;
constexpr int kKeyCenter = 32768;

std::uint64_t packBlockKey(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) {
  return static_cast<std::uint64_t>(bx) | (static_cast<std::uint64_t>(by) << 16) |
         (static_cast<std::uint64_t>(bz) << 32);
}

std::size_t hashSlot(std::uint64_t key, int shift) {
  return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift);
}

struct Collector {
  const SemanticMap& map;
  int num_classes;
  std::vector<IndexedVoxel>& out;
  std::vector<float> probabilities = std::vector<float>(kMaxMapClasses);

  void add(const SemanticOcTreeNode* node, std::uint32_t kx, std::uint32_t ky, std::uint32_t kz,
           ClassId label, float confidence, float margin) {
    IndexedVoxel v;
    v.key = {static_cast<std::uint16_t>(kx), static_cast<std::uint16_t>(ky),
             static_cast<std::uint16_t>(kz)};
    v.label = label;
    v.confidence = confidence;
    v.margin = margin;
    v.observations = static_cast<std::uint16_t>(node->observationCount());
    const double res = map.voxelSizeM();
    v.center_W =
        Eigen::Vector3f(static_cast<float>((static_cast<double>(kx) - kKeyCenter + 0.5) * res),
                        static_cast<float>((static_cast<double>(ky) - kKeyCenter + 0.5) * res),
                        static_cast<float>((static_cast<double>(kz) - kKeyCenter + 0.5) * res));
    v.node = node;
    out.push_back(v);
  }

  void recurse(const SemanticOcTreeNode* node, unsigned depth, const octomap::OcTreeKey& key) {
    if (node->hasChildren()) {
      // An inner node's occupancy is the max of its children's: below the
      // threshold nothing under it is occupied (the free space of a
      // full-ray-cast map), so the walk stays proportional to the surface.
      if (!map.isOccupied(*node)) return;
      const octomap::key_type offset = static_cast<octomap::key_type>(kKeyCenter >> (depth + 1));
      for (unsigned i = 0; i < 8; ++i) {
        const SemanticOcTreeNode* child = node->child(i);
        if (child == nullptr) continue;
        octomap::OcTreeKey child_key;
        octomap::computeChildKey(i, offset, key, child_key);
        recurse(child, depth + 1, child_key);
      }
      return;
    }
    if (!node->hasObservations() || !map.isOccupied(*node)) return;
    const int label = map.probabilities(*node, probabilities.data());
    const float confidence = probabilities[static_cast<std::size_t>(label)];
    float runner_up = 0.0f;
    for (int c = 0; c < num_classes; ++c) {
      if (c != label) runner_up = std::max(runner_up, probabilities[static_cast<std::size_t>(c)]);
    }
    const float margin = std::max(0.0f, confidence - runner_up);
    if (depth == kTreeDepth) {
      add(node, key[0], key[1], key[2], static_cast<ClassId>(label), confidence, margin);
      return;
    }
    // A pruned leaf at `depth` with centre key k covers keys
    // [k − half, k + half − 1], half = 2^(15 − depth).
    const std::uint32_t half = 1u << (kTreeDepth - 1 - depth);
    for (std::uint32_t x = key[0] - half; x < key[0] + half; ++x) {
      for (std::uint32_t y = key[1] - half; y < key[1] + half; ++y) {
        for (std::uint32_t z = key[2] - half; z < key[2] + half; ++z) {
          add(node, x, y, z, static_cast<ClassId>(label), confidence, margin);
        }
      }
    }
  }
};

}  // namespace

MapIndex MapIndex::build(const SemanticMap& map) {
  MapIndex index;
  index.map_ = &map;
  index.resolution_ = map.voxelSizeM();
  index.inv_resolution_ = 1.0 / index.resolution_;
  index.num_classes_ = map.numClasses();
  index.by_class_.assign(static_cast<std::size_t>(index.num_classes_), {});

  std::vector<IndexedVoxel> voxels;
  voxels.reserve(map.counts().occupied_voxels);
  if (const SemanticOcTreeNode* root = map.root()) {
    Collector collector{map, index.num_classes_, voxels};
    const octomap::OcTreeKey root_key(kKeyCenter, kKeyCenter, kKeyCenter);
    collector.recurse(root, 0, root_key);
  }

  // Group by block (block-major, then voxel order inside the block), so a
  // block's voxels are contiguous.
  auto blockOf = [](const IndexedVoxel& v) {
    return packBlockKey(v.key[0] >> kBlockShift, v.key[1] >> kBlockShift, v.key[2] >> kBlockShift);
  };
  std::sort(voxels.begin(), voxels.end(), [&](const IndexedVoxel& a, const IndexedVoxel& b) {
    const std::uint64_t ba = blockOf(a);
    const std::uint64_t bb = blockOf(b);
    if (ba != bb) return ba < bb;
    return a.key < b.key;
  });
  index.voxels_ = std::move(voxels);

  const float block_m = static_cast<float>(index.resolution_ * kBlockSide);
  for (std::size_t i = 0; i < index.voxels_.size();) {
    const std::uint64_t bk = blockOf(index.voxels_[i]);
    std::size_t j = i;
    while (j < index.voxels_.size() && blockOf(index.voxels_[j]) == bk) ++j;
    Block block;
    const IndexedVoxel& v = index.voxels_[i];
    block.block_key = {static_cast<std::uint16_t>(v.key[0] >> kBlockShift),
                       static_cast<std::uint16_t>(v.key[1] >> kBlockShift),
                       static_cast<std::uint16_t>(v.key[2] >> kBlockShift)};
    block.first = static_cast<std::uint32_t>(i);
    block.count = static_cast<std::uint32_t>(j - i);
    for (int a = 0; a < 3; ++a) {
      const double first_key =
          static_cast<double>(block.block_key[static_cast<std::size_t>(a)]) * kBlockSide;
      block.min_W[a] = static_cast<float>((first_key - kKeyCenter) * index.resolution_);
      block.max_W[a] = block.min_W[a] + block_m;
    }
    index.blocks_.push_back(block);
    i = j;
  }

  index.block_slots_.assign(index.blocks_.size() * kBlockVoxels, -1);
  std::size_t capacity = 16;
  while (capacity < index.blocks_.size() * 2) capacity *= 2;
  int shift = 64;
  for (std::size_t c = capacity; c > 1; c >>= 1) --shift;
  index.hash_keys_.assign(capacity, ~std::uint64_t{0});
  index.hash_values_.assign(capacity, -1);
  index.hash_shift_ = shift;
  for (std::size_t b = 0; b < index.blocks_.size(); ++b) {
    const Block& block = index.blocks_[b];
    const std::uint64_t bk =
        packBlockKey(block.block_key[0], block.block_key[1], block.block_key[2]);
    std::size_t s = hashSlot(bk, shift);
    while (index.hash_values_[s] >= 0) s = (s + 1) & (capacity - 1);
    index.hash_keys_[s] = bk;
    index.hash_values_[s] = static_cast<std::int32_t>(b);
    std::int32_t* slots = index.block_slots_.data() + b * kBlockVoxels;
    for (std::uint32_t i = block.first; i < block.first + block.count; ++i) {
      const IndexedVoxel& v = index.voxels_[i];
      const int local = (v.key[0] & (kBlockSide - 1)) |
                        ((v.key[1] & (kBlockSide - 1)) << kBlockShift) |
                        ((v.key[2] & (kBlockSide - 1)) << (2 * kBlockShift));
      slots[local] = static_cast<std::int32_t>(i);
      index.by_class_[v.label].push_back(i);
    }
  }
  return index;
}

namespace {

/// A rim is looked for along axes whose normal component is below this
/// (the axis is within 45° of the surface's plane).
constexpr float kRimAxisMaxNormal = 0.7071f;
/// Slack (voxels) added to the estimated rim: the mean's quantisation and
/// uneven sampling, and a hole costs more than a sliver of spill.
constexpr float kRimMargin = 0.1f;

std::uint8_t toExtent(float f) {
  const float scaled = f * 255.0f;
  if (!(scaled > 0.0f)) return 0;
  if (scaled >= 255.0f) return 255;
  return static_cast<std::uint8_t>(scaled + 0.5f);
}

}  // namespace

const std::vector<VoxelSurfel>& MapIndex::surfels() const {
  std::call_once(surfels_->once, [this] { computeSurfels(surfels_->surfels); });
  return surfels_->surfels;
}

void MapIndex::computeSurfels(std::vector<VoxelSurfel>& surfels_out) const {
  std::vector<VoxelSurfel>& out = surfels_out;
  out.resize(voxels_.size());
  const float res = static_cast<float>(resolution_);
  for (std::size_t i = 0; i < voxels_.size(); ++i) {
    const IndexedVoxel& v = voxels_[i];
    const Eigen::Vector3f offset(v.node->meanOffset(0), v.node->meanOffset(1),
                                 v.node->meanOffset(2));
    out[i].point_W = v.center_W + (offset - Eigen::Vector3f::Constant(0.5f)) * res;
  }
  // Plane fit per voxel over the mean points of its 27-neighbourhood
  // (voxel order is block-major, as Neighbourhood wants).
  Neighbourhood near(*this);
  for (std::size_t i = 0; i < voxels_.size(); ++i) {
    const IndexedVoxel& v = voxels_[i];
    const Eigen::Vector3f origin = out[i].point_W;
    float sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
    int count = 0;
    // Per axis: bit 0 = a neighbour one step below, bit 1 = one step above.
    int sides[3] = {0, 0, 0};
    for (int n = 0; n < 27; ++n) {
      const int dx = n % 3 - 1, dy = (n / 3) % 3 - 1, dz = n / 9 - 1;
      const std::int32_t j = near.find(v.key, dx, dy, dz);
      if (j < 0) continue;
      if (dx != 0) sides[0] |= dx < 0 ? 1 : 2;
      if (dy != 0) sides[1] |= dy < 0 ? 1 : 2;
      if (dz != 0) sides[2] |= dz < 0 ? 1 : 2;
      // Relative to the voxel's own point: small numbers, no cancellation
      // in the covariance.
      const Eigen::Vector3f q = out[static_cast<std::size_t>(j)].point_W - origin;
      sx += q.x();
      sy += q.y();
      sz += q.z();
      xx += q.x() * q.x();
      xy += q.x() * q.y();
      xz += q.x() * q.z();
      yy += q.y() * q.y();
      yz += q.y() * q.z();
      zz += q.z() * q.z();
      ++count;
    }
    const Eigen::Vector3f sum(sx, sy, sz);
    Eigen::Matrix3f outer;
    outer << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    if (count < 3) continue;
    const Eigen::Vector3f mean = sum / static_cast<float>(count);
    const Eigen::Matrix3f cov = outer / static_cast<float>(count) - mean * mean.transpose();
    // Least-squares plane along the best-determined axis: the normal is
    // the cofactor row of the covariance whose determinant (the spread of
    // the points across the other two axes) is largest. Exact for points
    // on a plane, a close fit otherwise, and much cheaper than an
    // eigensolver (this runs for every voxel of the index).
    const float det_x = cov(1, 1) * cov(2, 2) - cov(1, 2) * cov(1, 2);
    const float det_y = cov(0, 0) * cov(2, 2) - cov(0, 2) * cov(0, 2);
    const float det_z = cov(0, 0) * cov(1, 1) - cov(0, 1) * cov(0, 1);
    const float det_max = std::max(det_x, std::max(det_y, det_z));
    // A line of points (or a single one) spans no plane.
    if (!(det_max > 1e-3f * res * res * res * res)) continue;
    Eigen::Vector3f normal;
    if (det_max == det_x) {
      normal = Eigen::Vector3f(det_x, cov(0, 2) * cov(1, 2) - cov(0, 1) * cov(2, 2),
                               cov(0, 1) * cov(1, 2) - cov(0, 2) * cov(1, 1));
    } else if (det_max == det_y) {
      normal = Eigen::Vector3f(cov(0, 2) * cov(1, 2) - cov(0, 1) * cov(2, 2), det_y,
                               cov(0, 1) * cov(0, 2) - cov(1, 2) * cov(0, 0));
    } else {
      normal = Eigen::Vector3f(cov(0, 1) * cov(1, 2) - cov(0, 2) * cov(1, 1),
                               cov(0, 1) * cov(0, 2) - cov(1, 2) * cov(0, 0), det_z);
    }
    if (!normal.allFinite() || !(normal.squaredNorm() > 0.0f)) continue;
    VoxelSurfel& surfel = out[i];
    surfel.normal_W = normal.normalized();
    for (int a = 0; a < 3; ++a) {
      // Only along axes that run within the surface: across it, the
      // neighbours say nothing about where the surface ends.
      if (std::abs(surfel.normal_W[a]) > kRimAxisMaxNormal) continue;
      const float m = v.node->meanOffset(a);
      const auto a_idx = static_cast<std::size_t>(a);
      if (sides[a] == 1) {
        surfel.extent_hi[a_idx] = toExtent(2.0f * m + kRimMargin);
      } else if (sides[a] == 2) {
        surfel.extent_lo[a_idx] = toExtent(2.0f * m - 1.0f - kRimMargin);
      }
    }
  }
}

std::int32_t MapIndex::Neighbourhood::find(const std::array<std::uint16_t, 3>& key, int dx, int dy,
                                           int dz) {
  constexpr int kMask = kBlockSide - 1;
  const std::uint32_t bx = key[0] >> kBlockShift;
  const std::uint32_t by = key[1] >> kBlockShift;
  const std::uint32_t bz = key[2] >> kBlockShift;
  if (!has_block_ || bx != bx_ || by != by_ || bz != bz_) {
    bx_ = bx;
    by_ = by;
    bz_ = bz;
    has_block_ = true;
    fetched_ = 0;
  }
  const int lx = (key[0] & kMask) + dx;
  const int ly = (key[1] & kMask) + dy;
  const int lz = (key[2] & kMask) + dz;
  // Per axis 0, 1, 2: the block below, this one, the block above.
  const int ox = lx < 0 ? 0 : (lx > kMask ? 2 : 1);
  const int oy = ly < 0 ? 0 : (ly > kMask ? 2 : 1);
  const int oz = lz < 0 ? 0 : (lz > kMask ? 2 : 1);
  const int b = ox + 3 * oy + 9 * oz;
  if ((fetched_ & (1u << b)) == 0) {
    fetched_ |= 1u << b;
    slots_[static_cast<std::size_t>(b)] =
        (bx + ox == 0 || by + oy == 0 || bz + oz == 0)
            ? nullptr  // below block 0: outside the key space
            : index_.blockSlots(bx + ox - 1, by + oy - 1, bz + oz - 1);
  }
  const std::int32_t* slots = slots_[static_cast<std::size_t>(b)];
  if (slots == nullptr) return -1;
  return slots[(lx & kMask) | ((ly & kMask) << kBlockShift) | ((lz & kMask) << (2 * kBlockShift))];
}

const std::vector<std::uint32_t>& MapIndex::voxelsOfClass(ClassId c) const {
  static const std::vector<std::uint32_t> kNone;
  if (c >= by_class_.size()) return kNone;
  return by_class_[c];
}

std::int32_t MapIndex::findBlock(std::uint64_t packed_block_key) const {
  if (hash_keys_.empty()) return -1;
  const std::size_t mask = hash_keys_.size() - 1;
  for (std::size_t s = hashSlot(packed_block_key, hash_shift_);; s = (s + 1) & mask) {
    if (hash_values_[s] < 0) return -1;
    if (hash_keys_[s] == packed_block_key) return hash_values_[s];
  }
}

std::int32_t MapIndex::find(std::uint32_t kx, std::uint32_t ky, std::uint32_t kz) const {
  if (kx > 0xFFFF || ky > 0xFFFF || kz > 0xFFFF) return -1;
  const std::int32_t b =
      findBlock(packBlockKey(kx >> kBlockShift, ky >> kBlockShift, kz >> kBlockShift));
  if (b < 0) return -1;
  const int local =
      static_cast<int>((kx & (kBlockSide - 1)) | ((ky & (kBlockSide - 1)) << kBlockShift) |
                       ((kz & (kBlockSide - 1)) << (2 * kBlockShift)));
  return block_slots_[static_cast<std::size_t>(b) * kBlockVoxels + static_cast<std::size_t>(local)];
}

const std::int32_t* MapIndex::blockSlots(std::uint32_t bx, std::uint32_t by,
                                         std::uint32_t bz) const {
  if (bx > 0x1FFF || by > 0x1FFF || bz > 0x1FFF) return nullptr;
  const std::int32_t b = findBlock(packBlockKey(bx, by, bz));
  if (b < 0) return nullptr;
  return block_slots_.data() + static_cast<std::size_t>(b) * kBlockVoxels;
}

bool MapIndex::pointToKey(const Eigen::Vector3d& p_W, std::array<std::uint32_t, 3>& key) const {
  for (int a = 0; a < 3; ++a) {
    const double k = std::floor(p_W[a] * inv_resolution_) + kKeyCenter;
    if (!(k >= 0.0 && k < 65536.0)) return false;  // also rejects NaN
    key[static_cast<std::size_t>(a)] = static_cast<std::uint32_t>(k);
  }
  return true;
}

std::int32_t MapIndex::findPoint(const Eigen::Vector3d& p_W) const {
  std::array<std::uint32_t, 3> key;
  if (!pointToKey(p_W, key)) return -1;
  return find(key[0], key[1], key[2]);
}

Eigen::Vector3d MapIndex::keyToCenter(std::uint32_t kx, std::uint32_t ky, std::uint32_t kz) const {
  return Eigen::Vector3d((static_cast<double>(kx) - kKeyCenter + 0.5) * resolution_,
                         (static_cast<double>(ky) - kKeyCenter + 0.5) * resolution_,
                         (static_cast<double>(kz) - kKeyCenter + 0.5) * resolution_);
}

std::size_t MapIndex::memoryBytes() const {
  std::size_t bytes = voxels_.capacity() * sizeof(IndexedVoxel) +
                      voxels_.size() * sizeof(VoxelSurfel) + blocks_.capacity() * sizeof(Block) +
                      block_slots_.capacity() * sizeof(std::int32_t) +
                      hash_keys_.capacity() * sizeof(std::uint64_t) +
                      hash_values_.capacity() * sizeof(std::int32_t);
  for (const auto& list : by_class_) bytes += list.capacity() * sizeof(std::uint32_t);
  return bytes;
}

}  // namespace semmap
