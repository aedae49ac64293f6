// The pinned walk (see pinned_walk in global.hpp): the last resort of the
// global stage, for targets whose solutions within the limits are only at a
// corner of them.
//
// At such a corner more limits are active than the SQP's active set can hold
// as rows (6 pose rows + 3 theta_max rows + a length bound > 9 unknowns): the
// point is a solution, but not one the SQP's linearisation describes, and a
// walk in from outside stalls beside it. Here the limits are not rows: a
// segment on theta_max is parametrised by its direction alone,
// b = theta_max (cos phi, sin phi), and a length on its bound is not a
// variable, so the pose equations are 6 equations in the 9 - (pinned)
// remaining unknowns, solved in the least-squares sense by Levenberg-Marquardt.
// At an isolated corner the system is overdetermined but consistent, and
// Gauss-Newton converges to it quadratically.
#include <Eigen/QR>

#include <algorithm>
#include <cmath>

#include <pcc/segment.hpp>

#include "global.hpp"
#include "ldlt.hpp"

namespace pcc::detail {

namespace {

// What the walk holds on a limit: per segment, theta on theta_max (then its
// direction is the unknown) and the length on a bound (then it is none).
struct Pins {
  bool theta[kNumSegments] = {false, false, false};
  bool length[kNumSegments] = {false, false, false};
};

// Projects x onto the segment limits and pins every limit it is then on.
void project_and_pin(const Problem& p, Vec9* x, Pins* pins) {
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = p.seg[i];
    auto b = x->segment<2>(3 * i);
    const double th = b.norm();
    if (th >= l.theta_max * (1.0 - tuning::kOnThetaMax) && th > 0.0) {
      b *= l.theta_max / th;
      pins->theta[i] = true;
    }
  }
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = p.seg[i];
    double& L = (*x)(3 * i + 2);
    if (L >= l.length_max || L <= l.length_min) pins->length[i] = true;
    L = std::clamp(L, l.length_min, l.length_max);
  }
}

// The columns of the reduced Jacobian, d x / d (reduced unknowns), 9 x n,
// and each unknown's trust-region size (the SQP's, in its units: a turn of
// b by a moves it by |b| a).
int tangent_map(const Problem& p, const Vec9& x, const Pins& pins, Eigen::Matrix<double, 9, 9>* T,
                Eigen::Matrix<double, 9, 1>* trust) {
  T->setZero();
  trust->setOnes();
  int n = 0;
  for (int i = 0; i < kNumSegments; ++i) {
    const int c = 3 * i;
    if (pins.theta[i]) {
      // d b / d phi: b turned by a quarter turn.
      (*T)(c, n) = -x(c + 1);
      (*T)(c + 1, n) = x(c);
      (*trust)(n++) = tuning::kRootStepBending_rad / p.seg[i].theta_max;
    } else {
      (*trust)(n) = tuning::kRootStepBending_rad;
      (*T)(c, n++) = 1.0;
      (*trust)(n) = tuning::kRootStepBending_rad;
      (*T)(c + 1, n++) = 1.0;
    }
    if (!pins.length[i]) {
      (*trust)(n) = tuning::kRootStepLengthRel * p.seg[i].length_nominal;
      (*T)(c + 2, n++) = 1.0;
    }
  }
  return n;
}

// x moved by the reduced step d: a pinned segment's b turned by its angle
// (it stays on theta_max exactly), the others added.
Vec9 moved(const Vec9& x, const Pins& pins, const Eigen::Matrix<double, 9, 1>& d) {
  Vec9 y = x;
  int n = 0;
  for (int i = 0; i < kNumSegments; ++i) {
    const int c = 3 * i;
    if (pins.theta[i]) {
      const double a = d(n++), ca = std::cos(a), sa = std::sin(a);
      y(c) = ca * x(c) - sa * x(c + 1);
      y(c + 1) = sa * x(c) + ca * x(c + 1);
    } else {
      y(c) += d(n++);
      y(c + 1) += d(n++);
    }
    if (!pins.length[i]) y(c + 2) += d(n++);
  }
  return y;
}

