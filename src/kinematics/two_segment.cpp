#include <pcc/fast_math.hpp>
#include <pcc/one_segment.hpp>
#include <pcc/segment.hpp>
#include <pcc/two_segment.hpp>

#include <cmath>
#include <limits>

#include "internal.hpp"

namespace pcc {
namespace detail {

double row_conditioning(const Mat3& M) {
  const double n = M.row(0).norm() * M.row(1).norm() * M.row(2).norm();
  return n > 0.0 ? std::abs(M.determinant()) / n : 0.0;
}

bool solve3(const Mat3& M, const Vec3& rhs, Vec3* x, double min_conditioning, double* conditioning) {
  const double k = row_conditioning(M);
  if (conditioning) *conditioning = k;
  if (!(k > min_conditioning)) return false;
  *x = M.inverse() * rhs;  // fixed-size 3x3 inverse: cofactors, no allocation
  return x->allFinite();
}

void frame_residuals(const Frame& fk, const Frame& target, double* position_m, double* orientation_rad) {
  *position_m = (fk.p - target.p).norm();
  *orientation_rad = orientation_distance(fk.R, target.R);
}

}  // namespace detail

RotationAxis rotation_axis(const Mat3& R_a, const Mat3& R_b, double angle_tolerance) {
  return rotation_axis_from_vector(R_a * rotation_vector(R_a.transpose() * R_b),  // axis of R_a^T R_b, in B
                                   angle_tolerance);
}

RotationAxis rotation_axis_from_vector(const Vec3& omega_B, double angle_tolerance) {
  RotationAxis out;
  out.omega = omega_B;
  out.angle = out.omega.norm();
  if (out.angle > 0.0) out.s = out.omega / out.angle;
  if (!(out.angle > angle_tolerance)) out.status = GeometryStatus::kEqualOrientations;
  return out;
}

Vec3 rotation_axis_eq35(const Mat3& R_a, const Mat3& R_b) {
  const Mat3 K = R_a.transpose() * R_b - R_b.transpose() * R_a;  // Eq. (35)
  return R_a * Vec3(K(2, 1), K(0, 2), K(1, 0));
}

TwoSegmentReachability two_segment_reachability(const Frame& a, const Frame& b, double tolerance) {
  TwoSegmentReachability out;
  const RotationAxis ax = rotation_axis(a.R, b.R);
  out.s = ax.s;
  const Vec3 delta = b.p - a.p;
  const bool equal_R = ax.status == GeometryStatus::kEqualOrientations;
  if (!delta.allFinite() || !ax.omega.allFinite()) {
    out.status = GeometryStatus::kInvalidInput;
    return out;
  }
  if (delta.norm() <= detail::kCoincidentTolerance_m) {
    // Sec. VI-A: with equal orientations the two segments close a circle;
    // otherwise both lengths must vanish.
    out.status = equal_R ? GeometryStatus::kCircle : GeometryStatus::kCoincidentEnds;
    out.reachable = equal_R;
    return out;
  }
  if (equal_R) {  // Sec. VI-A case 2: s arbitrary, collinear chords reach any d_b
    out.status = GeometryStatus::kEqualOrientations;
    out.reachable = true;
    return out;
  }
  out.residual_m = std::abs(delta.dot(ax.s));                  // Eq. (32)
  out.residual_rad = std::abs(ax.omega.dot(delta / delta.norm()));  // the same, as a tilt of omega
  out.reachable = out.residual_m <= tolerance || out.residual_rad <= tolerance;
  return out;
}

TipCircle tip_circle(const Frame& a, const Frame& b) {
  TipCircle out;
  const RotationAxis ax = rotation_axis(a.R, b.R);
  const Vec3 delta = b.p - a.p;
  const bool equal_R = ax.status == GeometryStatus::kEqualOrientations;
  out.normal = ax.s;
  if (delta.norm() <= detail::kCoincidentTolerance_m) {
    out.status = equal_R ? GeometryStatus::kCircle : GeometryStatus::kCoincidentEnds;  // Eq. (50)
    out.center = a.p;
    out.radius = equal_R ? std::numeric_limits<double>::quiet_NaN() : 0.0;
    return out;
  }
  if (equal_R) {  // the circle degenerates to the line through d_a and d_b (Eq. (52))
    out.status = GeometryStatus::kEqualOrientations;
    out.center = 0.5 * (a.p + b.p);
    out.radius = std::numeric_limits<double>::infinity();
    return out;
  }
  // Eq. (42) with the origin moved to d_a (better rounding): rows s,
  // (w_a - w_b) for the best conditioned w in {x, y, z} (Eq. (40)), and
  // (d_a - d_b); right-hand side 0, -w_b . Delta, -|Delta|^2 / 2.
  double best_k = -1.0;
  Vec3 best_u = Vec3::Zero();
  for (int w = 0; w < 3; ++w) {
    Mat3 M;
    M.row(0) = ax.s.transpose();
    M.row(1) = (a.R.col(w) - b.R.col(w)).transpose();
    M.row(2) = (-delta).transpose();
    const Vec3 rhs(0.0, -b.R.col(w).dot(delta), -0.5 * delta.squaredNorm());
    Vec3 u;
    double k = 0.0;
    if (detail::solve3(M, rhs, &u, 0.0, &k) && k > best_k) {
      best_k = k;
      best_u = u;
      out.row_used = w;
    }
  }
  if (best_k <= 1e-14) {
    out.status = GeometryStatus::kSingular;
    return out;
  }
  out.center = a.p + best_u;
  out.radius = best_u.norm();  // Eq. (41)
  return out;
}

Vec3 tip_circle_point(const TipCircle& circle, const Vec3& from, double angle_rad) {
  return circle.center + rotation_from_vector(angle_rad * circle.normal) * (from - circle.center);
}

TwoSegmentSolution two_segment_from_middle_tip(const Frame& a, const Frame& b, const Vec3& p_middle) {
  TwoSegmentSolution out;
  const Vec3 tips[2] = {p_middle, b.p};
  out.status = params_from_tips(a, tips, 2, out.segments.data());
  if (out.status != GeometryStatus::kOk) return out;
  forward_kinematics(out.segments.data(), 2, out.frames.data(), a);
  detail::frame_residuals(out.frames[2], b, &out.position_residual, &out.orientation_residual);
  return out;
}

TwoSegmentSolution two_segment_from_eta(const Frame& a, const Frame& b, double eta_rad) {
  TwoSegmentSolution out;
  const RotationAxis ax = rotation_axis(a.R, b.R);
  if (ax.status != GeometryStatus::kOk) {
    out.status = ax.status;
    return out;
  }
  const Vec3 z_a = a.R.col(2), z_b = b.R.col(2);
  const Vec3 z_i = -(rotation_from_vector(eta_rad * ax.s) * z_a);  // Eq. (36)
  // Eq. (38) with the origin at d_a: rows s, z_i - z_a, z_b - z_i.
  Mat3 M;
  M.row(0) = ax.s.transpose();
  M.row(1) = (z_i - z_a).transpose();
  M.row(2) = (z_b - z_i).transpose();
  const Vec3 rhs(0.0, 0.0, (z_b - z_i).dot(b.p - a.p));
  Vec3 d_rel;
  if (!detail::solve3(M, rhs, &d_rel, 1e-12)) {
    out.status = GeometryStatus::kSingular;
    return out;
  }
  return two_segment_from_middle_tip(a, b, a.p + d_rel);
}

Vec3 two_segment_middle_tip(const Frame& a, const Frame& b, double tau, GeometryStatus* status) {
  return two_segment_middle_tip(a, b, rotation_axis(a.R, b.R), tau, status);
}

namespace {
// rotation_from_vector(w) * v without forming the matrix (the global
// search builds a member per call): v + sinc(a) w x v + sinc(a/2)^2 / 2
// w x (w x v) with a = |w| and sinc(a) = sinc(a/2) cos(a/2), given
// h = sinc(a/2) and c = cos(a/2).
Vec3 rotate_by_vector(const Vec3& w, const Vec3& v, double h, double c) {
  const Vec3 wv = w.cross(v);
  return v + (h * c) * wv + (0.5 * h * h) * w.cross(wv);
}
}  // namespace

Vec3 two_segment_middle_tip(const Frame& a, const Frame& b, const RotationAxis& ax, double tau, GeometryStatus* status) {
  return two_segment_middle_tip(a.p, b.p, ax, tau, status);
}

Vec3 two_segment_middle_tip(const Vec3& p_a, const Vec3& p_b, const RotationAxis& ax, double tau,
                            GeometryStatus* status) {
  const Vec3 delta = p_b - p_a;
  const double len = delta.norm();
  GeometryStatus st = GeometryStatus::kOk;
  Vec3 m = p_a;
  if (!(len > detail::kCoincidentTolerance_m)) {
    st = ax.status == GeometryStatus::kEqualOrientations ? GeometryStatus::kCircle : GeometryStatus::kCoincidentEnds;
  } else {
    // Eq. (51): R_b R_a^T = H(e_2) H(e_1) is a rotation by twice the angle from
    // e_1 to e_2 about e_1 x e_2 = s, so e_2 = Rot(s, angle/2) e_1, both in the
    // tip plane, and Delta = c_1 e_1 + c_2 e_2 (sine rule in that plane).
    // c_1 = |Delta| sin(k x) / sin(x) with k = 1 - tau, x = angle / 2, as
    // k sinc(k x) / sinc(x) (smooth at x = 0). Its two sines and e_1's
    // rotation w (its half-angle's sin and cos) are taken side by side:
    // three independent polynomial chains the CPU overlaps (this runs for
    // every family member).
    const double half = 0.5 * ax.angle;
    const double k = 1.0 - tau;
    const Vec3 w = -0.5 * tau * ax.omega;
    const double w_half = 0.5 * w.norm();
    double s_w, c_w, s_k, c_k, s_h, c_h;
    detail::fast_sincos(w_half, &s_w, &c_w);
    detail::fast_sincos(k * half, &s_k, &c_k);
    detail::fast_sincos(half, &s_h, &c_h);
    const Vec3 e1 = rotate_by_vector(w, delta / len, detail::sinc_from_sin(w_half, s_w), c_w);
    const double c1 = len * (k * detail::sinc_from_sin(k * half, s_k) / detail::sinc_from_sin(half, s_h));
    m = p_a + c1 * e1;
    if (ax.status == GeometryStatus::kEqualOrientations) st = GeometryStatus::kEqualOrientations;
  }
  if (status) *status = st;
  return m;
}

TwoSegmentSolution two_segment_from_chord_fraction(const Frame& a, const Frame& b, double tau) {
  GeometryStatus st;
  const Vec3 m = two_segment_middle_tip(a, b, tau, &st);
  if (st == GeometryStatus::kCoincidentEnds || st == GeometryStatus::kCircle) {
    TwoSegmentSolution out;
    out.status = st;
    return out;
  }
  return two_segment_from_middle_tip(a, b, m);
}

}  // namespace pcc
