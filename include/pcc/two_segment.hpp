// Two-segment results (paper Sec. IV and Sec. VI-A): reachability, the tip
// circle, and inverse kinematics over its one-parameter redundancy.
#pragma once

#include <pcc/types.hpp>

namespace pcc {

/// Rotation between two orientations, Eqs. (34)-(35): s is the unit axis of
/// R_b R_a^T in B (the paper's s_i = R_{i-1} {s_x, s_y, s_z}), angle in [0, pi],
/// omega = angle * s. Eq. (35) reads s from the skew part of R_a^T R_b, which
/// vanishes at angle pi; here the axis comes from the quaternion of R_a^T R_b
/// (Shepperd's method), accurate at 0, pi and in between. status is
/// kEqualOrientations when angle <= angle_tolerance (s is then arbitrary and
/// reported as the best guess, omega stays exact).
struct RotationAxis {
  GeometryStatus status = GeometryStatus::kOk;
  Vec3 s = Vec3::UnitZ();
  double angle = 0.0;
  Vec3 omega = Vec3::Zero();
};
inline constexpr double kEqualOrientationTolerance_rad = 1e-12;  // rotation_axis()'s default
RotationAxis rotation_axis(const Mat3& R_a, const Mat3& R_b, double angle_tolerance = kEqualOrientationTolerance_rad);
/// The axis of the rotation vector omega_B (in B) of R_b R_a^T, as above.
RotationAxis rotation_axis_from_vector(const Vec3& omega_B, double angle_tolerance = kEqualOrientationTolerance_rad);

/// The literal Eq. (35): the vector of the skew matrix R_a^T R_b - R_b^T R_a,
/// mapped to B. Its norm is 2 sin(angle): use rotation_axis() for computation.
Vec3 rotation_axis_eq35(const Mat3& R_a, const Mat3& R_b);

/// Two-segment reachability criterion, Eq. (32): (d_b - d_a) . s = 0 with s from
/// Eq. (35). Two residuals measure how far b is from a reachable frame:
/// residual_m = |(d_b - d_a) . s| [m] (move d_b into the tip plane) and
/// residual_rad = |omega . (d_b - d_a)^| [rad] (tilt the rotation axis into the
/// plane normal to d_b - d_a). b is reachable when either is within tolerance;
/// the second matters near equal orientations, where s itself is ill-defined.
/// Degenerate cases (Sec. VI-A): equal orientations are reachable (straight or
/// S-shaped, collinear chords), coincident ends with equal orientations are
/// reachable (a circle), coincident ends with different orientations are not
/// (zero lengths).
struct TwoSegmentReachability {
  GeometryStatus status = GeometryStatus::kOk;
  bool reachable = false;
  double residual_m = 0.0;
  double residual_rad = 0.0;
  Vec3 s = Vec3::UnitZ();
};
TwoSegmentReachability two_segment_reachability(const Frame& a, const Frame& b, double tolerance = 1e-9);

/// The tip circle, Eq. (42): all middle tips of two-segment robots from frame a
/// to frame b lie on the circle with this centre u, unit normal s (Eq. (35))
/// and radius |u - d_a| (Eq. (41)). The second row of Eq. (42) may use the x,
/// y or z instance of Eq. (40); the best conditioned one is chosen
/// (row_used = 0, 1, 2). Degenerate cases: kCoincidentEnds (the circle is the
/// point d_a, radius 0), kEqualOrientations (the circle is the line through d_a
/// and d_b, radius infinite), kCircle (any middle tip).
struct TipCircle {
  GeometryStatus status = GeometryStatus::kOk;
  Vec3 center = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  double radius = 0.0;
  int row_used = 2;
};
TipCircle tip_circle(const Frame& a, const Frame& b);

/// The point of a (non-degenerate) tip circle reached by rotating `from` (a
/// point of the circle, e.g. d_a) by angle_rad about the normal.
Vec3 tip_circle_point(const TipCircle& circle, const Vec3& from, double angle_rad);

/// A two-segment configuration with its frames and how well it reaches b.
struct TwoSegmentSolution {
  GeometryStatus status = GeometryStatus::kOk;
  std::array<SegmentParams, 2> segments{};
  std::array<Frame, 3> frames{};   // a, middle tip, FK end
  double position_residual = 0.0;  // |p_FK - p_b| [m]
  double orientation_residual = 0.0;  // angle between R_FK and R_b [rad]
};

/// IK from a chosen middle tip (a point of the tip circle): the parameters of
/// both segments follow from the tips (Sec. II, last paragraph).
TwoSegmentSolution two_segment_from_middle_tip(const Frame& a, const Frame& b, const Vec3& p_middle);

/// IK from the cone angle eta, Eqs. (36)-(38): z_i = -R(s, eta) z_{i-1}, the
/// middle tip from the 3x3 system of Eq. (38) (kSingular where it has no unique
/// solution), and R_i from Eq. (31).
TwoSegmentSolution two_segment_from_eta(const Frame& a, const Frame& b, double eta_rad);

/// IK from the middle tip's position along the circle, scaled to the chord
/// (robust parametrisation; an extension of Sec. IV-C). With Delta = d_b - d_a,
/// omega = angle * s (Eq. (35)) and Eq. (51) (R_b R_a^T = H(e_2) H(e_1)), the
/// chords are e_1 = Rot(-tau omega / 2) Delta^, e_2 = Rot((1 - tau) omega / 2)
/// Delta^ with lengths c_1 = |Delta| sin((1-tau) angle/2) / sin(angle/2),
/// c_2 = |Delta| sin(tau angle/2) / sin(angle/2). tau = 0 and 1 put the middle
/// tip on d_a and d_b; tau in (0, 1) is the arc between them; the middle tip
/// moves about |Delta| per unit tau whatever the radius, and the formula is
/// smooth through angle = 0 (the equal-orientation line, Sec. VI-A case 2).
/// For coincident ends the status is kCoincidentEnds or kCircle and no
/// configuration is produced.
Vec3 two_segment_middle_tip(const Frame& a, const Frame& b, double tau, GeometryStatus* status = nullptr);
/// The same with ax = rotation_axis(a.R, b.R) given (a caller that needs it
/// too computes it once).
Vec3 two_segment_middle_tip(const Frame& a, const Frame& b, const RotationAxis& ax, double tau,
                            GeometryStatus* status = nullptr);
/// The same from the two tips' positions alone: given ax, the orientations
/// enter only through it.
Vec3 two_segment_middle_tip(const Vec3& p_a, const Vec3& p_b, const RotationAxis& ax, double tau,
                            GeometryStatus* status = nullptr);
TwoSegmentSolution two_segment_from_chord_fraction(const Frame& a, const Frame& b, double tau);

}  // namespace pcc
