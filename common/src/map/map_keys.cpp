// Highway re-includes this file once per instruction set (foreach_target.h);
// HWY_DYNAMIC_DISPATCH picks the best the CPU supports at run time.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "map_keys.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"

#include <cmath>

#include "map_keys.h"

HWY_BEFORE_NAMESPACE();
namespace semmap::internal {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// The scalar twin of the vector loop (tails): the same operations.
HWY_INLINE void keyOne(const KeyFrame& f, float d, float rx, float ry, std::uint64_t& code,
                       std::uint32_t& offset) {
  const double dd = static_cast<double>(d);
  if (!(dd >= static_cast<double>(f.min_depth_m) && dd <= static_cast<double>(f.max_depth_m) &&
        dd > 0.0)) {
    code = kCodeOutOfRange;
    return;
  }
  const float xc = d * rx;
  const float yc = d * ry;
  const float zc = d;
  float p[3];
  for (int r = 0; r < 3; ++r) {
    // Eigen's order for a 3×3 product: a0 + (a1 + a2).
    const float s = f.R[3 * r] * xc + (f.R[3 * r + 1] * yc + f.R[3 * r + 2] * zc);
    p[r] = s + f.t[r];
  }
  std::uint64_t key = 0;
  std::uint32_t off = 0;
  for (int a = 0; a < 3; ++a) {
    const double v = static_cast<double>(p[a]) * f.inv_res;
    if (!(v > -32768.0 && v < 32768.0)) {
      code = kCodeOutsideMap;
      return;
    }
    const double fl = std::floor(v);
    const std::int64_t k = static_cast<std::int64_t>(fl) + 32768;
    std::int64_t o = static_cast<std::int64_t>((v - fl) * 1024.0);
    if (o > 1023) o = 1023;
    key |= static_cast<std::uint64_t>(k) << (16 * a);
    off |= static_cast<std::uint32_t>(o) << (10 * a);
  }
  code = key;
  offset = off;
}

void ComputeRowKeys(const KeyFrame& f, const KeyRow& row, std::uint64_t* HWY_RESTRICT codes,
                    std::uint32_t* HWY_RESTRICT offsets) {
  const hn::ScalableTag<double> dd;
  const hn::Rebind<float, decltype(dd)> df;
  const hn::Rebind<std::int32_t, decltype(dd)> di;
  const hn::Rebind<std::uint32_t, decltype(dd)> du32;
  const hn::Rebind<std::uint64_t, decltype(dd)> du;
  const std::size_t N = hn::Lanes(dd);
  const auto min_d = hn::Set(dd, static_cast<double>(f.min_depth_m));
  const auto max_d = hn::Set(dd, static_cast<double>(f.max_depth_m));
  const auto zero_d = hn::Zero(dd);
  const auto inv_res = hn::Set(dd, f.inv_res);
  const auto lo = hn::Set(dd, -32768.0);
  const auto hi = hn::Set(dd, 32768.0);
  const auto k1024 = hn::Set(dd, 1024.0);
  const auto bias = hn::Set(di, 32768);
  const auto max_off = hn::Set(di, 1023);
  const auto out_of_range = hn::Set(du, kCodeOutOfRange);
  const auto outside = hn::Set(du, kCodeOutsideMap);
  decltype(hn::Zero(df)) R[9];
  for (int i = 0; i < 9; ++i) R[i] = hn::Set(df, f.R[i]);
  decltype(hn::Zero(df)) T[3];
  for (int i = 0; i < 3; ++i) T[i] = hn::Set(df, f.t[i]);

  std::size_t i = 0;
  for (; i + N <= row.n; i += N) {
    const auto d = hn::LoadU(df, row.depth + i);
    const auto d64 = hn::PromoteTo(dd, d);
    const auto in_range =
        hn::And(hn::And(hn::Ge(d64, min_d), hn::Le(d64, max_d)), hn::Gt(d64, zero_d));
    const auto xc = hn::Mul(d, hn::LoadU(df, row.ray_x + i));
    const auto yc = hn::Mul(d, hn::LoadU(df, row.ray_y + i));
    const auto zc = d;
    auto inside = in_range;
    decltype(hn::Zero(di)) k[3];
    auto off = hn::Zero(di);
    for (int a = 0; a < 3; ++a) {
      // Eigen's order for a 3×3 product: a0 + (a1 + a2).
      auto s = hn::Add(hn::Mul(R[3 * a], xc),
                       hn::Add(hn::Mul(R[3 * a + 1], yc), hn::Mul(R[3 * a + 2], zc)));
      s = hn::Add(s, T[a]);
      const auto v = hn::Mul(hn::PromoteTo(dd, s), inv_res);
      inside = hn::And(inside, hn::And(hn::Gt(v, lo), hn::Lt(v, hi)));
      // Lanes outside the cube (or NaN) are zeroed here and masked below.
      const auto vin = hn::IfThenElseZero(inside, v);
      const auto fl = hn::Floor(vin);
      // |fl| < 2^15, so the int32 conversion is exact.
      k[a] = hn::Add(hn::DemoteTo(di, fl), bias);
      const auto o = hn::Min(hn::DemoteTo(di, hn::Mul(hn::Sub(vin, fl), k1024)), max_off);
      off = hn::Or(off, hn::ShiftLeftSame(o, 10 * a));
    }
    const auto xy = hn::BitCast(du32, hn::Or(k[0], hn::ShiftLeft<16>(k[1])));
    const auto key = hn::Or(hn::PromoteTo(du, xy),
                            hn::ShiftLeft<32>(hn::PromoteTo(du, hn::BitCast(du32, k[2]))));
    auto code = hn::IfThenElse(hn::RebindMask(du, inside), key, outside);
    code = hn::IfThenElse(hn::RebindMask(du, in_range), code, out_of_range);
    hn::StoreU(code, du, codes + i);
    hn::StoreU(hn::BitCast(du32, off), du32, offsets + i);
  }
  for (; i < row.n; ++i) keyOne(f, row.depth[i], row.ray_x[i], row.ray_y[i], codes[i], offsets[i]);
}

}  // namespace HWY_NAMESPACE
}  // namespace semmap::internal
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace semmap::internal {

HWY_EXPORT(ComputeRowKeys);

void computeRowKeys(const KeyFrame& frame, const KeyRow& row, std::uint64_t* codes,
                    std::uint32_t* offsets) {
  HWY_DYNAMIC_DISPATCH(ComputeRowKeys)(frame, row, codes, offsets);
}

}  // namespace semmap::internal
#endif