// The damped step -(N + mu diag(N))^-1 g of the first n unknowns:
// Marquardt's scaling, and identity on the unused ones so the fixed-size
// system stays regular (and positive definite: N is A^T A). False when the
// factorisation finds it is not (rounding).
bool marquardt_step(const double (&N)[9][9], const Eigen::Matrix<double, 9, 1>& g, int n, double mu,
                    Eigen::Matrix<double, 9, 1>* d) {
  double M[9][9], L[9][9], inv_d[9], z[9];
  std::copy(&N[0][0], &N[0][0] + 81, &M[0][0]);
  for (int k = 0; k < 9; ++k) M[k][k] = k < n ? N[k][k] * (1.0 + mu) + tuning::kRegularisation : 1.0;
  if (!ldlt<9>(M, 0.0, L, inv_d)) return false;
  for (int k = 0; k < 9; ++k) z[k] = -g(k);
  ldlt_solve<9>(L, inv_d, z);
  *d = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(z);
  return true;
}

}  // namespace

Attempt pinned_walk(const Problem& p, const Vec9& x_anchor, const Vec9& x0, const Frame& goal, int max_iterations,
                    std::int64_t deadline_ns) noexcept {
  Attempt a;
  Pins pins;
  for (int i = 0; i < kNumSegments; ++i) pins.length[i] = p.fixed_length[i];
  Vec9 x = x0;
  project_and_pin(p, &x, &pins);
  Evaluation ev;
  evaluate(x, goal, &ev, true);
  double err = scaled_residual(p, ev);
  double mu = tuning::kPinnedDamping;
  Eigen::Matrix<double, 9, 9> T;
  Eigen::Matrix<double, 9, 1> trust;
  for (; a.iterations < max_iterations && !past_deadline(deadline_ns); ++a.iterations) {
    if (exact_within(ev.position_error, ev.orientation_error, p.tol_position, p.tol_orientation)) break;
    const int n = tangent_map(p, x, pins, &T, &trust);
    if (n == 0) break;
    // Coefficient-wise products: at 6 x 9 x 9 Eigen would take its general
    // blocked product, several times slower at this size.
    Eigen::Matrix<double, 6, 9> A = ev.A.lazyProduct(T);  // unused columns are zero
    Vec6 r = ev.r;
    A.topRows<3>() *= p.row_scale;
    r.head<3>() *= p.row_scale;
    double N[9][9] = {};  // A^T A, lower triangle (the factorisation reads no more)
    for (int j = 0; j < 9; ++j)
      for (int i = j; i < 9; ++i) N[i][j] = A.col(i).dot(A.col(j));
    const Eigen::Matrix<double, 9, 1> g = A.transpose() * r;
    bool accepted = false;
    while (!accepted && mu <= tuning::kPinnedDampingMax) {
      Eigen::Matrix<double, 9, 1> d;
      if (!marquardt_step(N, g, n, mu, &d)) {
        mu *= 10.0;
        continue;
      }
      const double size = d.cwiseQuotient(trust).head(n).cwiseAbs().maxCoeff();  // the SQP's trust region
      if (size > 1.0) d /= size;
      Vec9 y = moved(x, pins, d);
      Pins pins_y = pins;
      project_and_pin(p, &y, &pins_y);
      Evaluation ev_y;
      evaluate(y, goal, &ev_y, true);
      const double err_y = scaled_residual(p, ev_y);
      if (err_y < err) {
        x = y, ev = ev_y, err = err_y, pins = pins_y;
        mu = std::max(mu * 0.1, tuning::kPinnedDampingMin);
        accepted = true;
      } else {
        mu *= 10.0;
      }
    }
    if (!accepted) break;  // stalled: no least-squares descent within these pins
  }
  a.x = x;
  a.ev = ev;
  a.cost = cost_x(p, x, x_anchor);
  a.feasible = exact_within(ev.position_error, ev.orientation_error) && violation(p, x) <= tuning::kWithinLimits;
  violation(p, x, &a.blocking);
  return a;
}

