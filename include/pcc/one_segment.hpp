// One-segment results (paper Sec. III): bisecting plane, reachability, and the
// neighbouring orientation.
#pragma once

#include <pcc/types.hpp>

namespace pcc {

/// Residuals [m] of the three bisecting-plane properties for a point p:
/// Eq. (15) x_{i-1}.(p - d_{i-1}) - x_i.(p - d_i), Eq. (18) the same in y, and
/// Eq. (19) z_{i-1}.(p - d_{i-1}) + z_i.(p - d_i). All vanish for every p on the
/// bisecting plane (Eqs. (13)-(14)) of a real segment.
struct BisectingResiduals {
  double x = 0.0, y = 0.0, z = 0.0;
};
BisectingResiduals bisecting_plane_residuals(const Frame& a, const Frame& b, const Vec3& p);

/// A point of the bisecting plane, Eqs. (13)-(14): the midpoint plus the part of
/// t perpendicular to the chord.
Vec3 bisecting_plane_point(const Vec3& p_a, const Vec3& p_b, const Vec3& t);

/// One-segment reachability criterion, Eqs. (22)-(24), together with the chord
/// conditions of Eq. (20) from which Eq. (31) follows: frames a and b are the
/// ends of one PCC segment iff
///   x_b - x_a, y_b - y_a and z_b + z_a are parallel to the chord e, and
///   (x_a + x_b).e = (y_a + y_b).e = (z_a - z_b).e = 0.
/// residual is the largest violation (dimensionless, unit vectors).
struct OneSegmentReachability {
  GeometryStatus status = GeometryStatus::kOk;  // kCoincidentEnds if d_a = d_b
  bool reachable = false;
  double residual = 0.0;
};
OneSegmentReachability one_segment_reachability(const Frame& a, const Frame& b, double tolerance = 1e-9);

/// Orientation of the next tip from the previous frame and both tip positions,
/// Eq. (31): R_i = (I - 2 e_i e_i^T) R_{i-1} diag(1, 1, -1).
struct NeighbouringOrientation {
  GeometryStatus status = GeometryStatus::kOk;  // kCoincidentEnds if the tips coincide
  Mat3 R = Mat3::Identity();
  Vec3 e = Vec3::UnitZ();  // unit chord in B, Eq. (12)
};
NeighbouringOrientation neighbouring_orientation(const Mat3& R_prev, const Vec3& p_prev, const Vec3& p_next);

/// The chord direction (up to sign) that relates two orientations through one
/// segment, Eq. (25): the best conditioned of x_b - x_a, y_b - y_a, z_b + z_a.
/// status kInvalidInput if R_b is not one-segment-reachable from R_a within
/// tolerance (dimensionless).
struct ChordFromOrientations {
  GeometryStatus status = GeometryStatus::kOk;
  Vec3 e = Vec3::UnitZ();
  double residual = 0.0;
};
ChordFromOrientations chord_from_orientations(const Mat3& R_a, const Mat3& R_b, double tolerance = 1e-9);

}  // namespace pcc
