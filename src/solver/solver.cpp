// Minimal-change IK: Gauss-Newton SQP on the nine smooth coordinates
// x = (b_1, L_1, b_2, L_2, b_3, L_3) (bending vector [rad], arc length [m]).
//
// Each iteration projects the previous configuration x' onto the linearised
// constraint FK(x) = target in the metric W of the cost J:
//   min_d (x + d - x')^T W (x + d - x')  s.t.  r(x) + A(x) d = 0,
// which gives d = -(x - x') - W^-1 A^T lambda with
//   (A W^-1 A^T) lambda = r - A (x - x').
// Its fixed points are exactly the KKT points of min J s.t. FK = target, and
// on small tracking steps it converges in a few iterations. The Jacobian A is
// analytic (per-segment derivatives in bending coordinates with series near
// theta = 0), which is exact and smooth through the straight pose, where
// (theta, phi) are singular. Limits are handled by an active set: a step that
// would cross a length bound is recomputed with that length held there, one
// that would cross theta_max with that segment sliding along the limit circle.
#include <pcc/jacobian.hpp>
#include <pcc/kinematics.hpp>
#include <pcc/solver.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace pcc {

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::kOk: return "ok";
    case SolveStatus::kUnreachable: return "unreachable";
    case SolveStatus::kInvalid: return "invalid";
    case SolveStatus::kBudgetExceeded: return "budget_exceeded";
  }
  return "unknown";
}

Configuration straight_configuration(const RobotModel& model) {
  Configuration q{};
  for (int i = 0; i < kNumSegments; ++i) q[i] = SegmentParams{0.0, 0.0, model.segments[i].length_nominal};
  return q;
}

bool within_limits(const RobotModel& model, const Configuration& q, double slack) {
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = model.segments[i];
    if (!(q[i].theta >= 0.0 && q[i].theta <= l.theta_max + slack)) return false;
    if (!(q[i].length >= l.length_min - slack && q[i].length <= l.length_max + slack)) return false;
    if (!(q[i].phi > -M_PI - slack && q[i].phi <= M_PI + slack)) return false;
  }
  return true;
}

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Vec9 = BendingVector9;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat69 = Jacobian69;

constexpr double kAcceptPosition_m = 1e-9;     // the project's exactness bar
constexpr double kAcceptOrientation_rad = 1e-9;
constexpr double kMaxStepBending_rad = 0.4;   // trust region per iteration
constexpr double kMaxStepLengthRel = 0.4;     // of length_nominal

std::int64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// FK of x, the residual r = (p - p*, log(R R*^T)) and its Jacobian A (spatial).
struct Evaluation {
  Frame end;
  Vec6 r;
  Mat69 A;
  double position_error;
  double orientation_error;
};

// Cholesky factorisation of a symmetric positive definite 6x6 matrix in place
// (lower triangle), fully unrolled by the compiler: Eigen's LLT goes through
// dynamic blocks and costs several times more at this size. Returns false if
// a pivot is not positive.
bool cholesky6(Mat6* M) {
  Mat6& A = *M;
  for (int j = 0; j < 6; ++j) {
    double d = A(j, j);
    for (int k = 0; k < j; ++k) d -= A(j, k) * A(j, k);
    if (!(d > 0.0)) return false;
    d = std::sqrt(d);
    A(j, j) = d;
    for (int i = j + 1; i < 6; ++i) {
      double v = A(i, j);
      for (int k = 0; k < j; ++k) v -= A(i, k) * A(j, k);
      A(i, j) = v / d;
    }
  }
  return true;
}

// Solve L L^T X = B with the factor from cholesky6, for one or two
// right-hand sides at once (columns of B).
template <int N>
Eigen::Matrix<double, 6, N> cholesky6_solve(const Mat6& L, Eigen::Matrix<double, 6, N> y) {
  for (int i = 0; i < 6; ++i) {
    for (int k = 0; k < i; ++k) y.row(i) -= L(i, k) * y.row(k);
    y.row(i) /= L(i, i);
  }
  for (int i = 5; i >= 0; --i) {
    for (int k = i + 1; k < 6; ++k) y.row(i) -= L(k, i) * y.row(k);
    y.row(i) /= L(i, i);
  }
  return y;
}

