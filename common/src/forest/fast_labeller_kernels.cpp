// The lock-step SIMD tree walk. Highway re-includes this file once per
// instruction set (foreach_target.h); HWY_EXPORT / HWY_DYNAMIC_DISPATCH pick
// the best one the CPU supports at run time, so the same binary runs on
// machines with and without AVX-512.
//
// Exactness: every value is computed with the same IEEE operations in the
// same order as the reference (semmap/forest/features.h): probe coordinates
// as floor(float(offset)·scale + 0.5f) (this file is built with
// -ffp-contract=off so no FMA fuses the two), depth-region means as
// float(((s11 − s01) − (s10 − s00)) / double(count)) in double lanes, colour
// region means as float(sum) / float(area), which equals the reference's
// float(double(sum) / double(area)) because both operands are exact in
// float (< 2^24) and double rounding of a quotient from 53 to 24 bits is
// innocuous; lanes whose colour sum reaches 2^24 are handed to the scalar
// reference function.

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "fast_labeller_kernels.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"

#include "fast_labeller_kernels.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "semmap/forest/features.h"

HWY_BEFORE_NAMESPACE();
namespace semmap::fastlabel {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using DU = hn::RebindToUnsigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;
using VU = hn::Vec<DU>;
using MI = hn::Mask<DI>;

// Upper bound of lanes over all x86 targets (AVX-512: 16 floats).
constexpr std::size_t kMaxLanes = HWY_MAX_BYTES / sizeof(float);

// Node words (CompiledForest::Node, 8 × 32 bit).
constexpr int kWordOffsetU = 0;
constexpr int kWordOffsetV = 1;
constexpr int kWordExtentU = 2;
constexpr int kWordExtentV = 3;
constexpr int kWordThreshold = 4;
constexpr int kWordChild = 5;
constexpr int kWordMeta = 6;
constexpr int kWordLeaf = 7;

// Integral cell words (IntegralCell: double depth, count, l, a, b).
constexpr int kCellWords = 6;
constexpr int kCellCountWord = 2;
constexpr int kCellLabWord = 3;

struct Walker {
  DF df;
  DI di;
  DU du;
  const FrameView& f;
  const std::int32_t* node_words;
  const float* node_floats;
  const CompiledForest::Node* nodes;

  VI width_v = hn::Set(di, f.width);
  VI height_v = hn::Set(di, f.height);
  VI stride_v = hn::Set(di, f.width + 1);
  VF half_v = hn::Set(df, 0.5f);
  VF invalid_v = hn::Set(df, kInvalidProbeValue);
  VI zero_i = hn::Zero(di);
  VI one_i = hn::Set(di, 1);
  VI minus_one_i = hn::Set(di, -1);  // integer Ge is missing in Highway 1.0: x ≥ 0 ⇔ x > −1

  HWY_INLINE VI gatherWord(VI node_base, int word) const {
    return hn::GatherIndex(di, node_words, hn::Add(node_base, hn::Set(di, word)));
  }

  // q + floor(float(offset)·scale + 0.5f)
  HWY_INLINE VI probe(VI q, VI offset, VF scale) const {
    return hn::Add(q, hn::ConvertTo(di, hn::Floor(hn::Add(hn::Mul(hn::ConvertTo(df, offset), scale), half_v))));
  }
  // max(1, floor(float(extent)·scale + 0.5f))
  HWY_INLINE VI extent(VI e, VF scale) const {
    return hn::Max(one_i, hn::ConvertTo(di, hn::Floor(hn::Add(hn::Mul(hn::ConvertTo(df, e), scale), half_v))));
  }

