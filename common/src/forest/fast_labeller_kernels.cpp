// The SIMD tree walk (node queues, see FindLeavesImpl). Highway re-includes this file once per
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
#include <vector>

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

// Integral cell words (IntegralCell: double depth, count, l, a, b).
constexpr int kCellWords = 6;
constexpr int kCellCountWord = 2;
constexpr int kCellLabWord = 3;
static_assert(kCellLabWord + 3 == kCellWords, "l, a, b are the cell's last three words");

// The AVX2 scalar-load path: compact depth cells (depthSums) and lane indices
// moved to general registers without a round trip through memory.
#undef SEMMAP_CELL_LOADS
#if HWY_TARGET == HWY_AVX2
#define SEMMAP_CELL_LOADS 1
#else
#define SEMMAP_CELL_LOADS 0
#endif

// kScalarGather: probes read with scalar loads instead of gather
// instructions (the same values; see findLeaves in the header).
template <bool kScalarGather>
struct Walker {
  DF df;
  DI di;
  DU du;
  const FrameView& f;

  VI width_v = hn::Set(di, f.width);
  VI height_v = hn::Set(di, f.height);
  VI stride_v = hn::Set(di, f.width + 1);
  VF half_v = hn::Set(df, 0.5f);
  VF invalid_v = hn::Set(df, kInvalidProbeValue);
  VI zero_i = hn::Zero(di);
  VI one_i = hn::Set(di, 1);
  VI minus_one_i = hn::Set(di, -1);  // integer Ge is missing in Highway 1.0: x ≥ 0 ⇔ x > −1

#if SEMMAP_CELL_LOADS
  // The eight 32-bit lanes of v as four 64-bit words (lanes 2i, 2i + 1).
  static HWY_INLINE void splitLanes(VI v, std::uint64_t* q) {
    const __m128i lo = _mm256_castsi256_si128(v.raw);
    const __m128i hi = _mm256_extracti128_si256(v.raw, 1);
    q[0] = static_cast<std::uint64_t>(_mm_cvtsi128_si64(lo));
    q[1] = static_cast<std::uint64_t>(_mm_extract_epi64(lo, 1));
    q[2] = static_cast<std::uint64_t>(_mm_cvtsi128_si64(hi));
    q[3] = static_cast<std::uint64_t>(_mm_extract_epi64(hi, 1));
  }
#endif

  // base[index[k]] for every lane k.
  template <class D, typename T>
  HWY_INLINE hn::Vec<D> gather(D d, const T* HWY_RESTRICT base, VI index) const {
    if constexpr (kScalarGather) {
      HWY_ALIGN T values[kMaxLanes];
#if SEMMAP_CELL_LOADS
      // The indices go to general registers two per 64-bit move (the load
      // ports are the busiest); indices are non-negative.
      std::uint64_t q[4];
      splitLanes(index, q);
      for (std::size_t k = 0; k < 8; ++k)
        values[k] = base[(q[k >> 1] >> (32 * (k & 1))) & 0xFFFFFFFFu];
#else
      HWY_ALIGN std::int32_t at[kMaxLanes];
      hn::Store(index, di, at);
      for (std::size_t k = 0; k < hn::Lanes(d); ++k) values[k] = base[at[k]];
#endif
      return hn::Load(d, values);
    } else {
      return hn::GatherIndex(d, base, index);
    }
  }

  // floor(v) as int32. On AVX2 without Highway's fix-up of out-of-range
  // lanes (three more instructions per conversion, eight conversions per
  // region node): a coordinate beyond ±2^31 is undefined in the reference
  // too (docs/labelling.md, the limit of the probe coordinates).
  HWY_INLINE VI floorToInt(VF v) const {
#if HWY_TARGET == HWY_AVX2
    return VI{_mm256_cvttps_epi32(_mm256_floor_ps(v.raw))};
#else
    return hn::ConvertTo(di, hn::Floor(v));
#endif
  }
  // q + floor(float(offset)·scale + 0.5f)
  HWY_INLINE VI probe(VI q, VI offset, VF scale) const {
    return hn::Add(q, floorToInt(hn::Add(hn::Mul(hn::ConvertTo(df, offset), scale), half_v)));
  }
  // The same with float(offset) broadcast by the caller.
  HWY_INLINE VI probe(VI q, float offset, VF scale) const {
    return hn::Add(q, floorToInt(hn::Add(hn::Mul(hn::Set(df, offset), scale), half_v)));
  }
  // max(1, floor(float(extent)·scale + 0.5f))
  HWY_INLINE VI extent(VI e, VF scale) const {
    return hn::Max(one_i, floorToInt(hn::Add(hn::Mul(hn::ConvertTo(df, e), scale), half_v)));
  }
  HWY_INLINE VI extent(float e, VF scale) const {
    return hn::Max(one_i, floorToInt(hn::Add(hn::Mul(hn::Set(df, e), scale), half_v)));
  }

