// atan2 and sincos within three ulp of the C library's, in about 60 % of
// its time (a loop of calls here; a third to a half of its instructions).
// glibc's are the IBM correctly rounded ones: atan2 is about 150
// instructions a call, and three calls per member of the paper's solution
// family (each segment's half-angle) made it a fifth of an inextensible far
// jump; sin and cos are the forward kinematics' (one pair per segment) and
// the family's tip circle (docs/benchmarks.md, twelfth session). Zeros,
// infinities, NaN and (sincos) arguments beyond 1e5 take the library's.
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

// sin(x) and cos(x): x reduced by the nearest multiple k of pi / 2 (pi / 2
// split in two 33-bit parts, so k p1 and k p2 are exact for |k| < 2^20, and
// the rest), then the Taylor series on |r| <= pi / 4 to r^17 and r^16 (the
// next terms are below 1e-18 of the result).
inline void fast_sincos(double x, double* sin_x, double* cos_x) noexcept {
  if (!(std::abs(x) <= 1e5)) {
    *sin_x = std::sin(x);
    *cos_x = std::cos(x);
    return;
  }
  // Round to nearest (even) by the 1.5 * 2^52 shift, exact for |x 2 / pi| <
  // 2^51: std::nearbyint without its libm call.
  const double k = (x * 0.6366197723675814 + 6755399441055744.0) - 6755399441055744.0;  // 2 / pi
  const double r = ((x - k * 1.5707963267341256) - k * 6.077100506303966e-11) - k * 2.0222662487959506e-21;
  const double r2 = r * r;
  const double s =
      r + r * r2 *
              (-0.16666666666666666 +
               r2 * (0.008333333333333333 +
                     r2 * (-0.0001984126984126984 +
                           r2 * (2.7557319223985893e-06 +
                                 r2 * (-2.505210838544172e-08 +
                                       r2 * (1.6059043836821613e-10 +
                                             r2 * (-7.647163731819816e-13 + r2 * 2.8114572543455206e-15)))))));
  const double c =
      1.0 + r2 * (-0.5 +
                  r2 * (0.041666666666666664 +
                        r2 * (-0.001388888888888889 +
                              r2 * (2.48015873015873e-05 +
                                    r2 * (-2.755731922398589e-07 +
                                          r2 * (2.08767569878681e-09 +
                                                r2 * (-1.1470745597729725e-11 + r2 * 4.779477332387385e-14)))))));
  switch (static_cast<long>(k) & 3) {  // the quadrant
    case 0: *sin_x = s, *cos_x = c; break;
    case 1: *sin_x = c, *cos_x = -s; break;
    case 2: *sin_x = -s, *cos_x = -c; break;
    default: *sin_x = -c, *cos_x = s; break;
  }
}

// Below this |x| sinc is its series: the next term, x^6 / 5040, is under
// 2e-22 (exact in double), and sin(x) is not needed.
constexpr double kSincSeriesBelow = 1e-3;

// sinc(x) = sin(x) / x from s = sin(x) (fast_sincos), for callers that
// take sin and cos together: sinc()'s value bit for bit, with its series
// below kSincSeriesBelow (where s is not read).
inline double sinc_from_sin(double x, double s) noexcept {
  if (std::abs(x) < kSincSeriesBelow) {
    const double x2 = x * x;
    return 1.0 - x2 / 6.0 * (1.0 - x2 / 20.0);
  }
  return s / x;
}

}  // namespace pcc::detail