// Rotation error log(R R*^T) as a spatial vector [rad]. Near the target (the
// usual case) the skew part of E = R R*^T gives sin(a) times the axis and asin
// recovers a exactly, without a quaternion; far from it, the quaternion route.
Vec3 rotation_error(const Mat3& R, const Mat3& R_target) {
  const Mat3 E = R * R_target.transpose();
  if (0.5 * (E.trace() - 1.0) > 0.995) {  // a < 0.1 rad
    const Vec3 v(0.5 * (E(2, 1) - E(1, 2)), 0.5 * (E(0, 2) - E(2, 0)), 0.5 * (E(1, 0) - E(0, 1)));
    const double s = v.norm();
    return s > 0.0 ? Vec3(v * (std::asin(std::min(s, 1.0)) / s)) : v;
  }
  return rotation_vector(E);
}

void evaluate(const Vec9& x, const Frame& target, Evaluation* ev) {
  ev->end = forward_kinematics_bending(x, &ev->A);
  const Vec3 dp = ev->end.p - target.p;
  const Vec3 dR = rotation_error(ev->end.R, target.R);
  ev->r << dp, dR;
  ev->position_error = dp.norm();
  ev->orientation_error = dR.norm();
}

Vec9 to_x(const Configuration& q) { return to_bending_vector(q); }
Configuration from_x(const Vec9& x) { return from_bending_vector(x); }

struct Attempt {
  Vec9 x;
  Evaluation ev;
  double cost = INFINITY;
  int iterations = 0;
  bool feasible = false;
  int active_length = -1;   // a segment held at a length limit at the end, or -1
  int active_bending = -1;  // a segment held at theta_max at the end, or -1
};

}  // namespace

Solver::Solver(const RobotModel& model, const SolverOptions& options) : model_(model), options_(options) {}

double Solver::cost(const Configuration& q, const Configuration& q_prev) const noexcept {
  double J = 0.0;
  for (int i = 0; i < kNumSegments; ++i) {
    const BendingCoords a = to_bending(q[i]), b = to_bending(q_prev[i]);
    const double dl = (a.length - b.length) / model_.segments[i].length_nominal;
    J += options_.weights.bending * (a.b - b.b).squaredNorm() + options_.weights.length * dl * dl;
  }
  return J;
}

