#include <pcc/fast_math.hpp>
#include <pcc/segment.hpp>

#include <cmath>

namespace pcc {

const char* to_string(GeometryStatus status) {
  switch (status) {
    case GeometryStatus::kOk: return "ok";
    case GeometryStatus::kCoincidentEnds: return "coincident ends";
    case GeometryStatus::kEqualOrientations: return "equal orientations";
    case GeometryStatus::kCircle: return "coincident ends with equal orientations (circle)";
    case GeometryStatus::kCoplanar: return "coplanar tips (Eq. (48) has rank 1)";
    case GeometryStatus::kSingular: return "singular construction";
    case GeometryStatus::kNotReachable: return "not reachable";
    case GeometryStatus::kInvalidInput: return "invalid input";
  }
  return "unknown";
}

double wrap_to_pi(double a) {
  if (!std::isfinite(a)) return a;
  a = std::remainder(a, 2.0 * M_PI);  // [-pi, pi]
  if (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

double sinc(double x) {
  double s = 0.0, c;
  if (!(std::abs(x) < detail::kSincSeriesBelow)) detail::fast_sincos(x, &s, &c);  // else sinc_from_sin's series
  return detail::sinc_from_sin(x, s);
}

BendingCoords to_bending(const SegmentParams& q) {
  return BendingCoords{Vec2(q.theta * std::cos(q.phi), q.theta * std::sin(q.phi)), q.length};
}

SegmentParams from_bending(const BendingCoords& c) {
  const double theta = c.b.norm();
  // atan2 is in [-pi, pi]; the convention is (-pi, pi] (atan2(-0, x < 0) = -pi).
  double phi = theta > 0.0 ? std::atan2(c.b.y(), c.b.x()) : 0.0;
  if (phi <= -M_PI) phi = M_PI;
  return SegmentParams{theta, phi, c.length};
}

Mat3 rotation_from_vector(const Vec3& w) {
  const double angle = w.norm();
  Mat3 W;
  W << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  // R = I + sinc(a) W + (1 - cos a)/a^2 W^2, with (1 - cos a)/a^2 = sinc(a/2)^2 / 2.
  const double h = sinc(0.5 * angle);
  return Mat3::Identity() + sinc(angle) * W + 0.5 * h * h * (W * W);
}

Vec3 rotation_vector(const Mat3& R) {
  return rotation_vector(Eigen::Quaterniond(R));  // Shepperd's method: accurate near 0 and near pi
}

Vec3 rotation_vector(const Eigen::Quaterniond& q_any) {
  Eigen::Quaterniond q = q_any;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const double n = q.vec().norm();
  if (n == 0.0) return Vec3::Zero();
  const double angle = 2.0 * detail::fast_atan2(n, q.w());
  return (angle / n) * q.vec();
}

Eigen::Quaterniond canonical_quaternion(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

double orientation_distance(const Mat3& R_a, const Mat3& R_b) {
  return rotation_vector(R_a.transpose() * R_b).norm();
}

// Eq. (11) in bending coordinates: sin(theta/2) (cos phi, sin phi) = b/2 sinc(theta/2).
Vec3 unit_chord_local(const Vec2& b) {
  const double half = 0.5 * b.norm();
  const double k = 0.5 * sinc(half);
  return Vec3(k * b.x(), k * b.y(), std::cos(half));
}

Vec3 unit_chord_local(const SegmentParams& q) {
  const double s = std::sin(0.5 * q.theta);
  return Vec3(s * std::cos(q.phi), s * std::sin(q.phi), std::cos(0.5 * q.theta));
}

double chord_length(const SegmentParams& q) { return q.length * sinc(0.5 * q.theta); }

namespace {
Frame transform_from_chord(const Vec3& e, double c) {
  Frame T;
  T.R = reflection_z_flip(e);  // Eqs. (2)-(5) as Eq. (31) with R_{i-1} = I
  T.p = c * e;                 // Eqs. (7), (9)
  return T;
}
}  // namespace

// unit_chord_local and chord_length with sin(theta/2) taken once.
Frame segment_transform(const SegmentParams& q) {
  const double half = 0.5 * q.theta;
  const double s = std::sin(half), ch = std::cos(half);
  const double k = detail::sinc_from_sin(half, s);  // sinc(half)
  return transform_from_chord(Vec3(s * std::cos(q.phi), s * std::sin(q.phi), ch), q.length * k);
}

Frame segment_transform(const BendingCoords& c) {
  return transform_from_chord(unit_chord_local(c.b), c.length * sinc(0.5 * c.b.norm()));
}

void forward_kinematics(const SegmentParams* q, int n, Frame* tips, const Frame& base) {
  tips[0] = base;
  for (int i = 0; i < n; ++i) {
    const Frame T = segment_transform(q[i]);
    tips[i + 1].p.noalias() = tips[i].p + tips[i].R * T.p;  // Eq. (8)
    tips[i + 1].R.noalias() = tips[i].R * T.R;              // Eq. (6)
  }
}

SegmentFromTip segment_from_tip(const Frame& base, const Vec3& p_tip) {
  SegmentFromTip out;
  out.tip.p = p_tip;
  const Vec3 d_local = base.R.transpose() * (p_tip - base.p);  // Eq. (8) solved for d_i^{i-1}
  const double c = d_local.norm();
  if (!(c > 0.0) || !std::isfinite(c)) {
    out.status = std::isfinite(c) ? GeometryStatus::kCoincidentEnds : GeometryStatus::kInvalidInput;
    out.tip.R = base.R;
    return out;
  }
  const Vec3 e = d_local / c;
  const double rho = std::hypot(e.x(), e.y());
  const double half = std::atan2(rho, e.z());  // theta/2 from Eq. (11)
  out.params.theta = 2.0 * half;
  out.params.phi = rho > 0.0 ? wrap_to_pi(std::atan2(e.y(), e.x())) : 0.0;
  const double k = sinc(half);
  if (!(k > 1e-15)) {  // theta = 2 pi: a full circle has no chord, L is unbounded
    out.status = GeometryStatus::kSingular;
    out.tip.R = base.R;
    return out;
  }
  out.params.length = c / k;  // Eq. (10)
  out.tip.R = base.R * reflection(e) * z_flip();  // Eq. (31), written in the base frame of the segment
  return out;
}

GeometryStatus params_from_tips(const Frame& base, const Vec3* tips_p, int n, SegmentParams* params, Frame* frames) {
  Frame current = base;
  if (frames) frames[0] = base;
  for (int i = 0; i < n; ++i) {
    const SegmentFromTip s = segment_from_tip(current, tips_p[i]);
    if (s.status != GeometryStatus::kOk) return s.status;
    params[i] = s.params;
    current = s.tip;
    if (frames) frames[i + 1] = current;
  }
  return GeometryStatus::kOk;
}

}  // namespace pcc
