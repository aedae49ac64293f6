// Value types shared by the whole library. SI units throughout: metres, radians.
// Frame naming follows Drake: R_BT is the orientation of frame T in frame B,
// p_BT the position of T's origin in B. B is the robot base frame.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>

namespace pcc {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Configuration parameters of one constant-curvature segment (paper Sec. II).
/// theta: bending angle [rad] in [0, 2*pi); phi: azimuth of the bending plane
/// [rad] in (-pi, pi]; length: arc length [m] > 0.
struct SegmentParams {
  double theta = 0.0;
  double phi = 0.0;
  double length = 0.0;
};

/// Smooth coordinates of one segment: the bending vector
/// b = theta * (cos phi, sin phi) [rad] and the arc length [m]. Unlike phi, b is
/// smooth through the straight pose (theta = 0), so solvers work in these.
struct BendingCoords {
  Vec2 b = Vec2::Zero();
  double length = 0.0;
};

/// Pose of a tip frame T in the base frame B.
struct Frame {
  Mat3 R = Mat3::Identity();  // R_BT
  Vec3 p = Vec3::Zero();      // p_BT [m]
};

/// Outcome of a geometric computation that can meet degenerate input. The
/// degenerate cases are those of the paper's Sec. VI.
enum class GeometryStatus : std::uint8_t {
  kOk = 0,
  kCoincidentEnds,          // d_{i-1} = d_{i+1} (two seg.) or d_{i-1} = d_{i+2} (three seg.)
  kEqualOrientations,       // R_{i-1} = R_{i+1}: rotation axis s arbitrary (Sec. VI-A, case 2)
  kCircle,                  // coincident ends and equal orientations (Sec. VI-A, case 3)
  kCoplanar,                // Eq. (48) has rank 1: all tips in one plane (Sec. VI-B, case 2)
  kSingular,                // a linear system of the construction is singular for this choice
  kNotReachable,            // the end frames fail the reachability criterion
  kInvalidInput,            // non-finite input or a point off the required locus
};

const char* to_string(GeometryStatus status);

/// Angle wrapped into (-pi, pi].
double wrap_to_pi(double angle_rad);

/// sin(x)/x, exact (series) near 0.
double sinc(double x);

/// Conversions between (theta, phi) and the bending vector, exact at theta = 0
/// (phi is reported as 0 there, by convention).
BendingCoords to_bending(const SegmentParams& q);
SegmentParams from_bending(const BendingCoords& c);

/// Householder reflection I - 2 e e^T for a unit vector e (used by Eq. (31)).
inline Mat3 reflection(const Vec3& e_unit) { return Mat3::Identity() - 2.0 * e_unit * e_unit.transpose(); }

/// diag(1, 1, -1), the z-flip of Eq. (31).
inline Mat3 z_flip() { return Vec3(1.0, 1.0, -1.0).asDiagonal(); }

/// reflection(e) * z_flip() written out (Eq. (31) with R_{i-1} = I): the
/// rotation of one segment from its unit chord e, without the 3 x 3 product
/// (the FK evaluates it for every segment of every solve).
inline Mat3 reflection_z_flip(const Vec3& e_unit) {
  const double x = e_unit.x(), y = e_unit.y(), z = e_unit.z();
  Mat3 R;
  R << 1.0 - 2.0 * x * x, -2.0 * x * y, 2.0 * x * z,  //
      -2.0 * x * y, 1.0 - 2.0 * y * y, 2.0 * y * z,   //
      -2.0 * x * z, -2.0 * y * z, 2.0 * z * z - 1.0;
  return R;
}

/// Rotation by angle |w| about w/|w| (Rodrigues, exact series near 0).
Mat3 rotation_from_vector(const Vec3& w_rad);

/// Rotation vector of R (angle in [0, pi] times unit axis); robust at 0 and pi.
Vec3 rotation_vector(const Mat3& R);
/// The same for the rotation of unit quaternion q.
Vec3 rotation_vector(const Eigen::Quaterniond& q);

/// Angle [rad] of the rotation R_a^T R_b: the orientation distance of two frames.
double orientation_distance(const Mat3& R_a, const Mat3& R_b);

/// The unit quaternion of R in the canonical hemisphere w >= 0 (q and -q are
/// one rotation): what pcc-ik fk and pcc_ik.fk report, bit for bit alike.
Eigen::Quaterniond canonical_quaternion(const Mat3& R);

}  // namespace pcc