  // Point probe: depth (invalid → kInvalidProbeValue) or one Lab channel.
  HWY_INLINE VF pointProbe(MI depth_lanes, MI color_lanes, VI px, VI py, VI channel) const {
    const MI inside = hn::And(hn::And(hn::Gt(px, minus_one_i), hn::Lt(px, width_v)),
                              hn::And(hn::Gt(py, minus_one_i), hn::Lt(py, height_v)));
    const VI pixel = hn::IfThenElseZero(inside, hn::Add(hn::Mul(py, width_v), px));
    VF result = invalid_v;
    if (!hn::AllFalse(di, depth_lanes)) {
      const VF d = gather(df, f.depth, pixel);
      const auto ok =
          hn::And(hn::RebindMask(df, hn::And(inside, depth_lanes)), hn::Gt(d, hn::Zero(df)));
      result = hn::IfThenElse(ok, d, result);
    }
    if (!hn::AllFalse(di, color_lanes)) {
      const VU packed = gather(du, f.color, pixel);
      const VU shift = hn::BitCast(du, hn::ShiftLeft<3>(channel));
      const VU value = hn::And(packed >> shift, hn::Set(du, 0xFFu));
      const auto ok = hn::RebindMask(df, hn::And(inside, color_lanes));
      result = hn::IfThenElse(ok, hn::ConvertTo(df, hn::BitCast(di, value)), result);
    }
    return result;
  }

  // Geometric probe (features.h, internal::pointGeometry): 0 for the zero
  // channel, else the plane's value inside the image (the plane holds
  // kInvalidProbeValue where undefined) and kInvalidProbeValue outside.
  HWY_INLINE VF geometryProbe(FeatureKind kind, std::uint32_t channel, VI px, VI py) const {
    if (channel == kZeroChannel) return hn::Zero(df);
    const float* plane =
        f.geometry[static_cast<int>(geometryPlaneOf(kind, static_cast<int>(channel)))];
    if (plane == nullptr) return invalid_v;
    const MI inside = hn::And(hn::And(hn::Gt(px, minus_one_i), hn::Lt(px, width_v)),
                              hn::And(hn::Gt(py, minus_one_i), hn::Lt(py, height_v)));
    const VI pixel = hn::IfThenElseZero(inside, hn::Add(hn::Mul(py, width_v), px));
    const VF g = gather(df, plane, pixel);
    return hn::IfThenElse(hn::RebindMask(df, inside), g, invalid_v);
  }