// ---- every segment on theta_max ---------------------------------------------
// With theta fixed, a segment's rotation depends on its phi alone and its
// translation is L times a unit one (Eqs. (7), (10)-(11)), so the tip pose
// splits: the orientation R_1 R_2 R_3 = R* is three equations in the three
// phis, and then the position d_1 + R_1 d_2 + R_1 R_2 d_3 = p* is linear in
// the lengths. The orientation reduces to two equations in (phi_1, phi_3):
// M = R_1^T R* R_3^T must be a rotation of segment 2, which holds when M's
// z column leaves the z axis at theta_2 and its z row points the opposite
// way in the plane (Eqs. (2)-(5): column (s c, s s, cos theta_2), row
// (-s c, -s s, cos theta_2), s = sin theta_2, c, s = cos, sin phi_2).
// Near three half-turns this is the well-posed form: the 6 x 6 system's two
// weak orientation rows, ~(pi - theta_max) small, are here whole equations,
// and Newton's step does not care how an equation is scaled.
namespace {

// A segment of unit length bent (theta, phi): its rotation, and its tip, which scales with the length.
Frame unit_segment(double theta, double phi) { return segment_transform(SegmentParams{theta, phi, 1.0}); }
Mat3 rotation_of(double theta, double phi) { return unit_segment(theta, phi).R; }

double wrap_angle(double a) { return std::remainder(a, 2.0 * M_PI); }

// The corner grids' spacing in each direction [rad].
constexpr double kGridStep = 2.0 * M_PI / tuning::kCornerGrid;

// The two orientation equations at (phi_1, phi_3) [rad], and phi_2.
Vec2 orientation_equations(const Problem& p, const Mat3& R_goal, double phi1, double phi3, double* phi2) {
  const Mat3 M = rotation_of(p.seg[0].theta_max, phi1).transpose() * R_goal *
                 rotation_of(p.seg[2].theta_max, phi3).transpose();
  const double off = std::hypot(M(0, 2), M(1, 2));
  const double column = std::atan2(M(1, 2), M(0, 2)), row = std::atan2(-M(2, 1), -M(2, 0));
  if (phi2) *phi2 = column;
  return Vec2(std::atan2(off, M(2, 2)) - p.seg[1].theta_max, wrap_angle(column - row));
}

// The lengths that put the tip at goal.p for the chord columns C (the
// position is linear in them), those `pinned` held at pinned_length and the
// rest solved for (least squares).
Vec3 lengths_for(const Mat3& C, const Vec3& goal_p, const bool (&pinned)[kNumSegments], const Vec3& pinned_length) {
  Vec3 rhs = goal_p, L = pinned_length;
  Mat3 free_columns = Mat3::Zero();
  int n_free = 0;
  for (int i = 0; i < kNumSegments; ++i) {
    if (pinned[i])
      rhs -= L(i) * C.col(i);
    else
      free_columns.col(n_free++) = C.col(i);
  }
  if (n_free > 0) {
    // n_free rows (at most 3): a Vec3 would have to be resized to it
    const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1> sol = free_columns.leftCols(n_free).colPivHouseholderQr().solve(rhs);
    for (int i = 0, k = 0; i < kNumSegments; ++i)
      if (!pinned[i]) L(i) = sol(k++);
  }
  return L;
}

// The configuration of the bends (theta_i, phi_i) whose lengths put the tip
// at goal.p (the caller checks that the result is exact). A length a
// rounding error beyond a bound is put on it: near three half-turns the
// 3 x 3 system is ill-conditioned and the rounding of the bends reaches the
// lengths as 1e-10 m (a length moved by d moves the tip by at most d). With
// `pin`, one up to kCornerLengthSnap_m beyond (1e-8 m seen at the
// all-on-theta_max corner) is put on it and the others solved again, which
// moves them along the system's weak direction, where the tip hardly moves.
Vec9 with_lengths(const Problem& p, const double theta[3], const double phi[3], const Frame& goal, bool pin = false) {
  const Frame S1 = unit_segment(theta[0], phi[0]), S2 = unit_segment(theta[1], phi[1]),
              S3 = unit_segment(theta[2], phi[2]);
  Mat3 C;
  C.col(0) = S1.p;
  C.col(1) = S1.R * S2.p;
  C.col(2) = (S1.R * S2.R) * S3.p;
  bool pinned[kNumSegments];
  Vec3 pinned_length = Vec3::Zero();
  for (int i = 0; i < kNumSegments; ++i) {
    pinned[i] = p.fixed_length[i];
    pinned_length(i) = p.seg[i].length_min;
  }
  Vec3 L = lengths_for(C, goal.p, pinned, pinned_length);
  const double slack = pin ? tuning::kCornerLengthSnap_m : tuning::kAcceptPosition_m;
  for (int pass = 0; pass < kNumSegments; ++pass) {
    bool pinned_more = false;
    for (int i = 0; i < kNumSegments; ++i) {
      const double lo = p.seg[i].length_min, hi = p.seg[i].length_max;
      const double bound = L(i) > hi ? hi : L(i) < lo ? lo : L(i);
      if (pinned[i] || bound == L(i) || !(std::abs(L(i) - bound) <= slack)) continue;
      L(i) = bound;
      pinned[i] = pinned_more = true;
      pinned_length(i) = bound;
    }
    if (!pin || !pinned_more) break;
    L = lengths_for(C, goal.p, pinned, pinned_length);
  }
  Vec9 x;
  for (int i = 0; i < kNumSegments; ++i)
    x.segment<3>(3 * i) << theta[i] * std::cos(phi[i]), theta[i] * std::sin(phi[i]), L(i);
  return x;
}

// A cell of the (phi_1, phi_3) grid whose corners' values f holds a root:
// both equations change sign across it, the second without a wrap.
bool cell_holds_root(const Vec2 (&f)[4]) {
  bool changes[2], wraps = false;
  for (int e = 0; e < 2; ++e) {
    double lo = f[0](e), hi = f[0](e);
    for (const Vec2& v : f) lo = std::min(lo, v(e)), hi = std::max(hi, v(e));
    changes[e] = lo <= 0.0 && hi >= 0.0;
    if (e == 1) wraps = hi - lo > M_PI;
  }
  return changes[0] && changes[1] && !wraps;
}

// Newton on the two orientation equations from z (a cell's centre; central
// differences: the equations are smooth and cheap), each step kept within
// the cell size h. True when z ends on a root (phi_2 set).
bool newton_on_orientation(const Problem& p, const Mat3& R_goal, double h, Vec2* z, double* phi2) {
  Vec2 F = orientation_equations(p, R_goal, (*z)(0), (*z)(1), phi2);
  for (int it = 0; it < tuning::kCornerNewton && F.cwiseAbs().maxCoeff() > tuning::kCornerRootTolerance; ++it) {
    Eigen::Matrix2d D;
    for (int k = 0; k < 2; ++k) {
      Vec2 dz = Vec2::Zero();
      dz(k) = tuning::kCornerDifference;
      const Vec2 fp = orientation_equations(p, R_goal, (*z)(0) + dz(0), (*z)(1) + dz(1), nullptr);
      const Vec2 fm = orientation_equations(p, R_goal, (*z)(0) - dz(0), (*z)(1) - dz(1), nullptr);
      D.col(k) = (fp - fm) / (2.0 * tuning::kCornerDifference);
      D(1, k) = wrap_angle(fp(1) - fm(1)) / (2.0 * tuning::kCornerDifference);
    }
    if (!(std::abs(D.determinant()) > 0.0)) break;
    const Vec2 step = -D.inverse() * F;
    *z += step.cwiseMax(Vec2::Constant(-h)).cwiseMin(Vec2::Constant(h));
    F = orientation_equations(p, R_goal, (*z)(0), (*z)(1), phi2);
  }
  return F.cwiseAbs().maxCoeff() <= tuning::kCornerRootTolerance;
}

// The corner configuration of the root (phi_1, phi_2, phi_3) offered to out
// when it is exact, within every limit and not found before (adjacent cells
// find one root each). True when it was new.
bool offer_corner(const Problem& p, const Vec9& x_anchor, const Frame& goal, const Vec2& z, double phi2,
                  Best<tuning::kCornerRoots>* out) {
  const double theta[3] = {p.seg[0].theta_max, p.seg[1].theta_max, p.seg[2].theta_max};
  const double phi[3] = {z(0), phi2, z(1)};
  const Vec9 x = with_lengths(p, theta, phi, goal, true);
  Evaluation ev;
  evaluate(x, goal, &ev, false);
  if (!exact_within(ev.position_error, ev.orientation_error) || violation(p, x) > tuning::kWithinLimits) return false;
  for (int k = 0; k < out->count; ++k)
    if ((out->x[k] - x).cwiseAbs().maxCoeff() <= tuning::kSameSolution) return false;
  out->offer(x, cost_x(p, x, x_anchor));
  return true;
}

}  // namespace

