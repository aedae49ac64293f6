// Three-segment results (paper Sec. V and Sec. VI-B): the tip sphere and inverse
// kinematics over its three-parameter redundancy.
#pragma once

#include <pcc/types.hpp>

namespace pcc {

/// The tip sphere, Eq. (48): tips 1 and 2 of every three-segment robot from
/// frame a to frame b are equidistant (radius) from the centre o.
/// Degenerate cases (Sec. VI-B): kCoincidentEnds (the sphere is the point d_a,
/// radius 0); kCoplanar when the matrix of Eq. (48) has rank 1 (Eq. (56)): the
/// tips lie in the degenerate plane through d_a with unit normal plane_normal,
/// built as Sec. VI-B describes; centre and radius are then meaningless.
/// kSingular when Eq. (48) has rank 1 but d_b is off that plane: the bisecting
/// planes are then parallel and there is no sphere or plane (a case the paper
/// does not discuss; such targets are reached with two parallel chords).
struct TipSphere {
  GeometryStatus status = GeometryStatus::kOk;
  Vec3 center = Vec3::Zero();
  double radius = 0.0;
  Vec3 plane_normal = Vec3::UnitZ();  // only for kCoplanar
  double conditioning = 0.0;          // |det M| / prod |rows|, 0 when rank < 3
};
TipSphere tip_sphere(const Frame& a, const Frame& b, double coplanar_tolerance = 1e-12);

/// A three-segment configuration, its frames and how well it reaches b.
struct ThreeSegmentSolution {
  GeometryStatus status = GeometryStatus::kOk;
  std::array<SegmentParams, 3> segments{};
  std::array<Frame, 4> frames{};      // a, tip 1, tip 2, FK end
  double position_residual = 0.0;     // |p_FK - p_b| [m]
  double orientation_residual = 0.0;  // angle between R_FK and R_b [rad]
};

/// IK from both intermediate tips (tip 1 on the sphere, tip 2 on the tip circle
/// of frame 1 and b): parameters from tips (Sec. II) and residuals by FK.
ThreeSegmentSolution three_segment_from_tips(const Frame& a, const Frame& b, const Vec3& p_tip1, const Vec3& p_tip2);

/// IK from a point of the tip sphere (or of the degenerate plane) for tip 1 and
/// the position tau of tip 2 on the resulting tip circle, in the chord-scaled
/// parametrisation of two_segment_middle_tip().
ThreeSegmentSolution three_segment_from_sphere_point(const Frame& a, const Frame& b, const Vec3& p_tip1, double tau);

/// IK from (theta_1, phi_1, eta), Eqs. (43)-(46): R_1 from Eq. (43), the chord
/// c_1 from Eq. (46) (kSingular where its denominator vanishes), d_1 from
/// Eq. (44), and tip 2 from the cone angle eta of Eqs. (36)-(38).
ThreeSegmentSolution three_segment_from_theta_phi_eta(const Frame& a, const Frame& b, double theta1_rad,
                                                      double phi1_rad, double eta_rad);

/// Frame 1 (tip 1 and R_1) from (theta_1, phi_1), Eqs. (43)-(46), as used by
/// the two functions around it: kEqualOrientations when R_1 = R_b (c_1 is
/// free, Sec. VI-A), kSingular where Eq. (46)'s denominator vanishes.
GeometryStatus three_segment_first_frame(const Frame& a, const Frame& b, double theta1_rad, double phi1_rad,
                                         Frame* frame1);

/// The same with tip 2 chosen by the chord-scaled tau instead of eta.
ThreeSegmentSolution three_segment_from_theta_phi_tau(const Frame& a, const Frame& b, double theta1_rad,
                                                      double phi1_rad, double tau);

/// IK from a specified orientation R_1 of tip 1 (end of Sec. V-B): R_1 fixes
/// the chord direction e_1 by Eq. (25); the line d_a + c e_1 meets the tip
/// sphere at d_a and at c = 2 (o - d_a) . e_1, which is tip 1. Tip 2 is chosen
/// by tau. kInvalidInput if R_1 is not one-segment-reachable from R_a.
ThreeSegmentSolution three_segment_from_intermediate_orientation(const Frame& a, const Frame& b, const Mat3& R_1,
                                                                 double tau);

}  // namespace pcc
