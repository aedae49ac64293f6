// atan2 within three ulp at a third of glibc's cost. glibc's atan2 is
// the IBM correctly rounded one, about 150 instructions a call: three calls
// per member of the paper's solution family (each segment's half-angle) made
// it a fifth of an inextensible far jump (docs/benchmarks.md, twelfth
// session). Finite arguments take the fast path; zeros, infinities and NaN
// are std::atan2's.
#pragma once

#include <cmath>

namespace pcc::detail {

// atan(k / 16), k = 0..16, correctly rounded (computed to 50 digits).
inline constexpr double kAtanSixteenths[17] = {
    0.0,                 0.06241880999595735, 0.12435499454676144, 0.18534794999569476, 0.24497866312686414,
    0.3028848683749714,  0.35877067027057225, 0.4124104415973873,  0.4636476090008061,  0.5123894603107377,
    0.5585993153435624,  0.6022873461349642,  0.6435011087932844,  0.6823165548747481,  0.7188299996216245,
    0.7531512809621944,  0.7853981633974483};

inline double fast_atan2(double y, double x) noexcept {
  const double ay = std::abs(y), ax = std::abs(x);
  const bool swap = ay > ax;  // reduce to t = min / max in [0, 1]
  const double num = swap ? ax : ay, den = swap ? ay : ax;
  if (!(den > 0.0 && den <= 1.7976931348623157e308 && num <= den)) return std::atan2(y, x);  // 0, inf, NaN
  const double t = num / den;
  // atan(t) = atan(c) + atan(u) for the nearest c = k / 16 (exact in binary)
  // and u = (t - c) / (1 + t c), |u| <= 1/32: the series of atan(u) to u^11
  // (the next term is below 1e-19 of u).
  const int k = static_cast<int>(t * 16.0 + 0.5);
  const double c = 0.0625 * k;
  const double u = (t - c) / (1.0 + t * c);
  const double u2 = u * u;
  const double series =
      u + u * u2 * (-1.0 / 3 + u2 * (1.0 / 5 + u2 * (-1.0 / 7 + u2 * (1.0 / 9 + u2 * (-1.0 / 11)))));
  double r = kAtanSixteenths[k] + series;
  // pi / 2 and pi as a double and the rest, so the reflections keep the ulp.
  if (swap) r = (1.5707963267948966 - r) + 6.123233995736766e-17;
  if (x < 0.0) r = (3.141592653589793 - r) + 1.2246467991473532e-16;
  return std::copysign(r, y);
}

}  // namespace pcc::detail