namespace {

// Gauss-Newton SQP from x0 towards min J(x; x_prev) s.t. FK(x) = target.
// pull_while_infeasible: take the optimality part of the step before the
// constraints are met (the warm start, whose step is small) or only after
// (restarts, which first walk to the solution set and then descend J on it).
// deadline_ns: CLOCK_MONOTONIC time [ns] past which the attempt stops (0: none).
Attempt run_attempt(const RobotModel& model, const SolverOptions& opt, std::int64_t deadline_ns, const Vec9& x_prev,
                    const Vec9& x0,
                    const Frame& target, bool pull_while_infeasible) {
  Vec9 w_inv;  // W^-1: the metric of J
  Vec9 step_scale;
  for (int i = 0; i < kNumSegments; ++i) {
    const double ln = model.segments[i].length_nominal;
    w_inv.segment<3>(3 * i) << 1.0 / opt.weights.bending, 1.0 / opt.weights.bending, ln * ln / opt.weights.length;
    step_scale.segment<3>(3 * i) << 1.0 / kMaxStepBending_rad, 1.0 / kMaxStepBending_rad, 1.0 / (kMaxStepLengthRel * ln);
  }
  auto clamp_to_limits = [&](Vec9* x) {
    for (int i = 0; i < kNumSegments; ++i) {
      const SegmentLimits& l = model.segments[i];
      (*x)(3 * i + 2) = std::clamp((*x)(3 * i + 2), l.length_min, l.length_max);
      const double th = x->segment<2>(3 * i).norm();
      if (th > l.theta_max) x->segment<2>(3 * i) *= l.theta_max / th;
    }
  };
  Attempt a;
  a.x = x0;
  clamp_to_limits(&a.x);  // start inside the limits
  // Scale position rows to the robot's size so that A W^-1 A^T is balanced.
  double reach = 0.0;
  for (const auto& l : model.segments) reach += l.length_nominal;
  const double row_scale = 1.0 / reach;
  auto scaled_residual = [&](const Evaluation& ev) { return ev.r.head<3>().norm() * row_scale + ev.r.tail<3>().norm(); };
  // Below this the residual counts as converged (scaled like the residual).
  const double floor = 0.5 * (opt.tolerance_position * row_scale + opt.tolerance_orientation);
  const double feasible_bar = 0.1 * (kAcceptPosition_m * row_scale + kAcceptOrientation_rad);

  evaluate(a.x, target, &a.ev);
  double last_step = INFINITY;
  Evaluation trial;
  const int max_iterations = pull_while_infeasible ? opt.max_iterations : 2 * opt.max_iterations;  // restarts start far
  for (int it = 0; it < max_iterations; ++it) {
    if (deadline_ns != 0 && now_ns() > deadline_ns) break;  // the solve's time budget is spent
    a.iterations = it + 1;
    const bool converged_feasible =
        a.ev.position_error <= opt.tolerance_position && a.ev.orientation_error <= opt.tolerance_orientation;
    // Converged: exact, and the last step (of the order of the remaining
    // distance to the KKT point, in trust-region units) below 1e-5.
    if (converged_feasible && last_step < 1e-5) break;
    if (converged_feasible && it == 0 && a.x == x_prev) break;  // holding: x' itself is exact and J = 0

    Mat69 A = a.ev.A;
    Vec6 r = a.ev.r;
    A.topRows<3>() *= row_scale;
    r.head<3>() *= row_scale;
    const Vec9 y_full = a.x - x_prev;

    // The step splits into a feasibility part (minimum W-norm correction of
    // the residual) and an optimality part (the pull towards x' projected on
    // the tangent space): d = d_feas + d_opt, the full SQP step at alpha = 1.
    // Active set: variables held at a bound (inextensible lengths always).
    bool fixed[9] = {false};
    for (int i = 0; i < kNumSegments; ++i)
      if (model.segments[i].length_min >= model.segments[i].length_max) fixed[3 * i + 2] = true;
    Vec9 d_feas = Vec9::Zero(), d_opt = Vec9::Zero();
    Vec9 d_inv = w_inv;
    Mat69 ADW = Mat69::Zero();
    Mat6 M0 = Mat6::Identity();
    // A segment held at theta_max may still slide along the limit circle: its
    // bending step is restricted to the tangent t (metric block t t^T / w_b,
    // and the pull towards x' projected on t).
    bool tangent[kNumSegments] = {false, false, false};
    Vec2 t_dir[kNumSegments];
    a.active_length = a.active_bending = -1;
    for (int pass = 0; pass < 4; ++pass) {
      Vec9 y = y_full;
      d_inv = w_inv;
      for (int k = 0; k < 9; ++k)
        if (fixed[k]) d_inv(k) = 0.0, y(k) = 0.0;
      ADW = A * d_inv.asDiagonal();
      for (int i = 0; i < kNumSegments; ++i) {
        if (!tangent[i]) continue;
        const Vec2& t = t_dir[i];
        const Vec6 At = A.block<6, 2>(0, 3 * i) * t;
        ADW.block<6, 2>(0, 3 * i) = (w_inv(3 * i) * At) * t.transpose();
        y.segment<2>(3 * i) = t * t.dot(y_full.segment<2>(3 * i));
      }
      M0 = ADW.lazyProduct(A.transpose());  // coefficient-wise: no GEMM kernel for 6x9x6
      Mat6 L = M0;
      L.diagonal().array() += 1e-14 * (M0.trace() + 1e-300);  // keeps the straight pose's rank-5 A solvable
      if (!cholesky6(&L)) {
        L = M0;
        L.diagonal().array() += 1e-8 * (M0.trace() + 1e-300);
        if (!cholesky6(&L)) break;  // leaves d = 0: the attempt ends unconverged
      }
      if (y.isZero()) {  // at x' itself (the first iteration of a warm start) there is no pull
        d_feas = -ADW.transpose() * cholesky6_solve<1>(L, r);
        d_opt.setZero();
      } else {
        Eigen::Matrix<double, 6, 2> rhs;
        rhs << r, A * y;
        const Eigen::Matrix<double, 6, 2> sol = cholesky6_solve<2>(L, rhs);
        const Eigen::Matrix<double, 9, 2> back = ADW.transpose() * sol;
        d_feas = -back.col(0);
        d_opt = -y + back.col(1);
      }
      Vec9 delta = d_feas + d_opt;
      // Trust region.
      const double sc = (delta.cwiseProduct(step_scale)).cwiseAbs().maxCoeff();
      if (sc > 1.0) {
        d_feas /= sc;
        d_opt /= sc;
        delta /= sc;
      }
      // Bounds crossed by this step get fixed and the step is recomputed.
      bool changed = false;
      for (int i = 0; i < kNumSegments; ++i) {
        const SegmentLimits& l = model.segments[i];
        const double L_new = a.x(3 * i + 2) + delta(3 * i + 2);
        if (!fixed[3 * i + 2] && (L_new < l.length_min || L_new > l.length_max)) {
          a.x(3 * i + 2) = std::clamp(L_new, l.length_min, l.length_max);
          fixed[3 * i + 2] = true;
          a.active_length = i;
          changed = true;
        }
        const Vec2 b_new = a.x.segment<2>(3 * i) + delta.segment<2>(3 * i);
        if (!tangent[i] && b_new.norm() > l.theta_max) {
          const Vec2 b_now = a.x.segment<2>(3 * i);
          // Already on the limit: slide from here. Inside: stop where the
          // step meets the limit circle, and slide from there.
          Vec2 u;
          if (b_now.norm() >= l.theta_max * (1.0 - 1e-12)) {
            u = b_now / b_now.norm();
          } else {
            u = b_new / b_new.norm();
            a.x.segment<2>(3 * i) = l.theta_max * u;
          }
          t_dir[i] = Vec2(-u.y(), u.x());
          tangent[i] = true;
          a.active_bending = i;
          changed = true;
        }
      }
      if (!changed) break;
    }
    // Globalisation. The full SQP step (alpha = 1) is taken on ordinary
    // tracking steps. If it costs feasibility, the pull towards x' is
    // shortened; if even the pure feasibility step fails (near the straight
    // pose, where the Jacobian loses rank), the feasibility step is damped
    // Levenberg-Marquardt style. The best trial is kept either way.
    const double res0 = scaled_residual(a.ev);
    // Feasible: any trial that stays within the acceptance bar is fine (the
    // next feasibility step polishes it). Infeasible: demand progress.
    const bool feasible_now = res0 <= feasible_bar;
    const double accept = feasible_now ? feasible_bar : 0.9 * res0;
    Vec9 x_try, x_best = a.x;
    Evaluation ev_best = a.ev;
    double res_best = INFINITY;
    double alpha = (feasible_now || pull_while_infeasible) ? 1.0 : 0.0;
    double mu = 0.0;
    for (int ls = 0; ls < 8; ++ls) {
      if (ls >= 3) {  // alpha = 0 with growing damping
        alpha = 0.0;
        mu = mu == 0.0 ? 1e-8 * (M0.trace() + 1e-300) : 100.0 * mu;
        Mat6 L = M0;
        L.diagonal().array() += mu;
        if (!cholesky6(&L)) continue;
        d_feas = -ADW.transpose() * cholesky6_solve<1>(L, r);
        const double sc = (d_feas.cwiseProduct(step_scale)).cwiseAbs().maxCoeff();
        if (sc > 1.0) d_feas /= sc;
      }
      x_try = a.x + d_feas + alpha * d_opt;
      clamp_to_limits(&x_try);
      evaluate(x_try, target, &trial);
      const double res = scaled_residual(trial);
      if (res < res_best) {
        res_best = res;
        x_best = x_try;
        ev_best = trial;
      }
      if (res <= std::max(accept, floor)) break;
      if (ls < 2) alpha *= 0.5;
    }
    x_try = x_best;
    trial = ev_best;
    last_step = ((x_try - a.x).cwiseProduct(step_scale)).cwiseAbs().maxCoeff();
#ifdef PCC_SOLVER_TRACE
    std::fprintf(stderr, "it %d res %.3e alpha %.3g step %.3e cost %.3e\n", it, scaled_residual(trial), alpha, last_step, (x_try - x_prev).squaredNorm());
#endif
    a.x = x_try;
    a.ev = trial;
  }
  a.feasible = a.ev.position_error <= kAcceptPosition_m && a.ev.orientation_error <= kAcceptOrientation_rad;
  const Vec9 y = a.x - x_prev;
  a.cost = 0.0;
  for (int k = 0; k < 9; ++k) a.cost += y(k) * y(k) / w_inv(k);
  return a;
}

bool finite_config(const Configuration& q) {
  for (const auto& s : q)
    if (!std::isfinite(s.theta) || !std::isfinite(s.phi) || !std::isfinite(s.length) || !(s.length > 0.0)) return false;
  return true;
}

}  // namespace