  // Point probe: depth (invalid → kInvalidProbeValue) or one Lab channel.
  HWY_INLINE VF pointProbe(MI depth_lanes, MI color_lanes, VI px, VI py, VI channel) const {
    const MI inside = hn::And(hn::And(hn::Gt(px, minus_one_i), hn::Lt(px, width_v)),
                              hn::And(hn::Gt(py, minus_one_i), hn::Lt(py, height_v)));
    const VI pixel = hn::IfThenElseZero(inside, hn::Add(hn::Mul(py, width_v), px));
    VF result = invalid_v;
    if (!hn::AllFalse(di, depth_lanes)) {
      const VF d = hn::GatherIndex(df, f.depth, pixel);
      const auto ok = hn::And(hn::RebindMask(df, hn::And(inside, depth_lanes)), hn::Gt(d, hn::Zero(df)));
      result = hn::IfThenElse(ok, d, result);
    }
    if (!hn::AllFalse(di, color_lanes)) {
      const VU packed = hn::GatherIndex(du, f.color, pixel);
      const VU shift = hn::BitCast(du, hn::ShiftLeft<3>(channel));
      const VU value = hn::And(packed >> shift, hn::Set(du, 0xFFu));
      const auto ok = hn::RebindMask(df, hn::And(inside, color_lanes));
      result = hn::IfThenElse(ok, hn::ConvertTo(df, hn::BitCast(di, value)), result);
    }
    return result;
  }

  // Region probe for the lanes in `region_lanes`: mean depth (depth_lanes)
  // or mean of one Lab channel over the clipped w×h box centred on (px, py).
  HWY_INLINE VF regionProbe(MI region_lanes, MI depth_lanes, VI px, VI py, VI extents, VI channel, VF scale) const {
    const VI w = extent(hn::And(extents, hn::Set(di, 0xFFFF)), scale);
    const VI h = extent(hn::And(hn::ShiftRight<16>(extents), hn::Set(di, 0xFFFF)), scale);
    const VI bx = hn::Sub(px, hn::ShiftRight<1>(w));
    const VI by = hn::Sub(py, hn::ShiftRight<1>(h));
    const VI x0 = hn::Max(bx, zero_i);
    const VI y0 = hn::Max(by, zero_i);
    const VI x1 = hn::Min(hn::Add(bx, w), width_v);
    const VI y1 = hn::Min(hn::Add(by, h), height_v);
    const MI ok = hn::And(region_lanes, hn::And(hn::Lt(x0, x1), hn::Lt(y0, y1)));
    const VI r0 = hn::Mul(y0, stride_v);
    const VI r1 = hn::Mul(y1, stride_v);
    const VI c00 = hn::IfThenElseZero(ok, hn::Add(r0, x0));
    const VI c01 = hn::IfThenElseZero(ok, hn::Add(r1, x0));
    const VI c10 = hn::IfThenElseZero(ok, hn::Add(r0, x1));
    const VI c11 = hn::IfThenElseZero(ok, hn::Add(r1, x1));
    const VI field = hn::IfThenElse(depth_lanes, hn::Set(di, kCellCountWord), hn::Add(channel, hn::Set(di, kCellLabWord)));
    auto cellWord = [&](VI c) {
      const VI words = hn::Add(hn::Add(hn::ShiftLeft<2>(c), hn::ShiftLeft<1>(c)), field);  // c·6 + field
      return hn::GatherIndex(du, f.integral_u32, words);
    };
    // Wrap-around in the unsigned differences cancels: the box sum fits.
    const VU sum = hn::Sub(hn::Sub(cellWord(c11), cellWord(c01)), hn::Sub(cellWord(c10), cellWord(c00)));
    const VI sum_i = hn::BitCast(di, sum);

    VF result = invalid_v;
    const MI color_ok = hn::AndNot(depth_lanes, ok);
    if (!hn::AllFalse(di, color_ok)) {
      const VF area = hn::ConvertTo(df, hn::Mul(hn::Sub(x1, x0), hn::Sub(y1, y0)));
      const VF mean = hn::Div(hn::ConvertTo(df, sum_i), area);
      result = hn::IfThenElse(hn::RebindMask(df, color_ok), mean, result);
      const MI big = hn::And(color_ok, hn::Ne(hn::BitCast(di, hn::ShiftRight<24>(sum)), zero_i));
      if (HWY_UNLIKELY(!hn::AllFalse(di, big))) result = colorFallback(big, px, py, w, h, channel, result);
    }
    const MI depth_ok = hn::And(hn::And(depth_lanes, ok), hn::Ne(sum_i, zero_i));
    if (!hn::AllFalse(di, depth_ok)) {
      result = hn::IfThenElse(hn::RebindMask(df, depth_ok), depthMeans(c00, c01, c10, c11, sum_i), result);
    }
    return result;
  }