  // Region probe for the lanes in `region_lanes`: mean depth (depth_lanes)
  // or mean of one Lab channel over the clipped w×h box centred on (px, py).
  HWY_INLINE VF regionProbe(MI region_lanes, MI depth_lanes, VI px, VI py, VI extents, VI channel,
                            VF scale) const {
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
    const VI field = hn::IfThenElse(depth_lanes, hn::Set(di, kCellCountWord),
                                    hn::Add(channel, hn::Set(di, kCellLabWord)));
    auto cellWord = [&](VI c) {
      const VI words =
          hn::Add(hn::Add(hn::ShiftLeft<2>(c), hn::ShiftLeft<1>(c)), field);  // c·6 + field
      return gather(du, f.integral_u32, words);
    };
    // Wrap-around in the unsigned differences cancels: the box sum fits.
    const VU sum =
        hn::Sub(hn::Sub(cellWord(c11), cellWord(c01)), hn::Sub(cellWord(c10), cellWord(c00)));
    const VI sum_i = hn::BitCast(di, sum);

    VF result = invalid_v;
    const MI color_ok = hn::AndNot(depth_lanes, ok);
    if (!hn::AllFalse(di, color_ok)) {
      const VF area = hn::ConvertTo(df, hn::Mul(hn::Sub(x1, x0), hn::Sub(y1, y0)));
      const VF mean = hn::Div(hn::ConvertTo(df, sum_i), area);
      result = hn::IfThenElse(hn::RebindMask(df, color_ok), mean, result);
      const MI big = hn::And(color_ok, hn::Ne(hn::BitCast(di, hn::ShiftRight<24>(sum)), zero_i));
      if (HWY_UNLIKELY(!hn::AllFalse(di, big)))
        result = colorFallback(big, px, py, w, h, channel, result);
    }
    const MI depth_ok = hn::And(hn::And(depth_lanes, ok), hn::Ne(sum_i, zero_i));
    if (!hn::AllFalse(di, depth_ok)) {
      result = hn::IfThenElse(hn::RebindMask(df, depth_ok), depthMeans(c00, c01, c10, c11, sum_i),
                              result);
    }
    return result;
  }

#if SEMMAP_CELL_LOADS
  using DD = hn::Full256<double>;
  using VD = hn::Vec<DD>;
  // The box sums of a depth-region probe, per half vector (4 lanes in
  // double): the depth sum s and the count c of valid pixels, or (1000, 1)
  // where the box is empty or holds no valid depth, so that s / c is the
  // reference's probe value before its rounding to float in every lane.
  struct DepthSums {
    VD s[2];
    VD c[2];
  };

  // Scalar loads on AVX2: one 16-byte load per DepthCell reads its depth
  // sum (bytes 0–7) and its count (bytes 8–11); two cells per
  // 256-bit register are split into a depth and a count vector by one
  // interleave each. The count differences are taken in 64-bit lanes, whose
  // low 32 bits are the 32-bit differences of regionProbe (wrap-around
  // included), and become doubles exactly (2^52 + count − 2^52). Half the
  // loads of regionProbe + depthMeans, and nothing stored and read back
  // between the counts and the depth sums.
  HWY_INLINE DepthSums depthSums(VI px, VI py, std::uint32_t extents, VF scale) const {
    const VI w = extent(static_cast<float>(extents & 0xFFFFu), scale);
    const VI h = extent(static_cast<float>(extents >> 16), scale);
    const VI bx = hn::Sub(px, hn::ShiftRight<1>(w));
    const VI by = hn::Sub(py, hn::ShiftRight<1>(h));
    const VI x0 = hn::Max(bx, zero_i);
    const VI y0 = hn::Max(by, zero_i);
    const VI x1 = hn::Min(hn::Add(bx, w), width_v);
    const VI y1 = hn::Min(hn::Add(by, h), height_v);
    // An empty box reads cell 0 four times: count 0, the invalid value.
    const MI ok = hn::And(hn::Lt(x0, x1), hn::Lt(y0, y1));
    const VI r0 = hn::Mul(y0, stride_v);
    const VI r1 = hn::Mul(y1, stride_v);
    auto bytes = [&](VI c) {  // c · sizeof(DepthCell)
      return hn::ShiftLeft<4>(hn::IfThenElseZero(ok, c));
    };
    // The byte offsets go to general registers two lanes per 64-bit move
    // (not through memory: the load ports are the busiest).
    std::uint64_t at[4][4];
    splitLanes(bytes(hn::Add(r0, x0)), at[0]);
    splitLanes(bytes(hn::Add(r1, x0)), at[1]);
    splitLanes(bytes(hn::Add(r0, x1)), at[2]);
    splitLanes(bytes(hn::Add(r1, x1)), at[3]);
    const auto* base = reinterpret_cast<const unsigned char*>(f.depth_cells);
    const DD dd;
    const hn::Full128<double> dh;
    const hn::Full256<std::uint64_t> dq;
    const auto low32 = hn::Set(dq, 0xFFFFFFFFull);
    const auto two52_bits = hn::Set(dq, 0x4330000000000000ull);
    const VD two52 = hn::Set(dd, 4503599627370496.0);
    const VD zero = hn::Zero(dd);
    const VD one = hn::Set(dd, 1.0);
    const VD invalid = hn::Set(dd, static_cast<double>(kInvalidProbeValue));
    DepthSums out;
    for (int half = 0; half < 2; ++half) {
      VD depth[4];
      hn::Vec<decltype(dq)> words[4];
      for (int j = 0; j < 4; ++j) {
        const std::uint64_t* q = at[j] + 2 * half;
        auto cell = [&](int k) {
          const std::uint64_t offset = (q[k >> 1] >> (32 * (k & 1))) & 0xFFFFFFFFu;
          return hn::Load(dh, reinterpret_cast<const double*>(base + offset));
        };
        const VD a = hn::Combine(dd, cell(2), cell(0));  // d0 w0 | d2 w2
        const VD b = hn::Combine(dd, cell(3), cell(1));  // d1 w1 | d3 w3
        depth[j] = hn::InterleaveLower(dd, a, b);        // d0 d1 | d2 d3
        words[j] = hn::BitCast(dq, hn::InterleaveUpper(dd, a, b));
      }
      // Corners 0..3 = c00, c01, c10, c11, in the reference's order.
      const VD sum = hn::Sub(hn::Sub(depth[3], depth[1]), hn::Sub(depth[2], depth[0]));
      const auto count_bits =
          hn::And(hn::Sub(hn::Sub(words[3], words[1]), hn::Sub(words[2], words[0])), low32);
      const VD count = hn::Sub(hn::BitCast(dd, hn::Or(count_bits, two52_bits)), two52);
      const auto none = hn::Eq(count, zero);
      out.s[half] = hn::IfThenElse(none, invalid, sum);
      out.c[half] = hn::IfThenElse(none, one, count);
    }
    return out;
  }