int corner_all_theta_max(const Problem& p, const Vec9& x_anchor, const Frame& goal, Best<tuning::kCornerRoots>* out,
                         std::int64_t deadline_ns) noexcept {
  for (int i = 0; i < kNumSegments; ++i)
    if (!(std::sin(p.seg[i].theta_max) > 0.0)) return 0;  // a straight or exactly half-turned limit: no phi_2
  constexpr int G = tuning::kCornerGrid;
  constexpr double h = kGridStep;
  int found = 0;
  // The grid's values, one row of cells at a time; Newton from the centre
  // of each cell that holds a root finds it.
  std::array<Vec2, G + 1> below{}, above{};
  for (int a = 0; a <= G; ++a) below[a] = orientation_equations(p, goal.R, -M_PI + a * h, -M_PI, nullptr);
  for (int b = 0; b < G && !past_deadline(deadline_ns); ++b) {
    for (int a = 0; a <= G; ++a) above[a] = orientation_equations(p, goal.R, -M_PI + a * h, -M_PI + (b + 1) * h, nullptr);
    for (int a = 0; a < G; ++a) {
      const Vec2 f[4] = {below[a], below[a + 1], above[a], above[a + 1]};
      if (!cell_holds_root(f)) continue;
      Vec2 z(-M_PI + (a + 0.5) * h, -M_PI + (b + 0.5) * h);
      double phi2 = 0.0;
      if (newton_on_orientation(p, goal.R, h, &z, &phi2) && offer_corner(p, x_anchor, goal, z, phi2, out)) ++found;
    }
    below = above;
  }
  return found;
}

