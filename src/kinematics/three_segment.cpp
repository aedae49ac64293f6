#include <pcc/one_segment.hpp>
#include <pcc/segment.hpp>
#include <pcc/three_segment.hpp>
#include <pcc/two_segment.hpp>

#include <algorithm>
#include <cmath>

#include "internal.hpp"

namespace pcc {

TipSphere tip_sphere(const Frame& a, const Frame& b, double coplanar_tolerance) {
  TipSphere out;
  const Vec3 delta = b.p - a.p;
  // Eq. (48) with the origin at d_a: rows x_a - x_b, y_a - y_b, z_a + z_b and
  // right-hand side -x_b . Delta, -y_b . Delta, z_b . Delta.
  Mat3 M;
  M.row(0) = (a.R.col(0) - b.R.col(0)).transpose();
  M.row(1) = (a.R.col(1) - b.R.col(1)).transpose();
  M.row(2) = (a.R.col(2) + b.R.col(2)).transpose();
  if (!M.allFinite() || !delta.allFinite()) {
    out.status = GeometryStatus::kInvalidInput;
    return out;
  }
  const Vec3 rhs(-b.R.col(0).dot(delta), -b.R.col(1).dot(delta), b.R.col(2).dot(delta));
  // Rank-1 test (Eq. (56)): every pair of rows parallel. max |r_i x r_j| over
  // max |r_i|^2 is, up to a factor of order 1, sigma_2 / sigma_1.
  const double r2 = std::max({M.row(0).squaredNorm(), M.row(1).squaredNorm(), M.row(2).squaredNorm()});
  const Vec3 r0 = M.row(0).transpose(), r1 = M.row(1).transpose(), rr2 = M.row(2).transpose();
  const double cross = std::max({r0.cross(r1).norm(), r0.cross(rr2).norm(), r1.cross(rr2).norm()});
  out.conditioning = detail::row_conditioning(M);
  if (cross <= coplanar_tolerance * r2) {
    // Sec. VI-B, second case. e_i in the degenerate plane: Eq. (25) between
    // R_a and R_b (the common direction of the rows, Eq. (56)); R_i by Eq. (31).
    out.status = GeometryStatus::kCoplanar;
    const ChordFromOrientations ch = chord_from_orientations(a.R, b.R, 1.0);
    const Mat3 R_i = reflection(ch.e) * a.R * z_flip();
    RotationAxis ax = rotation_axis(R_i, b.R);
    if (ax.status != GeometryStatus::kOk) ax = rotation_axis(a.R, b.R);
    if (ax.status == GeometryStatus::kOk) {
      out.plane_normal = ax.s;
    } else {
      // R_a = R_i = R_b (the paper's construction gives no axis): the plane
      // holds z_a and Delta; for Delta parallel to z_a (the straight target)
      // every plane through the line qualifies and x_a's is reported.
      const Vec3 n = a.R.col(2).cross(delta);
      out.plane_normal = n.norm() > 1e-12 * delta.norm() && n.norm() > 0.0 ? Vec3(n.normalized()) : Vec3(a.R.col(0));
    }
    // The paper's plane holds d_b only when Eq. (48) is consistent. Otherwise
    // (seen for R_b one-segment related to R_a with d_b off that plane) the
    // bisecting planes are parallel, no tip sphere or plane exists, and the
    // solutions need two parallel chords: reported as kSingular.
    if (std::abs(delta.dot(out.plane_normal)) > 1e-9 * std::max(1.0, delta.norm())) out.status = GeometryStatus::kSingular;
    return out;
  }
  Vec3 o_rel;
  if (!detail::solve3(M, rhs, &o_rel, 0.0)) {
    out.status = GeometryStatus::kSingular;
    return out;
  }
  out.center = a.p + o_rel;
  out.radius = o_rel.norm();
  if (delta.norm() <= detail::kCoincidentTolerance_m) out.status = GeometryStatus::kCoincidentEnds;  // Eq. (54)
  return out;
}

ThreeSegmentSolution three_segment_from_tips(const Frame& a, const Frame& b, const Vec3& p_tip1, const Vec3& p_tip2) {
  ThreeSegmentSolution out;
  const Vec3 tips[3] = {p_tip1, p_tip2, b.p};
  out.status = params_from_tips(a, tips, 3, out.segments.data());
  if (out.status != GeometryStatus::kOk) return out;
  forward_kinematics(out.segments.data(), 3, out.frames.data(), a);
  detail::frame_residuals(out.frames[3], b, &out.position_residual, &out.orientation_residual);
  return out;
}

ThreeSegmentSolution three_segment_from_sphere_point(const Frame& a, const Frame& b, const Vec3& p_tip1, double tau) {
  ThreeSegmentSolution out;
  const NeighbouringOrientation n1 = neighbouring_orientation(a.R, a.p, p_tip1);  // Eq. (31)
  if (n1.status != GeometryStatus::kOk) {
    out.status = n1.status;
    return out;
  }
  GeometryStatus st;
  const Vec3 p_tip2 = two_segment_middle_tip(Frame{n1.R, p_tip1}, b, tau, &st);
  if (st == GeometryStatus::kCoincidentEnds || st == GeometryStatus::kCircle) {
    out.status = st;
    return out;
  }
  return three_segment_from_tips(a, b, p_tip1, p_tip2);
}

// Eqs. (43), (44), (46): frame 1 from (theta_1, phi_1) with the chord length
// that makes frames 1 and b two-segment reachable (Eq. (45)).
GeometryStatus three_segment_first_frame(const Frame& a, const Frame& b, double theta1_rad, double phi1_rad,
                                         Frame* frame1) {
  const SegmentParams unit{theta1_rad, phi1_rad, 1.0};
  frame1->R = a.R * segment_transform(unit).R;            // Eq. (43)
  const Vec3 e1 = a.R * unit_chord_local(unit);          // R_{i-1} e_i^{i-1}
  const RotationAxis ax = rotation_axis(frame1->R, b.R);  // s_{i+1}
  if (!(ax.angle > 0.0)) return GeometryStatus::kEqualOrientations;  // c_1 is free (Sec. VI-A, case 2)
  // Eq. (46) with s_{i+1} scaled by the rotation angle (omega = angle s): the
  // same ratio, but its rounding error stays proportional to the angle, so the
  // resulting orientation error does not grow as R_1 approaches R_b.
  const double den = e1.dot(ax.omega);
  if (!(std::abs(den) > 1e-12 * ax.angle)) return GeometryStatus::kSingular;
  const double c1 = (b.p - a.p).dot(ax.omega) / den;  // Eq. (46)
  frame1->p = a.p + c1 * e1;                          // Eq. (44)
  return GeometryStatus::kOk;
}

ThreeSegmentSolution three_segment_from_theta_phi_eta(const Frame& a, const Frame& b, double theta1_rad,
                                                      double phi1_rad, double eta_rad) {
  ThreeSegmentSolution out;
  Frame f1;
  out.status = three_segment_first_frame(a, b, theta1_rad, phi1_rad, &f1);
  if (out.status != GeometryStatus::kOk) return out;
  const TwoSegmentSolution two = two_segment_from_eta(f1, b, eta_rad);  // Eqs. (36)-(38)
  if (two.status != GeometryStatus::kOk) {
    out.status = two.status;
    return out;
  }
  return three_segment_from_tips(a, b, f1.p, two.frames[1].p);
}

ThreeSegmentSolution three_segment_from_theta_phi_tau(const Frame& a, const Frame& b, double theta1_rad,
                                                      double phi1_rad, double tau) {
  ThreeSegmentSolution out;
  Frame f1;
  out.status = three_segment_first_frame(a, b, theta1_rad, phi1_rad, &f1);
  if (out.status != GeometryStatus::kOk) return out;
  return three_segment_from_sphere_point(a, b, f1.p, tau);
}

ThreeSegmentSolution three_segment_from_intermediate_orientation(const Frame& a, const Frame& b, const Mat3& R_1,
                                                                 double tau) {
  ThreeSegmentSolution out;
  const ChordFromOrientations ch = chord_from_orientations(a.R, R_1, 1e-9);  // Eq. (25)
  if (ch.status != GeometryStatus::kOk) {
    out.status = GeometryStatus::kInvalidInput;
    return out;
  }
  const TipSphere sphere = tip_sphere(a, b);
  if (sphere.status != GeometryStatus::kOk) {
    out.status = sphere.status;
    return out;
  }
  // The line d_a + c e_1 meets the sphere |x - o| = r at c = 0 (d_a itself) and
  // at c = 2 (o - d_a) . e_1.
  const double c = 2.0 * (sphere.center - a.p).dot(ch.e);
  return three_segment_from_sphere_point(a, b, a.p + c * ch.e, tau);
}

}  // namespace pcc
