#include <pcc/fast_math.hpp>
#include <pcc/jacobian.hpp>

#include <cmath>

namespace pcc {
namespace {

// One segment and its derivatives with respect to (b_x, b_y, L): angular
// velocity w_k in the segment's base frame and translation derivative dd_k.
// m = k'(theta) / theta, so that dk/db = m b.
struct SegmentJet {
  Mat3 R;
  Vec3 d;
  Vec3 w[2];  // bending only: a length turns nothing
  Vec3 dd[3];
};

// sin and cos of theta / 2, taken for all segments before their jets: three
// independent polynomial chains side by side, which the CPU overlaps.
struct HalfAngle {
  double theta, sin_half, cos_half;
};

void segment_jet(double bx, double by, double L, const HalfAngle& h, bool with_derivatives, SegmentJet* out) {
  const double theta = h.theta;
  const double xh = 0.5 * theta;
  const double xh2 = xh * xh;
  double k, m, c;
  if (xh < 0.02) {
    c = std::cos(xh);
    // k = (1 - xh^2/6 + xh^4/120 - xh^6/5040) / 2; m = (-1/3 + xh^2/30 - xh^4/840 + xh^6/45360) / 8.
    k = 0.5 * (1.0 - xh2 / 6.0 * (1.0 - xh2 / 20.0 * (1.0 - xh2 / 42.0)));
    m = 0.125 * (-1.0 / 3.0 + xh2 * (1.0 / 30.0 - xh2 * (1.0 / 840.0 - xh2 / 45360.0)));
  } else {
    const double s = h.sin_half;
    c = h.cos_half;
    k = s / theta;
    m = (xh * c - s) / (8.0 * xh2 * xh);
  }
  const Vec3 e(bx * k, by * k, c);  // Eq. (11)
  out->R = reflection_z_flip(e);  // Eq. (31) with R_{i-1} = I
  out->d = 2.0 * k * L * e;     // Eqs. (7), (10): c = L sinc(theta/2) = 2 k L
  if (!with_derivatives) return;
  const Vec3 de_x(k + bx * bx * m, bx * by * m, -0.5 * k * bx);
  const Vec3 de_y(bx * by * m, k + by * by * m, -0.5 * k * by);
  // dR R^T = dH H with H = I - 2 e e^T and e . de = 0 gives 2 (de e^T - e de^T),
  // the skew matrix of w = 2 e x de.
  out->w[0] = 2.0 * e.cross(de_x);
  out->w[1] = 2.0 * e.cross(de_y);
  out->dd[0] = L * (2.0 * m * bx * e + 2.0 * k * de_x);
  out->dd[1] = L * (2.0 * m * by * e + 2.0 * k * de_y);
  out->dd[2] = 2.0 * k * e;
}

}  // namespace

BendingVector9 to_bending_vector(const std::array<SegmentParams, 3>& q) {
  BendingVector9 x;
  for (int i = 0; i < 3; ++i) {
    const BendingCoords c = to_bending(q[i]);
    x.segment<3>(3 * i) << c.b, c.length;
  }
  return x;
}

std::array<SegmentParams, 3> from_bending_vector(const BendingVector9& x) {
  std::array<SegmentParams, 3> q;
  for (int i = 0; i < 3; ++i) q[i] = from_bending(BendingCoords{x.segment<2>(3 * i), x(3 * i + 2)});
  return q;
}

Frame forward_kinematics_bending(const BendingVector9& x, Jacobian69* J) {
  constexpr int n = 3;
  SegmentJet jet[n];
  Mat3 R_W[n + 1];
  Vec3 p_W[n + 1];
  R_W[0].setIdentity();
  p_W[0].setZero();
  HalfAngle half[n];
  for (int i = 0; i < n; ++i) {
    half[i].theta = std::sqrt(x(3 * i) * x(3 * i) + x(3 * i + 1) * x(3 * i + 1));
    detail::fast_sincos(0.5 * half[i].theta, &half[i].sin_half, &half[i].cos_half);
  }
  for (int i = 0; i < n; ++i) {
    segment_jet(x(3 * i), x(3 * i + 1), x(3 * i + 2), half[i], J != nullptr, &jet[i]);
    if (i == 0) {  // the base frame is the identity: no products
      p_W[1] = jet[0].d;
      R_W[1] = jet[0].R;
      continue;
    }
    p_W[i + 1].noalias() = p_W[i] + R_W[i] * jet[i].d;  // Eq. (8)
    R_W[i + 1].noalias() = R_W[i] * jet[i].R;           // Eq. (6)
  }
  if (J) {
    // A change of segment i moves tip i by R_W[i] dd and turns everything
    // distal to it about tip i by omega.
    // Segment 1's base frame is the identity and a length turns nothing:
    // those products are skipped, not computed as zeros.
    const Vec3& p_end = p_W[n];
    for (int i = 0; i < n; ++i) {
      auto in_base = [&](const Vec3& v) { return i == 0 ? v : Vec3(R_W[i] * v); };  // segment i's base frame to B
      const Vec3 lever = p_end - p_W[i + 1];
      for (int k = 0; k < 2; ++k) {
        const Vec3 omega = in_base(jet[i].w[k]);
        J->block<3, 1>(0, 3 * i + k) = in_base(jet[i].dd[k]) + omega.cross(lever);
        J->block<3, 1>(3, 3 * i + k) = omega;
      }
      J->block<3, 1>(0, 3 * i + 2) = in_base(jet[i].dd[2]);
      J->block<3, 1>(3, 3 * i + 2).setZero();
    }
  }
  return Frame{R_W[n], p_W[n]};
}

}  // namespace pcc