// ---- two segments on theta_max ----------------------------------------------
// With segments a and b on theta_max and the third, f, free, the
// orientation is one equation in the directions (phi_a, phi_b): the product
// of the other rotations with R* that stands for segment f's rotation must be
// a segment rotation (its z column and z row antipodal in azimuth, as in
// orientation_equations); theta_f and phi_f are then read off it. The
// solutions of that equation are curves in (phi_a, phi_b), found where it
// changes sign along a grid's rows; on them the lengths follow from the
// position. Points of the curves nearest the limits seed the pinned walk.
namespace {

// How near a curve point is to a solution within the limits: its
// violation, plus, where the robot fixes a length (lengths_for() then fits
// the position in the least-squares sense), its position miss in the pose
// rows' scale (1 / reach). With every length fixed the violation is zero
// all along the curves and ranks nothing: two half-turns on theta_max
// closing a loop were refused (bench/robots/half_turns.yaml).
double curve_score(const Problem& p, const Frame& goal, const Vec9& x) {
  const double v = violation(p, x);
  if (!(p.fixed_length[0] || p.fixed_length[1] || p.fixed_length[2])) return v;
  Evaluation ev;
  evaluate(x, goal, &ev, false);
  return v + ev.position_error * p.row_scale;
}

// The two segments on theta_max when segment f is free (a < b).
struct OnThetaMax {
  int a, b;
};
OnThetaMax on_theta_max(int f) { return {f == 0 ? 1 : 0, f == 2 ? 1 : 2}; }

// Segment f's rotation for the directions (phi_a, phi_b) of the two on
// theta_max (on_theta_max(f)), from R_1 R_2 R_3 = R*.
Mat3 free_rotation(const Problem& p, const Mat3& R_goal, int f, double phi_a, double phi_b) {
  const auto [a, b] = on_theta_max(f);
  const Mat3 Ra = rotation_of(p.seg[a].theta_max, phi_a), Rb = rotation_of(p.seg[b].theta_max, phi_b);
  if (f == 0) return R_goal * Rb.transpose() * Ra.transpose();  // R_1 = R* R_3^T R_2^T
  if (f == 1) return Ra.transpose() * R_goal * Rb.transpose();  // R_2 = R_1^T R* R_3^T
  return Rb.transpose() * Ra.transpose() * R_goal;              // R_3 = R_2^T R_1^T R*
}

// The antipodal equation of M (zero when M is a segment rotation).
double antipodal(const Mat3& M) {
  return wrap_angle(std::atan2(M(1, 2), M(0, 2)) - std::atan2(-M(2, 1), -M(2, 0)));
}

// phi_a in [lo, hi] where the antipodal equation of segment f's rotation
// changes sign along a grid row (phi_b fixed), by bisection; lo_value is
// its value at lo.
double bisect_to_curve(const Problem& p, const Mat3& R_goal, int f, double lo, double hi, double phi_b,
                       double lo_value) {
  for (int it = 0; it < tuning::kCornerBisections; ++it) {
    const double mid = 0.5 * (lo + hi);
    const double v = antipodal(free_rotation(p, R_goal, f, mid, phi_b));
    if ((v <= 0.0) == (lo_value <= 0.0)) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

// The configuration of the curve point (phi_a, phi_b): segments a and b on
// theta_max, segment f's bend read off its rotation, the lengths from the
// position.
Vec9 on_two_theta_max(const Problem& p, const Frame& goal, int f, double phi_a, double phi_b) {
  const auto [a, b] = on_theta_max(f);
  const Mat3 M = free_rotation(p, goal.R, f, phi_a, phi_b);
  double theta[3], phi[3];
  theta[a] = p.seg[a].theta_max, theta[b] = p.seg[b].theta_max;
  phi[a] = phi_a, phi[b] = phi_b;
  theta[f] = std::atan2(std::hypot(M(0, 2), M(1, 2)), M(2, 2));
  phi[f] = std::atan2(M(1, 2), M(0, 2));
  return with_lengths(p, theta, phi, goal);
}

// One grid row (phi_b fixed) of segment f's curves: each crossing bisected,
// its configuration offered to nearest by its violation.
void scan_row(const Problem& p, const Frame& goal, int f, double phi_b, Best<tuning::kPinnedSeeds>* nearest) {
  constexpr double h = kGridStep;
  double prev = antipodal(free_rotation(p, goal.R, f, -M_PI, phi_b));
  for (int i = 1; i <= tuning::kCornerGrid; ++i) {
    const double phi_a = -M_PI + i * h;
    const double now = antipodal(free_rotation(p, goal.R, f, phi_a, phi_b));
    const bool crossing = (prev <= 0.0) != (now <= 0.0) && std::abs(now - prev) < M_PI;  // not a wrap
    const double lo_value = prev;
    prev = now;
    if (!crossing) continue;
    const Vec9 x = on_two_theta_max(p, goal, f, bisect_to_curve(p, goal.R, f, phi_a - h, phi_a, phi_b, lo_value), phi_b);
    if (x.allFinite()) nearest->offer(x, curve_score(p, goal, x));
  }
}

// The point of segment f's curve on the row phi_b near phi_a0: the crossing
// within h/2 of it, bisected. False when the curve is not in that bracket.
bool curve_point(const Problem& p, const Frame& goal, int f, double phi_a0, double phi_b, Vec9* x) {
  constexpr double h = kGridStep;
  const double lo = phi_a0 - 0.5 * h, hi = phi_a0 + 0.5 * h;
  const double v_lo = antipodal(free_rotation(p, goal.R, f, lo, phi_b));
  const double v_hi = antipodal(free_rotation(p, goal.R, f, hi, phi_b));
  if ((v_lo <= 0.0) == (v_hi <= 0.0) || std::abs(v_hi - v_lo) >= M_PI) return false;
  *x = on_two_theta_max(p, goal, f, bisect_to_curve(p, goal.R, f, lo, hi, phi_b, v_lo), phi_b);
  return x->allFinite();
}

// The free segment of a curve point: the one whose bend is farthest from its
// theta_max (the other two are on it to rounding).
int free_segment(const Problem& p, const Vec9& x) {
  int f = 0;
  double off = -1.0;
  for (int i = 0; i < kNumSegments; ++i) {
    const double d = std::abs(x.segment<2>(3 * i).norm() - p.seg[i].theta_max);
    if (d > off) off = d, f = i;
  }
  return f;
}

// The seed's curve searched between its grid rows (phi_b within half a row
// of the seed's) for its point of least curve_score(), by golden section:
// where every length is on a bound (or fixed) the only solution within the
// limits is one point of the curve, which no row passes through.
Vec9 least_violation_on_curve(const Problem& p, const Frame& goal, const Vec9& seed, std::int64_t deadline_ns) {
  constexpr double h = kGridStep, kGolden = 0.6180339887498949;
  const int f = free_segment(p, seed);
  const auto [a, b] = on_theta_max(f);
  const double phi_a0 = std::atan2(seed(3 * a + 1), seed(3 * a)), phi_b0 = std::atan2(seed(3 * b + 1), seed(3 * b));
  Vec9 best = seed;
  double v_best = curve_score(p, goal, seed);
  auto value = [&](double phi_b) -> double {
    Vec9 x;
    if (!curve_point(p, goal, f, phi_a0, phi_b, &x)) return INFINITY;
    const double v = curve_score(p, goal, x);
    if (v < v_best) best = x, v_best = v;
    return v;
  };
  double lo = phi_b0 - 0.5 * h, hi = phi_b0 + 0.5 * h;
  double m1 = hi - kGolden * (hi - lo), m2 = lo + kGolden * (hi - lo);
  double v1 = value(m1), v2 = value(m2);
  for (int it = 0; it < tuning::kCurveSearchSteps && v_best > 0.0 && !past_deadline(deadline_ns); ++it) {
    if (v1 <= v2) {
      hi = m2, m2 = m1, v2 = v1;
      m1 = hi - kGolden * (hi - lo);
      v1 = value(m1);
    } else {
      lo = m1, m1 = m2, v1 = v2;
      m2 = lo + kGolden * (hi - lo);
      v2 = value(m2);
    }
  }
  return best;
}

}  // namespace

void corner_two_on_theta_max(const Problem& p, const Frame& goal, Best<tuning::kPinnedSeeds>* nearest,
                             std::int64_t deadline_ns) noexcept {
  constexpr double h = kGridStep;
  for (int f = 0; f < kNumSegments; ++f) {
    const auto [a, b] = on_theta_max(f);
    if (!(std::sin(p.seg[a].theta_max) > 0.0) || !(std::sin(p.seg[b].theta_max) > 0.0)) continue;
    for (int j = 0; j < tuning::kCornerGrid; ++j) {
      if (past_deadline(deadline_ns)) return;
      scan_row(p, goal, f, -M_PI + (j + 0.5) * h, nearest);
    }
  }
  // Between the rows: the seeds near the limits moved along their curves to
  // their points of least violation, until one is within them.
  Best<tuning::kPinnedSeeds> refined;
  for (int k = 0; k < nearest->count; ++k) {
    const bool refine = nearest->score[k] > 0.0 && nearest->score[k] < tuning::kCurveSearchBelow &&
                        !(refined.count > 0 && refined.score[0] == 0.0);
    const Vec9 x = refine ? least_violation_on_curve(p, goal, nearest->x[k], deadline_ns) : nearest->x[k];
    refined.offer(x, curve_score(p, goal, x));
  }
  *nearest = refined;
}

}  // namespace pcc::detail
