#include <pcc/one_segment.hpp>

#include <algorithm>
#include <cmath>

namespace pcc {

BisectingResiduals bisecting_plane_residuals(const Frame& a, const Frame& b, const Vec3& p) {
  const Vec3 ra = p - a.p, rb = p - b.p;
  BisectingResiduals r;
  r.x = a.R.col(0).dot(ra) - b.R.col(0).dot(rb);  // Eq. (15)
  r.y = a.R.col(1).dot(ra) - b.R.col(1).dot(rb);  // Eq. (18)
  r.z = a.R.col(2).dot(ra) + b.R.col(2).dot(rb);  // Eq. (19)
  return r;
}

Vec3 bisecting_plane_point(const Vec3& p_a, const Vec3& p_b, const Vec3& t) {
  const Vec3 chord = p_b - p_a;
  const double c2 = chord.squaredNorm();
  const Vec3 t_perp = c2 > 0.0 ? Vec3(t - (t.dot(chord) / c2) * chord) : t;  // Eq. (14)
  return 0.5 * (p_a + p_b) + t_perp;                                          // Eq. (13)
}

OneSegmentReachability one_segment_reachability(const Frame& a, const Frame& b, double tolerance) {
  OneSegmentReachability out;
  const Vec3 chord = b.p - a.p;
  const double c = chord.norm();
  if (!(c > 0.0)) {
    out.status = std::isfinite(c) ? GeometryStatus::kCoincidentEnds : GeometryStatus::kInvalidInput;
    return out;
  }
  const Vec3 e = chord / c;
  const Vec3 dx = b.R.col(0) - a.R.col(0), dy = b.R.col(1) - a.R.col(1), sz = b.R.col(2) + a.R.col(2);
  double r = 0.0;
  r = std::max(r, dx.cross(e).norm());  // Eq. (22)
  r = std::max(r, dy.cross(e).norm());  // Eq. (23)
  r = std::max(r, sz.cross(e).norm());  // Eq. (24)
  // Eq. (20): the chord makes opposite angles with x and y, equal angles with z.
  r = std::max(r, std::abs((a.R.col(0) + b.R.col(0)).dot(e)));
  r = std::max(r, std::abs((a.R.col(1) + b.R.col(1)).dot(e)));
  r = std::max(r, std::abs((a.R.col(2) - b.R.col(2)).dot(e)));
  out.residual = r;
  out.reachable = std::isfinite(r) && r <= tolerance;
  return out;
}

NeighbouringOrientation neighbouring_orientation(const Mat3& R_prev, const Vec3& p_prev, const Vec3& p_next) {
  NeighbouringOrientation out;
  const Vec3 chord = p_next - p_prev;
  const double c = chord.norm();
  if (!(c > 0.0)) {
    out.status = std::isfinite(c) ? GeometryStatus::kCoincidentEnds : GeometryStatus::kInvalidInput;
    out.R = R_prev;
    return out;
  }
  out.e = chord / c;                                 // Eq. (12)
  out.R = reflection(out.e) * R_prev * z_flip();     // Eq. (31)
  return out;
}

ChordFromOrientations chord_from_orientations(const Mat3& R_a, const Mat3& R_b, double tolerance) {
  ChordFromOrientations out;
  // Eq. (25): all three are parallel to e; the longest is the best conditioned.
  const Vec3 cand[3] = {R_b.col(0) - R_a.col(0), R_b.col(1) - R_a.col(1), R_b.col(2) + R_a.col(2)};
  int best = 0;
  for (int k = 1; k < 3; ++k)
    if (cand[k].squaredNorm() > cand[best].squaredNorm()) best = k;
  const double n = cand[best].norm();
  if (!(n > 0.0) || !R_a.allFinite() || !R_b.allFinite()) {
    out.status = GeometryStatus::kInvalidInput;
    return out;
  }
  out.e = cand[best] / n;
  if (out.e.dot(R_a.col(2)) < 0.0) out.e = -out.e;  // sign is free (H(e) = H(-e)); prefer theta <= pi
  out.residual = (reflection(out.e) * R_a * z_flip() - R_b).cwiseAbs().maxCoeff();
  if (!(out.residual <= tolerance)) out.status = GeometryStatus::kInvalidInput;
  return out;
}

}  // namespace pcc