  // Mean depth in double lanes, exactly as the reference: the vectors go
  // through memory in pieces of one double vector.
  HWY_NOINLINE VF depthMeans(VI c00, VI c01, VI c10, VI c11, VI count) const {
    const std::size_t n = hn::Lanes(df);
    HWY_ALIGN std::int32_t cells[4][kMaxLanes];
    HWY_ALIGN std::int32_t counts[kMaxLanes];
    HWY_ALIGN float means[kMaxLanes];
    hn::Store(c00, di, cells[0]);
    hn::Store(c01, di, cells[1]);
    hn::Store(c10, di, cells[2]);
    hn::Store(c11, di, cells[3]);
    hn::Store(hn::Max(count, one_i), di, counts);
    const hn::ScalableTag<double> dd;
    const hn::Rebind<std::int32_t, decltype(dd)> di32;
    const hn::Rebind<std::int64_t, decltype(dd)> di64;
    const hn::Rebind<float, decltype(dd)> df32;
    const std::size_t nd = hn::Lanes(dd);
    for (std::size_t k = 0; k < n; k += nd) {
      auto depthSum = [&](const std::int32_t* c) {
        const auto i = hn::PromoteTo(di64, hn::LoadU(di32, c + k));
        return hn::GatherIndex(dd, f.integral_f64, hn::Add(hn::ShiftLeft<1>(i), i));  // cell·3
      };
      const auto s = hn::Sub(hn::Sub(depthSum(cells[3]), depthSum(cells[1])), hn::Sub(depthSum(cells[2]), depthSum(cells[0])));
      const auto cnt = hn::PromoteTo(dd, hn::LoadU(di32, counts + k));
      hn::StoreU(hn::DemoteTo(df32, hn::Div(s, cnt)), df32, means + k);
    }
    return hn::Load(df, means);
  }

  // Colour sums ≥ 2^24 are not exact in float: the scalar reference.
  HWY_NOINLINE VF colorFallback(MI lanes, VI px, VI py, VI w, VI h, VI channel, VF result) const {
    const std::size_t n = hn::Lanes(df);
    HWY_ALIGN std::int32_t a[6][kMaxLanes];
    HWY_ALIGN float out[kMaxLanes];
    hn::Store(hn::VecFromMask(di, lanes), di, a[0]);
    hn::Store(px, di, a[1]);
    hn::Store(py, di, a[2]);
    hn::Store(w, di, a[3]);
    hn::Store(h, di, a[4]);
    hn::Store(channel, di, a[5]);
    hn::Store(result, df, out);
    for (std::size_t k = 0; k < n; ++k) {
      if (a[0][k] != 0) out[k] = internal::regionMean(*f.image, a[1][k], a[2][k], a[3][k], a[4][k], false, a[5][k]);
    }
    return hn::Load(df, out);
  }

  // One step of a block whose lanes all sit on inner node `nd`.
  HWY_INLINE VI uniformStep(const CompiledForest::Node& nd, VI x, VI y, VF scale) const {
    const auto lo = [](std::int32_t v) { return static_cast<std::int32_t>(static_cast<std::int16_t>(v & 0xFFFF)); };
    const auto hi = [](std::int32_t v) { return static_cast<std::int32_t>(static_cast<std::int16_t>((v >> 16) & 0xFFFF)); };
    const VI pux = probe(x, hn::Set(di, lo(nd.offset_u)), scale);
    const VI puy = probe(y, hn::Set(di, hi(nd.offset_u)), scale);
    const VI pvx = probe(x, hn::Set(di, lo(nd.offset_v)), scale);
    const VI pvy = probe(y, hn::Set(di, hi(nd.offset_v)), scale);
    const VI channel_u = hn::Set(di, static_cast<std::int32_t>((nd.meta >> 2) & 3u));
    const VI channel_v = hn::Set(di, static_cast<std::int32_t>((nd.meta >> 4) & 3u));
    const MI all = hn::Eq(zero_i, zero_i);
    const MI none = hn::Ne(zero_i, zero_i);
    VF value_u, value_v;
    switch (nd.meta & 3u) {
      case 0:
        value_u = pointProbe(all, none, pux, puy, channel_u);
        value_v = pointProbe(all, none, pvx, pvy, channel_v);
        break;
      case 1:
        value_u = pointProbe(none, all, pux, puy, channel_u);
        value_v = pointProbe(none, all, pvx, pvy, channel_v);
        break;
      case 2:
        value_u = regionProbe(all, all, pux, puy, hn::Set(di, static_cast<std::int32_t>(nd.extent_u)), channel_u, scale);
        value_v = regionProbe(all, all, pvx, pvy, hn::Set(di, static_cast<std::int32_t>(nd.extent_v)), channel_v, scale);
        break;
      default:
        value_u = regionProbe(all, none, pux, puy, hn::Set(di, static_cast<std::int32_t>(nd.extent_u)), channel_u, scale);
        value_v = regionProbe(all, none, pvx, pvy, hn::Set(di, static_cast<std::int32_t>(nd.extent_v)), channel_v, scale);
        break;
    }
    const MI right = hn::RebindMask(di, hn::Ge(hn::Sub(value_u, value_v), hn::Set(df, nd.threshold)));
    return hn::Add(hn::Set(di, static_cast<std::int32_t>(nd.child)), hn::IfThenElseZero(right, one_i));
  }