SolveResult Solver::solve(const TargetPose& target, const Configuration& previous) const noexcept {
  const std::int64_t t0 = now_ns();
  SolveResult res;
  res.configuration = previous;
  auto finish = [&](SolveStatus st) {
    res.status = st;
    res.solve_ns = now_ns() - t0;
    return res;
  };

  // ---- input validation ----
  if (!target.p_BT.allFinite() || !target.q_BT.coeffs().allFinite()) {
    std::snprintf(res.reason, sizeof res.reason, "target has a non-finite position or orientation");
    return finish(SolveStatus::kInvalid);
  }
  const double qn = target.q_BT.norm();
  if (!(std::abs(qn - 1.0) <= 1e-3)) {
    std::snprintf(res.reason, sizeof res.reason, "orientation quaternion has norm %.6g (must be within 1e-3 of 1)", qn);
    return finish(SolveStatus::kInvalid);
  }
  if (!finite_config(previous)) {
    std::snprintf(res.reason, sizeof res.reason, "previous configuration is non-finite or has a length <= 0");
    return finish(SolveStatus::kInvalid);
  }
  const Frame goal{target.q_BT.normalized().toRotationMatrix(), target.p_BT};

  // ---- cheap geometric reachability: a chord is never longer than its arc ----
  double reach = 0.0;
  for (const auto& l : model_.segments) reach += l.length_max;
  const double distance = goal.p.norm();
  if (distance > reach) {
    std::snprintf(res.reason, sizeof res.reason,
                  "target is %.6g m from the base, beyond the maximum reach %.6g m (sum of length_max)", distance, reach);
    return finish(SolveStatus::kUnreachable);
  }

  // ---- seeds: the previous configuration, then exact closed-form points ----
  const Vec9 x_prev = to_x(previous);
  Attempt best;
  bool have_best = false;
  // A budget over all seeds bounds the worst case (see bench_solver).
  const int budget = options_.max_total_iterations;
  // And a time budget: past it no attempt starts, and a running one stops.
  const std::int64_t deadline = options_.time_budget_ns > 0 ? t0 + options_.time_budget_ns : 0;
  auto out_of_time = [&] { return deadline != 0 && now_ns() > deadline; };
  auto consider = [&](const Vec9& x0, bool warm) {
    if (res.iterations >= budget || out_of_time()) return;
    const Attempt a = run_attempt(model_, options_, deadline, x_prev, x0, goal, warm);
    res.iterations += a.iterations;
    ++res.seeds_tried;
    const double infeas = a.ev.position_error + a.ev.orientation_error;
    const double best_infeas = best.ev.position_error + best.ev.orientation_error;
    if (!have_best || (a.feasible && (!best.feasible || a.cost < best.cost)) ||
        (!a.feasible && !best.feasible && infeas < best_infeas)) {
      best = a;
      have_best = true;
    }
  };
  consider(x_prev, true);
  // Restarts, in a fixed order, only while nothing exact is found and within
  // the iteration budget: continuation, the closed-form grid, bent seeds.
  if (!best.feasible) {
    // Continuation: walk the target from FK(previous) to the goal in a fixed
    // number of sub-steps (linear in position, slerp in orientation), tracking
    // each from the last, then descend J from where the walk ends. This follows
    // the solution path that a careful optimiser would from the previous
    // configuration, across big jumps and folds.
    std::array<Frame, kNumSegments + 1> f_prev;
    forward_kinematics(previous.data(), kNumSegments, f_prev.data());
    const Eigen::Quaterniond q0(f_prev[kNumSegments].R), q1(goal.R);
    const Vec3 p0 = f_prev[kNumSegments].p;
    constexpr int kSubsteps = 8;
    Vec9 x = x_prev;
    bool walked = true;
    for (int j = 1; j <= kSubsteps && walked && res.iterations < budget; ++j) {
      const double frac = double(j) / kSubsteps;
      const Frame goal_j{q0.slerp(frac, q1).toRotationMatrix(), p0 + frac * (goal.p - p0)};
      const Attempt step = run_attempt(model_, options_, deadline, x, x, goal_j, true);
      res.iterations += step.iterations;
      walked = step.feasible;
      x = step.x;
    }
    if (walked && res.iterations < budget) consider(x, false);
  }
  if (!best.feasible) {
    // Cheap global check: exact closed-form solutions (Eqs. (43)-(46) with the
    // chord-fraction tip circle) over a fixed grid of (theta_1, phi_1); the two
    // best by J (within limits first, else least limit violation) seed a
    // descent of J.
    const double th_prev = previous[0].theta, ph_prev = previous[0].phi;
    const double thetas[4] = {th_prev, 0.25, 0.7, 1.4};
    double score[2] = {INFINITY, INFINITY};
    Vec9 cand[2];
    for (double th : thetas) {
      for (int k = 0; k < 7; ++k) {
        const double ph = k == 0 ? ph_prev : wrap_to_pi(ph_prev + 2.0 * M_PI * k / 6.0);
        const ThreeSegmentSolution cf = three_segment_from_theta_phi_tau(Frame{}, goal, th, ph, 0.5);
        if (cf.status != GeometryStatus::kOk || !(cf.position_residual <= 1e-6)) continue;
        double violation = 0.0;
        for (int i = 0; i < kNumSegments; ++i) {
          const SegmentLimits& l = model_.segments[i];
          violation += std::max(0.0, l.length_min - cf.segments[i].length) / l.length_nominal +
                       std::max(0.0, cf.segments[i].length - l.length_max) / l.length_nominal +
                       std::max(0.0, cf.segments[i].theta - l.theta_max);
        }
        const double sc = violation > 0.0 ? 1e6 + violation : cost(cf.segments, previous);
        if (sc < score[1]) {
          const Vec9 xc = to_x(cf.segments);
          if (sc < score[0]) {
            score[1] = score[0];
            cand[1] = cand[0];
            score[0] = sc;
            cand[0] = xc;
          } else {
            score[1] = sc;
            cand[1] = xc;
          }
        }
      }
    }
    for (int c = 0; c < 2 && !best.feasible; ++c)
      if (std::isfinite(score[c])) consider(cand[c], false);
  }

  if (!best.feasible) {
    // Last, the previous configuration bent slightly out of any common plane:
    // for where the straight pose's rank-5 Jacobian stalls the others.
    for (double bend : {0.03, 0.3}) {
      Vec9 x0 = x_prev;
      for (int i = 0; i < kNumSegments; ++i) {
        const double a = 2.0 * M_PI * i / kNumSegments;
        x0.segment<2>(3 * i) += bend * Vec2(std::cos(a), std::sin(a));
      }
      consider(x0, false);
      if (best.feasible) break;
    }
  }
  if (!best.feasible && out_of_time()) {
    std::snprintf(res.reason, sizeof res.reason,
                  "time budget of %.0f us spent after %d iterations (%d seeds) without an exact answer",
                  static_cast<double>(options_.time_budget_ns) * 1e-3, res.iterations, res.seeds_tried);
    return finish(SolveStatus::kBudgetExceeded);
  }
  if (!best.feasible) {
    int n = std::snprintf(res.reason, sizeof res.reason,
                          "no exact solution within limits found (closest: %.3g m, %.3g rad)",
                          best.ev.position_error, best.ev.orientation_error);
    if (n > 0 && best.active_length >= 0 && n < static_cast<int>(sizeof res.reason)) {
      const int i = best.active_length;
      const double L = best.x(3 * i + 2);
      const bool at_max = L >= model_.segments[i].length_max;
      n += std::snprintf(res.reason + n, sizeof res.reason - n, "; segment %d held at length_%s = %.6g m", i + 1,
                         at_max ? "max" : "min", L);
    }
    if (n > 0 && best.active_bending >= 0 && n < static_cast<int>(sizeof res.reason)) {
      std::snprintf(res.reason + n, sizeof res.reason - n, "; segment %d held at theta_max = %.6g rad",
                    best.active_bending + 1, model_.segments[best.active_bending].theta_max);
    }
    return finish(SolveStatus::kUnreachable);
  }

  Configuration q = from_x(best.x);
  for (int i = 0; i < kNumSegments; ++i) {  // rounding of the conversions must not leave the limits
    const SegmentLimits& l = model_.segments[i];
    q[i].theta = std::min(q[i].theta, l.theta_max);
    q[i].length = std::clamp(q[i].length, l.length_min, l.length_max);
  }
  // Errors of the published configuration, by the library's FK.
  std::array<Frame, kNumSegments + 1> tips;
  forward_kinematics(q.data(), kNumSegments, tips.data());
  res.position_error = (tips[kNumSegments].p - goal.p).norm();
  res.orientation_error = rotation_error(tips[kNumSegments].R, goal.R).norm();
  if (!(res.position_error <= kAcceptPosition_m && res.orientation_error <= kAcceptOrientation_rad)) {
    std::snprintf(res.reason, sizeof res.reason, "solution lost accuracy in conversion (%.3g m, %.3g rad)",
                  res.position_error, res.orientation_error);
    res.position_error = res.orientation_error = 0.0;
    return finish(SolveStatus::kUnreachable);
  }
  if (!std::isfinite(best.cost)) {  // a previous configuration far outside any sense (lengths of 1e308)
    std::snprintf(res.reason, sizeof res.reason, "the change from the previous configuration is not finite");
    res.position_error = res.orientation_error = 0.0;
    return finish(SolveStatus::kInvalid);
  }
  res.configuration = q;
  res.cost = best.cost;  // J in the solver's coordinates, the same as cost(q, previous) up to rounding
  return finish(SolveStatus::kOk);
}

}  // namespace pcc