  // The lanes of a depth-region node that go right, without dividing (a
  // 256-bit double division costs about 9 cycles on Zen 1, four per vector
  // of pixels). The reference's test is fl32(U − V) ≥ τ with U =
  // fl32(fl64(su / cu)) and V likewise; each rounding moves a value by at
  // most 2^−24 of itself, so |fl32(U − V) − (u − v)| ≤ 2^−22 (|u| + |v|)
  // for the exact quotients u, v. Multiplied by cu·cv > 0: where
  // E = su·cv − sv·cu − τ·cu·cv exceeds 2^−22 (|su|·cv + |sv|·cu) in
  // magnitude, its sign decides as the reference does. E is computed in
  // double (errors about 2^−52 of the terms) and the margin taken as
  // 2^−21 of the terms' magnitudes, which covers both. A half vector with a
  // lane inside the margin (ties, thresholds within a few micrometres) is
  // decided by the reference's own operations.
  HWY_INLINE MI depthRegionRight(VI pux, VI puy, std::uint32_t ext_u, VI pvx, VI pvy,
                                 std::uint32_t ext_v, VF scale, float threshold) const {
    const DepthSums u = depthSums(pux, puy, ext_u, scale);
    const DepthSums v = depthSums(pvx, pvy, ext_v, scale);
    const DD dd;
    const hn::Rebind<float, DD> df4;
    const VD tau = hn::Set(dd, static_cast<double>(threshold));
    const VD zero = hn::Zero(dd);
    const VD margin = hn::Set(dd, 0x1p-21);
    std::uint8_t bits[2] = {0, 0};
    for (int half = 0; half < 2; ++half) {
      const VD t1 = hn::Mul(u.s[half], v.c[half]);
      const VD t2 = hn::Mul(v.s[half], u.c[half]);
      const VD t3 = hn::Mul(tau, hn::Mul(u.c[half], v.c[half]));
      const VD e = hn::Sub(hn::Sub(t1, t2), t3);
      const VD bound = hn::Mul(hn::Add(hn::Add(hn::Abs(t1), hn::Abs(t2)), hn::Abs(t3)), margin);
      if (HWY_LIKELY(hn::AllTrue(dd, hn::Gt(hn::Abs(e), bound)))) {
        hn::StoreMaskBits(dd, hn::Gt(e, zero), &bits[half]);
      } else {
        const auto mu = hn::DemoteTo(df4, hn::Div(u.s[half], u.c[half]));
        const auto mv = hn::DemoteTo(df4, hn::Div(v.s[half], v.c[half]));
        hn::StoreMaskBits(df4, hn::Ge(hn::Sub(mu, mv), hn::Set(df4, threshold)), &bits[half]);
      }
    }
    const std::uint8_t all = static_cast<std::uint8_t>(bits[0] | (bits[1] << 4));
    return hn::LoadMaskBits(di, &all);
  }
#endif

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
    HWY_ALIGN double corner[kScalarGather ? 4 : 1][kMaxLanes];
    if constexpr (kScalarGather) {
      for (int j = 0; j < 4; ++j)
        for (std::size_t k = 0; k < n; ++k)
          corner[j][k] = f.integral_f64[3 * static_cast<std::size_t>(cells[j][k])];
    }
    for (std::size_t k = 0; k < n; k += nd) {
      auto depthSum = [&](int j) {
        if constexpr (kScalarGather) {
          return hn::LoadU(dd, corner[j] + k);
        } else {
          const auto i = hn::PromoteTo(di64, hn::LoadU(di32, cells[j] + k));
          return hn::GatherIndex(dd, f.integral_f64, hn::Add(hn::ShiftLeft<1>(i), i));  // cell·3
        }
      };
      const auto s = hn::Sub(hn::Sub(depthSum(3), depthSum(1)), hn::Sub(depthSum(2), depthSum(0)));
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
      if (a[0][k] != 0)
        out[k] = internal::regionMean(*f.image, a[1][k], a[2][k], a[3][k], a[4][k], false, a[5][k]);
    }
    return hn::Load(df, out);
  }

  // The lanes of a block on inner node `nd` that go right (f ≥ τ).
  HWY_INLINE MI uniformRight(const CompiledForest::Node& nd, VI x, VI y, VF scale) const {
    const auto lo = [](std::int32_t v) {
      return static_cast<std::int32_t>(static_cast<std::int16_t>(v & 0xFFFF));
    };
    const auto hi = [](std::int32_t v) {
      return static_cast<std::int32_t>(static_cast<std::int16_t>((v >> 16) & 0xFFFF));
    };
    const VI pux = probe(x, static_cast<float>(lo(nd.offset_u)), scale);
    const VI puy = probe(y, static_cast<float>(hi(nd.offset_u)), scale);
    const VI pvx = probe(x, static_cast<float>(lo(nd.offset_v)), scale);
    const VI pvy = probe(y, static_cast<float>(hi(nd.offset_v)), scale);
    const std::uint32_t cu = (nd.meta >> CompiledForest::kChannelUShift) & 3u;
    const std::uint32_t cv = (nd.meta >> CompiledForest::kChannelVShift) & 3u;
    const VI channel_u = hn::Set(di, static_cast<std::int32_t>(cu));
    const VI channel_v = hn::Set(di, static_cast<std::int32_t>(cv));
    const MI all = hn::Eq(zero_i, zero_i);
    const MI none = hn::Ne(zero_i, zero_i);
    VF value_u, value_v;
    switch (nd.meta & CompiledForest::kKindMask) {
      case 0:
        value_u = pointProbe(all, none, pux, puy, channel_u);
        value_v = pointProbe(all, none, pvx, pvy, channel_v);
        break;
      case 1:
        value_u = pointProbe(none, all, pux, puy, channel_u);
        value_v = pointProbe(none, all, pvx, pvy, channel_v);
        break;
      case 2:
#if SEMMAP_CELL_LOADS
        if constexpr (kScalarGather) {
          return depthRegionRight(pux, puy, nd.extent_u, pvx, pvy, nd.extent_v, scale,
                                  nd.threshold);
        }
#endif
        value_u =
            regionProbe(all, all, pux, puy, hn::Set(di, static_cast<std::int32_t>(nd.extent_u)),
                        channel_u, scale);
        value_v =
            regionProbe(all, all, pvx, pvy, hn::Set(di, static_cast<std::int32_t>(nd.extent_v)),
                        channel_v, scale);
        break;
      case 3:
        value_u =
            regionProbe(all, none, pux, puy, hn::Set(di, static_cast<std::int32_t>(nd.extent_u)),
                        channel_u, scale);
        value_v =
            regionProbe(all, none, pvx, pvy, hn::Set(di, static_cast<std::int32_t>(nd.extent_v)),
                        channel_v, scale);
        break;
      default: {  // the geometric kinds (4–7): one plane per probe, chosen per node
        const auto kind = static_cast<FeatureKind>(nd.meta & CompiledForest::kKindMask);
        value_u = geometryProbe(kind, cu, pux, puy);
        value_v = geometryProbe(kind, cv, pvx, pvy);
        break;
      }
    }
    return hn::RebindMask(di, hn::Ge(hn::Sub(value_u, value_v), hn::Set(df, nd.threshold)));
  }
};

