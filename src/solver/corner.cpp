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
#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>

#include "global.hpp"

namespace pcc::detail {

namespace {

// What the walk holds on a limit: per segment, theta on theta_max (then its
// direction is the unknown) and the length on a bound (then it is none).
struct Pins {
  bool theta[kNumSegments] = {false, false, false};
  bool length[kNumSegments] = {false, false, false};
  int unknowns() const {
    int n = 0;
    for (int i = 0; i < kNumSegments; ++i) n += (theta[i] ? 1 : 2) + (length[i] ? 0 : 1);
    return n;
  }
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
      (*trust)(n++) = tuning::kMaxStepBending_rad / p.seg[i].theta_max;
    } else {
      (*trust)(n) = tuning::kMaxStepBending_rad;
      (*T)(c, n++) = 1.0;
      (*trust)(n) = tuning::kMaxStepBending_rad;
      (*T)(c + 1, n++) = 1.0;
    }
    if (!pins.length[i]) {
      (*trust)(n) = 1.0 / p.step_scale(c + 2);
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

double scaled_error(const Problem& p, const Evaluation& ev) {
  return ev.r.head<3>().norm() * p.row_scale + ev.r.tail<3>().norm();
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
  double err = scaled_error(p, ev);
  double mu = tuning::kPinnedDamping;
  Eigen::Matrix<double, 9, 9> T;
  Eigen::Matrix<double, 9, 1> trust;
  for (; a.iterations < max_iterations && !past_deadline(deadline_ns); ++a.iterations) {
    if (exact_within(ev.position_error, ev.orientation_error, p.tol_position, p.tol_orientation)) break;
    const int n = tangent_map(p, x, pins, &T, &trust);
    if (n == 0) break;
    Eigen::Matrix<double, 6, 9> A = ev.A * T;  // unused columns are zero
    Vec6 r = ev.r;
    A.topRows<3>() *= p.row_scale;
    r.head<3>() *= p.row_scale;
    Eigen::Matrix<double, 9, 9> N = A.transpose() * A;
    const Eigen::Matrix<double, 9, 1> g = A.transpose() * r;
    bool accepted = false;
    while (!accepted && mu <= tuning::kPinnedDampingMax) {
      // Marquardt's scaling (mu times the diagonal), and identity on the
      // unused columns so the fixed-size system stays regular.
      Eigen::Matrix<double, 9, 9> M = N;
      for (int k = 0; k < 9; ++k) M(k, k) = k < n ? N(k, k) * (1.0 + mu) + tuning::kRegularisation : 1.0;
      Eigen::Matrix<double, 9, 1> d = -M.ldlt().solve(g);
      const double size = d.cwiseQuotient(trust).head(n).cwiseAbs().maxCoeff();  // the SQP's trust region
      if (size > 1.0) d /= size;
      Vec9 y = moved(x, pins, d);
      Pins pins_y = pins;
      project_and_pin(p, &y, &pins_y);
      Evaluation ev_y;
      evaluate(y, goal, &ev_y, true);
      const double err_y = scaled_error(p, ev_y);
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

}  // namespace pcc::detail