  // Walks one vector of pixels down tree `root` to its leaves.
  HWY_INLINE VI walk(std::uint32_t root, int max_depth, VI x, VI y, VF scale) const {
    VI node = hn::Set(di, static_cast<std::int32_t>(root));
    const VI leaf_flag = hn::Set(di, static_cast<std::int32_t>(CompiledForest::kLeafFlag));
    const VI three = hn::Set(di, 3);
    // Every root-to-leaf path has at most max_depth edges, so this bound
    // only guards against a corrupt layout; the usual exit is "all leaves".
    for (int level = 0; level <= max_depth; ++level) {
      // Neighbouring pixels mostly take the same path, so whole blocks
      // often sit on one node: then its fields are broadcast rather than
      // gathered and only its own feature kind is evaluated.
      const std::int32_t first = hn::GetLane(node);
      if (hn::AllTrue(di, hn::Eq(node, hn::Set(di, first)))) {
        const CompiledForest::Node& nd = nodes[first];
        if (nd.meta & CompiledForest::kLeafFlag) break;
        node = uniformStep(nd, x, y, scale);
        continue;
      }
      const VI base = hn::ShiftLeft<3>(node);
      const VI meta = gatherWord(base, kWordMeta);
      const MI inner = hn::Eq(hn::And(meta, leaf_flag), zero_i);
      if (hn::AllFalse(di, inner)) break;
      const VI offset_u = gatherWord(base, kWordOffsetU);
      const VI offset_v = gatherWord(base, kWordOffsetV);
      const VF threshold = hn::GatherIndex(df, node_floats, hn::Add(base, hn::Set(di, kWordThreshold)));
      const VI child = gatherWord(base, kWordChild);
      const VI pux = probe(x, hn::ShiftRight<16>(hn::ShiftLeft<16>(offset_u)), scale);
      const VI puy = probe(y, hn::ShiftRight<16>(offset_u), scale);
      const VI pvx = probe(x, hn::ShiftRight<16>(hn::ShiftLeft<16>(offset_v)), scale);
      const VI pvy = probe(y, hn::ShiftRight<16>(offset_v), scale);
      const VI channel_u = hn::And(hn::ShiftRight<2>(meta), three);
      const VI channel_v = hn::And(hn::ShiftRight<4>(meta), three);
      const MI region = hn::Ne(hn::And(meta, hn::Set(di, 2)), zero_i);
      const MI color = hn::Ne(hn::And(meta, one_i), zero_i);
      const MI depth_point = hn::AndNot(color, hn::Not(region));
      const MI color_point = hn::AndNot(region, color);
      VF value_u = pointProbe(depth_point, color_point, pux, puy, channel_u);
      VF value_v = pointProbe(depth_point, color_point, pvx, pvy, channel_v);
      if (!hn::AllFalse(di, region)) {
        const MI depth_region = hn::AndNot(color, region);
        const VI extent_u = gatherWord(base, kWordExtentU);
        const VI extent_v = gatherWord(base, kWordExtentV);
        const auto region_f = hn::RebindMask(df, region);
        value_u = hn::IfThenElse(region_f, regionProbe(region, depth_region, pux, puy, extent_u, channel_u, scale), value_u);
        value_v = hn::IfThenElse(region_f, regionProbe(region, depth_region, pvx, pvy, extent_v, channel_v, scale), value_v);
      }
      const MI right = hn::RebindMask(di, hn::Ge(hn::Sub(value_u, value_v), threshold));
      node = hn::Add(child, hn::IfThenElseZero(right, one_i));
    }
    return gatherWord(hn::ShiftLeft<3>(node), kWordLeaf);
  }
};

void FindLeavesImpl(const CompiledForest& forest, const FrameView& frame, const std::int32_t* xs,
                    const std::int32_t* ys, const float* scales, std::size_t n, std::uint32_t* leaves) {
  const DF df;
  const DI di;
  const Walker walker{df, di, DU(), frame, reinterpret_cast<const std::int32_t*>(forest.nodes().data()),
                      reinterpret_cast<const float*>(forest.nodes().data()), forest.nodes().data()};
  const std::size_t lanes = hn::Lanes(df);
  const int num_trees = forest.numTrees();
  const int max_depth = forest.maxDepth();
  const std::vector<std::uint32_t>& roots = forest.roots();
  HWY_ALIGN std::int32_t tail_x[kMaxLanes];
  HWY_ALIGN std::int32_t tail_y[kMaxLanes];
  HWY_ALIGN float tail_scale[kMaxLanes];
  HWY_ALIGN std::int32_t tail_leaf[kMaxLanes];
  for (std::size_t i = 0; i < n; i += lanes) {
    const std::size_t count = std::min(lanes, n - i);
    VI x, y;
    VF scale;
    if (count == lanes) {
      x = hn::LoadU(di, xs + i);
      y = hn::LoadU(di, ys + i);
      scale = hn::LoadU(df, scales + i);
    } else {
      // Pad the last block with copies of its last pixel (always valid).
      for (std::size_t k = 0; k < lanes; ++k) {
        const std::size_t src = i + std::min(k, count - 1);
        tail_x[k] = xs[src];
        tail_y[k] = ys[src];
        tail_scale[k] = scales[src];
      }
      x = hn::Load(di, tail_x);
      y = hn::Load(di, tail_y);
      scale = hn::Load(df, tail_scale);
    }
    for (int t = 0; t < num_trees; ++t) {
      const VI leaf = walker.walk(roots[static_cast<std::size_t>(t)], max_depth, x, y, scale);
      std::uint32_t* out = leaves + static_cast<std::size_t>(t) * n + i;
      if (count == lanes) {
        hn::StoreU(hn::BitCast(DU(), leaf), DU(), out);
      } else {
        hn::Store(leaf, di, tail_leaf);
        for (std::size_t k = 0; k < count; ++k) out[k] = static_cast<std::uint32_t>(tail_leaf[k]);
      }
    }
  }
}

const char* TargetNameImpl() { return hwy::TargetName(HWY_TARGET); }

}  // namespace HWY_NAMESPACE
}  // namespace semmap::fastlabel
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace semmap::fastlabel {

HWY_EXPORT(FindLeavesImpl);
HWY_EXPORT(TargetNameImpl);

void findLeaves(const CompiledForest& forest, const FrameView& frame, const std::int32_t* xs,
                const std::int32_t* ys, const float* scales, std::size_t n, std::uint32_t* leaves, bool baseline) {
  if (baseline) {
    HWY_STATIC_DISPATCH(FindLeavesImpl)(forest, frame, xs, ys, scales, n, leaves);
  } else {
    HWY_DYNAMIC_DISPATCH(FindLeavesImpl)(forest, frame, xs, ys, scales, n, leaves);
  }
}

std::string targetName(bool baseline) {
  return baseline ? HWY_STATIC_DISPATCH(TargetNameImpl)() : HWY_DYNAMIC_DISPATCH(TargetNameImpl)();
}

}  // namespace semmap::fastlabel
#endif  // HWY_ONCE