// Compaction of the lanes of a mask to the front of a vector. x86 targets
// below AVX-512 have no compress instruction; Highway 1.0 emulates it with
// a 1 KiB table of packed lane indices that it declares as a local
// constexpr array, which GCC copies onto the stack on every call (`rep
// movsq`: 45 % of the AVX2 kernel's samples in a perf profile, eight copies
// per vector of pixels). This is the same table, static, and one index
// decode per mask for all three arrays of a queue. AVX-512 and the one-lane
// baseline keep Highway's compress.
#undef SEMMAP_TABLE_COMPRESS
#if HWY_ARCH_X86 && HWY_TARGET != HWY_SCALAR && HWY_TARGET != HWY_EMU128 && HWY_TARGET > HWY_AVX3
#define SEMMAP_TABLE_COMPRESS 1
// Nibble i of entry m: the lane that moves to position i when the lanes of
// mask m are packed to the front (the others follow in order).
struct CompressTable {
  std::uint32_t packed[256];
};
constexpr CompressTable makeCompressTable() {
  CompressTable t{};
  for (unsigned m = 0; m < 256; ++m) {
    std::uint32_t v = 0;
    unsigned pos = 0;
    for (unsigned lane = 0; lane < 8; ++lane)
      if (m & (1u << lane)) v |= lane << (4 * pos++);
    for (unsigned lane = 0; lane < 8; ++lane)
      if (!(m & (1u << lane))) v |= lane << (4 * pos++);
    t.packed[m] = v;
  }
  return t;
}
alignas(64) constexpr CompressTable kCompressTable = makeCompressTable();

struct Packing {
  decltype(hn::IndicesFromVec(DI(), hn::Zero(DI()))) indices;
  std::size_t count;
};
HWY_INLINE Packing packing(DI di, MI mask) {
  static_assert(HWY_LANES(std::int32_t) <= 8);
  std::uint8_t bits[8] = {0};
  hn::StoreMaskBits(di, mask, bits);
  const DU du;
  const VU packed = hn::Set(du, kCompressTable.packed[bits[0]]);
  const VU idx = hn::And(packed >> hn::ShiftLeft<2>(hn::Iota(du, 0)), hn::Set(du, 0xFu));
  return {hn::IndicesFromVec(di, hn::BitCast(di, idx)),
          static_cast<std::size_t>(hwy::PopCount(bits[0]))};
}
#else
#define SEMMAP_TABLE_COMPRESS 0
#endif

// Node queues: instead of walking a fixed block of pixels down a tree
// (whose lanes soon sit on different nodes and need gathers for every node
// field and every feature kind present), the pixels of a call are
// partitioned node by node: all pixels at a node are evaluated together with
// that node's fields broadcast and only its feature kind computed, then
// compress-stored into the left and right child's segments, depth first.
// Per-lane arithmetic is the same as the lock-step walk, so the results are
// unchanged; only the grouping differs.
template <bool kScalarGather>
void FindLeavesT(const CompiledForest& forest, const FrameView& frame, const std::int32_t* xs,
                 const std::int32_t* ys, const float* scales, std::size_t n, std::uint32_t* leaves,
                 QueueBuffers& queues) {
  if (n == 0) return;
  const DF df;
  const DI di;
  const Walker<kScalarGather> walker{df, di, DU(), frame};
  const std::size_t lanes = hn::Lanes(df);
  const std::size_t cap = n + lanes;  // slack: full-vector loads past a segment's end
  // Segment arrays (pixel id, x | y << 16, scale) and the right-child
  // staging area. Packing x and y (< 2^16: FeatureImage limits images to
  // 4096 × 4096) saves a third of the compaction's permutes and stores.
  if (queues.ints.size() < 4 * cap) queues.ints.resize(4 * cap);
  if (queues.floats.size() < 2 * cap) queues.floats.resize(2 * cap);
  std::int32_t* ids = queues.ints.data();
  std::int32_t* pxy = ids + cap;
  std::int32_t* t_ids = pxy + cap;
  std::int32_t* t_pxy = t_ids + cap;
  float* ps = queues.floats.data();
  float* t_ps = ps + cap;
  const VI low16 = hn::Set(di, 0xFFFF);
  struct Segment {
    std::uint32_t node;
    std::size_t begin;
    std::size_t count;
  };
  // Depth first: at most one pending sibling per level (RandomForest::create
  // limits the depth to kMaxDepthLimit).
  constexpr std::size_t kMaxStack = TreeTrainingParams::kMaxDepthLimit + 2;
  Segment stack[kMaxStack];
  std::size_t stack_size = 0;
  const CompiledForest::Node* nodes = forest.nodes().data();
  for (int t = 0; t < forest.numTrees(); ++t) {
    for (std::size_t i = 0; i < cap; ++i) {
      const std::size_t src = std::min(i, n - 1);  // slack lanes copy a real pixel
      ids[i] = static_cast<std::int32_t>(src);
      pxy[i] = xs[src] | (ys[src] << 16);
      ps[i] = scales[src];
    }
    std::uint32_t* tree_leaves = leaves + static_cast<std::size_t>(t) * n;
    stack[stack_size++] = {forest.roots()[static_cast<std::size_t>(t)], 0, n};
    while (stack_size > 0) {
      const Segment seg = stack[--stack_size];
      const CompiledForest::Node& nd = nodes[seg.node];
      if (nd.meta & CompiledForest::kLeafFlag) {
        for (std::size_t i = seg.begin; i < seg.begin + seg.count; ++i) {
          tree_leaves[static_cast<std::size_t>(ids[i])] = nd.leaf;
        }
        continue;
      }
      std::size_t left_end = seg.begin;  // lefts are compacted in place
      std::size_t rights = 0;            // compress path: rights at t_…[0, rights)
      std::size_t top = cap;             // table path: rights at t_…[top, cap)
      const std::size_t end = seg.begin + seg.count;
      for (std::size_t i = seg.begin; i < end; i += lanes) {
        const MI valid = hn::FirstN(di, std::min(lanes, end - i));
        const VI xy = hn::LoadU(di, pxy + i);
        const VI x = hn::And(xy, low16);
        const VI y = hn::ShiftRight<16>(xy);
        const VF scale = hn::LoadU(df, ps + i);
        const VI id = hn::LoadU(di, ids + i);
        const MI right_all = walker.uniformRight(nd, x, y, scale);
        const MI left = hn::AndNot(right_all, valid);
#if SEMMAP_TABLE_COMPRESS
        // One permutation serves both children: the table puts the left
        // lanes first and the others after them in order, so the rights
        // are lanes [count, count + rights) of the same vector. They are
        // stacked downwards from the top of the staging area (each vector
        // stored so that its right lanes end at the stack's old top; its
        // left lanes land below, in space not yet used), which reverses
        // the order of the vectors' blocks in the right child but not the
        // pixels' results. Half the permutes and mask decodes of two
        // packings.
        const Packing lp = packing(di, left);
        const std::size_t n_valid = std::min(lanes, end - i);
        const std::size_t n_right = n_valid - lp.count;
        const VI p_xy = hn::TableLookupLanes(xy, lp.indices);
        const VI p_id = hn::TableLookupLanes(id, lp.indices);
        const VI p_s = hn::TableLookupLanes(hn::BitCast(di, scale), lp.indices);
        // The in-place left stores may write whole vectors while they stay
        // inside the segment: everything before i + lanes has been read.
        if (left_end + lanes <= end) {
          hn::StoreU(p_xy, di, pxy + left_end);
          hn::StoreU(p_id, di, ids + left_end);
          hn::StoreU(p_s, di, reinterpret_cast<std::int32_t*>(ps + left_end));
        } else {
          const MI first = hn::FirstN(di, lp.count);
          hn::BlendedStore(p_xy, first, di, pxy + left_end);
          hn::BlendedStore(p_id, first, di, ids + left_end);
          hn::BlendedStore(p_s, first, di, reinterpret_cast<std::int32_t*>(ps + left_end));
        }
        left_end += lp.count;
        top -= n_right;
        // top ≥ lanes here (at most n rights below cap = n + lanes), so the
        // store starts inside the staging area.
        const std::size_t at = top - lp.count;
        if (n_valid == lanes) {
          hn::StoreU(p_xy, di, t_pxy + at);
          hn::StoreU(p_id, di, t_ids + at);
          hn::StoreU(p_s, di, reinterpret_cast<std::int32_t*>(t_ps + at));
        } else {  // the lanes past the segment's end must not reach the stack
          const MI used = hn::FirstN(di, n_valid);
          hn::BlendedStore(p_xy, used, di, t_pxy + at);
          hn::BlendedStore(p_id, used, di, t_ids + at);
          hn::BlendedStore(p_s, used, di, reinterpret_cast<std::int32_t*>(t_ps + at));
        }
#else
        const MI right = hn::And(right_all, valid);
        // Blended stores write only the selected lanes, so the in-place
        // left writes (never ahead of the read position) cannot touch the
        // next segment.
        hn::CompressBlendedStore(xy, left, di, pxy + left_end);
        hn::CompressBlendedStore(id, left, di, ids + left_end);
        left_end += hn::CompressBlendedStore(scale, hn::RebindMask(df, left), df, ps + left_end);
        hn::CompressStore(xy, right, di, t_pxy + rights);
        hn::CompressStore(id, right, di, t_ids + rights);
        rights += hn::CompressStore(scale, hn::RebindMask(df, right), df, t_ps + rights);
#endif
      }
#if SEMMAP_TABLE_COMPRESS
      const std::size_t right_begin = top;
      rights = cap - top;
#else
      const std::size_t right_begin = 0;
      (void)top;
#endif
      std::memcpy(pxy + left_end, t_pxy + right_begin, rights * sizeof(std::int32_t));
      std::memcpy(ids + left_end, t_ids + right_begin, rights * sizeof(std::int32_t));
      std::memcpy(ps + left_end, t_ps + right_begin, rights * sizeof(float));
      if (rights > 0) stack[stack_size++] = {nd.child + 1, left_end, rights};
      if (left_end > seg.begin) stack[stack_size++] = {nd.child, seg.begin, left_end - seg.begin};
    }
  }
}

void FindLeavesImpl(const CompiledForest& forest, const FrameView& frame, const std::int32_t* xs,
                    const std::int32_t* ys, const float* scales, std::size_t n,
                    std::uint32_t* leaves, QueueBuffers& queues, bool scalar_gather) {
  if (scalar_gather) {
    FindLeavesT<true>(forest, frame, xs, ys, scales, n, leaves, queues);
  } else {
    FindLeavesT<false>(forest, frame, xs, ys, scales, n, leaves, queues);
  }
}

bool UsesDepthCellsImpl(bool scalar_gather) {
  return SEMMAP_CELL_LOADS && scalar_gather;
}

const char* TargetNameImpl() {
  return hwy::TargetName(HWY_TARGET);
}

}  // namespace HWY_NAMESPACE
}  // namespace semmap::fastlabel
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace semmap::fastlabel {

HWY_EXPORT(FindLeavesImpl);
HWY_EXPORT(TargetNameImpl);
HWY_EXPORT(UsesDepthCellsImpl);

bool usesDepthCells(bool baseline, bool scalar_gather) {
  return baseline ? HWY_STATIC_DISPATCH(UsesDepthCellsImpl)(false)
                  : HWY_DYNAMIC_DISPATCH(UsesDepthCellsImpl)(scalar_gather);
}

void findLeaves(const CompiledForest& forest, const FrameView& frame, const std::int32_t* xs,
                const std::int32_t* ys, const float* scales, std::size_t n, std::uint32_t* leaves,
                QueueBuffers& queues, bool baseline, bool scalar_gather) {
  if (baseline) {
    HWY_STATIC_DISPATCH(FindLeavesImpl)(forest, frame, xs, ys, scales, n, leaves, queues, false);
  } else {
    HWY_DYNAMIC_DISPATCH(FindLeavesImpl)
    (forest, frame, xs, ys, scales, n, leaves, queues, scalar_gather);
  }
}

bool scalarGatherPreferred() {
#if HWY_ARCH_X86 && (defined(__GNUC__) || defined(__clang__))
  static const bool preferred = [] {
    __builtin_cpu_init();
    return __builtin_cpu_is("amd") && !__builtin_cpu_supports("avx512f");
  }();
  return preferred;
#else
  return false;
#endif
}

std::string targetName(bool baseline) {
  return baseline ? HWY_STATIC_DISPATCH(TargetNameImpl)() : HWY_DYNAMIC_DISPATCH(TargetNameImpl)();
}

}  // namespace semmap::fastlabel
#endif  // HWY_ONCE
