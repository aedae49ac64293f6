// sqp_step and globalise: Gauss-Newton SQP with an active set, on the nine
// smooth coordinates x = (b_1, L_1, b_2, L_2, b_3, L_3) (bending vector [rad],
// arc length [m]).
//
// Each iteration projects the previous configuration x' onto the linearised
// constraints in the metric W of the cost J:
//   min_d |x + d - x'|_W^2  s.t.  A d = -r  (the pose, FK(x) = target),
//                                 G d = h   (active limits, as equalities),
//                                 d_k = 0   (lengths held at a bound),
// which with C = [A; G], e = [-r; h], D = W^-1 (zero on held lengths) and
// y = x - x' (zero on held lengths) gives
//   d = -y + D C^T lambda,  (C D C^T) lambda = e + C y.
// The step splits into a feasibility part D C^T lambda_e, (C D C^T) lambda_e = e,
// and an optimality part -y + D C^T lambda_y, (C D C^T) lambda_y = C y.
// Fixed points are the KKT points of min J s.t. FK = target within limits.
//
// Limits: length bounds are simple bounds (the length is held there); theta_max
// is the convex inequality |b_i| <= theta_max, linearised at b_i as
// u . b_i <= theta_max, u = b_i / |b_i| (so a segment at its limit slides along
// the limit circle); actuator limits are linear in x (see actuators.hpp) and
// enter as rows g . x <= upper exactly. A limit crossed by a step is added and
// the step recomputed; an active limit whose multiplier has the wrong sign is
// released (a real active set, not one that only grows).
#include <pcc/kinematics.hpp>

#include <algorithm>
#include <cmath>
#include <ctime>
#ifdef PCC_SOLVER_TRACE
#include <cstdio>
#endif
#include <type_traits>

#include "solver_internal.hpp"

namespace pcc::detail {

std::int64_t now_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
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

void evaluate(const Vec9& x, const Frame& target, Evaluation* ev, bool with_jacobian) {
  ev->end = forward_kinematics_bending(x, with_jacobian ? &ev->A : nullptr);  // one fused pass
  const Vec3 dp = ev->end.p - target.p;
  const Vec3 dR = rotation_error(ev->end.R, target.R);
  ev->r << dp, dR;
  ev->position_error = dp.norm();
  ev->orientation_error = dR.norm();
  ev->has_jacobian = with_jacobian;
}

Problem make_problem(const RobotModel& m, const SolverOptions& o, const ActuatorModel& act) {
  Problem p;
  p.seg = m.segments;
  double reach_nominal = 0.0;
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = m.segments[i];
    const double ln = l.length_nominal;
    p.w.segment<3>(3 * i) << o.weights.bending, o.weights.bending, o.weights.length / (ln * ln);
    p.step_scale.segment<3>(3 * i) << 1.0 / tuning::kMaxStepBending_rad, 1.0 / tuning::kMaxStepBending_rad,
        1.0 / (tuning::kMaxStepLengthRel * ln);
    p.fixed_length[i] = l.length_min >= l.length_max;
    reach_nominal += ln;
    p.reach_max += l.length_max;
  }
  p.w_inv = p.w.cwiseInverse();
  p.all_fixed = p.fixed_length[0] && p.fixed_length[1] && p.fixed_length[2];
  p.row_scale = 1.0 / reach_nominal;
  for (int j = 0; j < act.count; ++j) {
    const Actuator& a = act.actuators[j];
    const Row9 g = actuator_row(a);
    const double l0 = actuator_straight_length(a, m);  // displacement is measured from it
    if (std::isfinite(a.displacement_max))
      p.linear[p.n_linear++] = LinearLimit{g, l0 + a.displacement_max, LimitRef{LimitRef::Kind::kActuatorMax, j}};
    if (std::isfinite(a.displacement_min))
      p.linear[p.n_linear++] = LinearLimit{-g, -(l0 + a.displacement_min), LimitRef{LimitRef::Kind::kActuatorMin, j}};
  }
  p.tol_position = o.tolerance_position;
  p.tol_orientation = o.tolerance_orientation;
  p.max_iterations = o.max_iterations;
  p.max_total_iterations = std::max(o.max_total_iterations, o.max_iterations);  // the warm start runs whole
  p.family_samples = std::max(1, o.family_samples);
  p.posture_weight = o.posture.weight;
  p.x_posture = to_bending_vector(o.posture.configuration ? *o.posture.configuration : straight_configuration(m));
  return p;
}

double cost_x(const Problem& p, const Vec9& x, const Vec9& x_prev) noexcept {
  const Vec9 y = x - x_prev;
  return y.cwiseProduct(y).dot(p.w);
}

void clamp_to_box(const Problem& p, Vec9* x) noexcept {
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = p.seg[i];
    (*x)(3 * i + 2) = std::clamp((*x)(3 * i + 2), l.length_min, l.length_max);
    const double th = x->segment<2>(3 * i).norm();
    if (th > l.theta_max) x->segment<2>(3 * i) *= l.theta_max / th;
  }
}

double violation(const Problem& p, const Vec9& x, LimitRef* worst) noexcept {
  double sum = 0.0, top = 0.0;
  auto note = [&](double v, LimitRef::Kind k, int index) {
    if (!(v > 0.0)) return;
    sum += v;
    if (v > top) {
      top = v;
      if (worst) *worst = LimitRef{k, index};
    }
  };
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = p.seg[i];
    const double L = x(3 * i + 2);
    note((l.length_min - L) / l.length_nominal, LimitRef::Kind::kLengthMin, i);
    note((L - l.length_max) / l.length_nominal, LimitRef::Kind::kLengthMax, i);
    note(x.segment<2>(3 * i).norm() - l.theta_max, LimitRef::Kind::kThetaMax, i);
  }
  for (int j = 0; j < p.n_linear; ++j) {
    const LinearLimit& c = p.linear[j];
    note((c.g.dot(x) - c.upper) * p.row_scale, c.ref.kind, c.ref.index);  // [m] over the nominal reach
  }
  return sum;
}

namespace {

// The active set of one SQP run: held lengths (side +1 at length_max, -1 at
// length_min, 2 inextensible) and general rows (theta_max tangents, actuator
// limits).
struct ActiveSet {
  int length_side[kNumSegments] = {0, 0, 0};
  double length_bound[kNumSegments] = {0, 0, 0};  // [m] where a held length is held (the step moves it there)
  struct Row {
    Row9 g = Row9::Zero();
    double upper = 0.0;
    LimitRef ref{};
    int theta_segment = -1;  // >= 0: a theta_max row, re-linearised each iteration
  };
  int n_rows = 0;
  std::array<Row, tuning::kMaxRows - 6> rows{};
  int held() const { return (length_side[0] != 0) + (length_side[1] != 0) + (length_side[2] != 0); }
  bool has(const LimitRef& ref) const {
    for (int k = 0; k < n_rows; ++k)
      if (rows[k].ref.kind == ref.kind && rows[k].ref.index == ref.index) return true;
    return false;
  }
  void remove_row(int k) {
    for (int m = k; m + 1 < n_rows; ++m) rows[m] = rows[m + 1];
    --n_rows;
  }
};

// The QP's loops run over compile-time sizes (6..9): fully unrolled, their
// small arrays stay in registers (rolled, GCC keeps them in memory and the
// factorisation stalls on store-to-load forwarding; about 35 % slower).
#if defined(__clang__)
#define PCC_UNROLL _Pragma("unroll")
#elif defined(__GNUC__)
#define PCC_UNROLL _Pragma("GCC unroll 9")
#else
#define PCC_UNROLL
#endif

// The equality-constrained QP of one active set: the two step parts and the
// multipliers of the rows (lambda_e + pull * lambda_y), in C's row order.
struct QpStep {
  Vec9 d_feas = Vec9::Zero();
  Vec9 d_opt = Vec9::Zero();
  Eigen::Matrix<double, tuning::kMaxRows, 1> lambda = Eigen::Matrix<double, tuning::kMaxRows, 1>::Zero();
  Vec9 CtLambda = Vec9::Zero();  // C^T lambda (for held-length multipliers)
  bool ok = false;
};

// LDL^T factor (L unit lower, with the inverse of D) of the N x N symmetric
// positive definite M + reg I, from M's lower triangle; unrolled for the
// fixed N (Eigen's LLT goes through dynamic blocks and costs several times
// more at these sizes), and without Cholesky's square roots: one division
// per column on the dependency chain. False when M + reg I is not positive
// definite.
template <int N>
bool ldlt(const double (&M)[N][N], double reg, double (&L)[N][N], double (&inv_d)[N]) {
  double D[N];
  PCC_UNROLL
  for (int j = 0; j < N; ++j) {
    double v[N];  // L(j, k) d_k
    double d = M[j][j] + reg;
    PCC_UNROLL
    for (int k = 0; k < j; ++k) {
      v[k] = L[j][k] * D[k];
      d -= L[j][k] * v[k];
    }
    if (!(d > 0.0)) return false;
    const double inv = 1.0 / d;
    D[j] = d;
    inv_d[j] = inv;
    PCC_UNROLL
    for (int i = j + 1; i < N; ++i) {
      double m = M[i][j];
      PCC_UNROLL
      for (int k = 0; k < j; ++k) m -= L[i][k] * v[k];
      L[i][j] = m * inv;
    }
  }
  return true;
}

// Solves (L D L^T) z = b in place for two right-hand sides at once (their
// dependency chains interleave).
template <int N>
void ldlt_solve2(const double (&L)[N][N], const double (&inv_d)[N], double (&z)[N], double (&w)[N]) {
  PCC_UNROLL
  for (int i = 0; i < N; ++i) {
    double a = z[i], b = w[i];
    PCC_UNROLL
    for (int k = 0; k < i; ++k) a -= L[i][k] * z[k], b -= L[i][k] * w[k];
    z[i] = a, w[i] = b;
  }
  PCC_UNROLL
  for (int i = 0; i < N; ++i) z[i] *= inv_d[i], w[i] *= inv_d[i];
  PCC_UNROLL
  for (int i = N - 1; i >= 0; --i) {
    double a = z[i], b = w[i];
    PCC_UNROLL
    for (int k = i + 1; k < N; ++k) a -= L[k][i] * z[k], b -= L[k][i] * w[k];
    z[i] = a, w[i] = b;
  }
}

// Ct = C^T (9 x N): each constraint row is a contiguous column, so every
// product below is a contiguous dot or axpy of 9.
template <int N>
QpStep solve_qp_n(const Eigen::Matrix<double, 9, N>& Ct, const Eigen::Matrix<double, N, 1>& e, const Vec9& D,
                  const Vec9& y, double damping_rel, bool pull) {
  QpStep s;
  const Eigen::Matrix<double, 9, N> CDt = D.asDiagonal() * Ct;  // (C D)^T
  // M = C D C^T, lower triangle only (the factorisation reads no more).
  double M[N][N];
  double tr = 1e-300;
  PCC_UNROLL
  for (int j = 0; j < N; ++j) {
    PCC_UNROLL
    for (int i = j; i < N; ++i) M[i][j] = CDt.col(i).dot(Ct.col(j));
    tr += M[j][j];
  }
  double L[N][N], inv_d[N];
  if (!ldlt<N>(M, std::max(damping_rel, tuning::kRegularisation) * tr, L, inv_d) &&
      !ldlt<N>(M, std::max(damping_rel, tuning::kRegularisationFallback) * tr, L, inv_d))
    return s;
  double z_feas[N], z_opt[N];
  PCC_UNROLL
  for (int i = 0; i < N; ++i) z_feas[i] = e(i), z_opt[i] = Ct.col(i).dot(y);
  ldlt_solve2<N>(L, inv_d, z_feas, z_opt);
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> lambda_feas(z_feas), lambda_opt(z_opt);
  const Eigen::Matrix<double, N, 1> lambda = pull ? Eigen::Matrix<double, N, 1>(lambda_feas + lambda_opt)
                                                  : Eigen::Matrix<double, N, 1>(lambda_feas);
  s.d_feas.noalias() = CDt * lambda_feas;
  s.d_opt.noalias() = CDt * lambda_opt;
  s.d_opt -= y;
  s.CtLambda.noalias() = Ct * lambda;
  s.lambda.template head<N>() = lambda;
  s.ok = true;
  return s;
}

// W^-1 restricted to the free coordinates (zero on held lengths).
Vec9 free_metric(const Problem& p, const ActiveSet& as) {
  Vec9 D = p.w_inv;
  for (int i = 0; i < kNumSegments; ++i)
    if (as.length_side[i] != 0) D(3 * i + 2) = 0.0;
  return D;
}

// Builds C, e for the active set and dispatches on the row count (the
// metric is W^-1 on the free coordinates).
QpStep solve_qp(const Problem& p, const Mat69& A_scaled, const Vec6& r_scaled, const ActiveSet& as, const Vec9& x,
                const Vec9& y, double damping_rel, bool pull) {
  const Vec9 D = free_metric(p, as);
  // Held lengths move to their bound within this step: d_k = delta_k, and
  // the free part of the step sees the rest, e - C delta.
  Vec9 delta = Vec9::Zero();
  bool moved = false;
  for (int i = 0; i < kNumSegments; ++i)
    if (as.length_side[i] != 0) {
      delta(3 * i + 2) = as.length_bound[i] - x(3 * i + 2);
      moved = moved || delta(3 * i + 2) != 0.0;
    }
  const Vec9 x_moved = x + delta;
  auto build = [&](auto& Ct, auto& e) {
    Ct.template leftCols<6>() = A_scaled.transpose();
    e.template head<6>() = -r_scaled;
    if (moved) e.template head<6>().noalias() -= A_scaled * delta;
    constexpr int kRows = std::decay_t<decltype(Ct)>::ColsAtCompileTime;
    for (int k = 0; k < as.n_rows && 6 + k < kRows; ++k) {
      Ct.col(6 + k) = as.rows[k].g.transpose();
      e(6 + k) = as.rows[k].upper - as.rows[k].g.dot(x_moved);
    }
  };
  auto with_delta = [&](QpStep q) {
    q.d_feas += delta;
    return q;
  };
  switch (as.n_rows) {
    case 0: {
      Eigen::Matrix<double, 9, 6> Ct;
      Eigen::Matrix<double, 6, 1> e;
      build(Ct, e);
      return with_delta(solve_qp_n<6>(Ct, e, D, y, damping_rel, pull));
    }
    case 1: {
      Eigen::Matrix<double, 9, 7> Ct;
      Eigen::Matrix<double, 7, 1> e;
      build(Ct, e);
      return with_delta(solve_qp_n<7>(Ct, e, D, y, damping_rel, pull));
    }
    case 2: {
      Eigen::Matrix<double, 9, 8> Ct;
      Eigen::Matrix<double, 8, 1> e;
      build(Ct, e);
      return with_delta(solve_qp_n<8>(Ct, e, D, y, damping_rel, pull));
    }
    default: {
      Eigen::Matrix<double, 9, 9> Ct;
      Eigen::Matrix<double, 9, 1> e;
      build(Ct, e);
      return with_delta(solve_qp_n<9>(Ct, e, D, y, damping_rel, pull));
    }
  }
}

double scaled_residual(const Problem& p, const Evaluation& ev) {
  return ev.r.head<3>().norm() * p.row_scale + ev.r.tail<3>().norm();
}

// The linearisation at ev with the position rows scaled by 1 / reach, so that
// C W^-1 C^T is balanced.
void scaled_rows(const Problem& p, const Evaluation& ev, Mat69* A, Vec6* r) {
  *A = ev.A;
  *r = ev.r;
  A->topRows<3>() *= p.row_scale;
  r->head<3>() *= p.row_scale;
}

// The pull y = x - x' restricted to the free coordinates (zero on held lengths).
Vec9 free_pull(const ActiveSet& as, const Vec9& x, const Vec9& x_prev) {
  Vec9 y = x - x_prev;
  for (int i = 0; i < kNumSegments; ++i)
    if (as.length_side[i] != 0) y(3 * i + 2) = 0.0;
  return y;
}


// theta_max rows re-linearised at x: u = b / |b| (kept where |b| is below
// half of theta_max, where the direction is poorly defined); actuator rows
// are linear and stay.
void relinearise_theta_rows(const Problem& p, const Vec9& x, ActiveSet* as) {
  for (int k = 0; k < as->n_rows; ++k) {
    const int i = as->rows[k].theta_segment;
    if (i < 0) continue;
    const Vec2 b = x.segment<2>(3 * i);
    if (b.norm() > 0.5 * p.seg[i].theta_max) as->rows[k].g.segment<2>(3 * i) = b.normalized().transpose();
  }
}

// The multiplier mu >= 0 (at a KKT point) of the bound segment i's length is
// held at (side +1 or -1), from the QP's C^T lambda and the pull term W y_k.
double held_length_multiplier(const Problem& p, const ActiveSet& as, const QpStep& qp, int i, const Vec9& x_prev,
                              bool with_pull) {
  const double pull_term = with_pull ? p.w(3 * i + 2) * (as.length_bound[i] - x_prev(3 * i + 2)) : 0.0;
  return as.length_side[i] * (qp.CtLambda(3 * i + 2) - pull_term);
}

// How many limits an active set holds (held lengths at a bound, then its
// rows), and the first of them (kNone when there is none).
int count_active(const ActiveSet& as, LimitRef* first) {
  *first = LimitRef{};
  int held = 0;
  for (int i = 0; i < kNumSegments; ++i) {
    const int side = as.length_side[i];
    if (side != 1 && side != -1) continue;
    if (held++ == 0) *first = LimitRef{side > 0 ? LimitRef::Kind::kLengthMax : LimitRef::Kind::kLengthMin, i};
  }
  if (held == 0 && as.n_rows > 0) *first = as.rows[0].ref;
  return held + as.n_rows;
}

// The limits x sits on (within kActiveTolerance) as an active set: lengths
// held where they are, theta_max tangent rows, actuator rows.
ActiveSet active_set_at(const Problem& p, const Vec9& x) {
  ActiveSet as;
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = p.seg[i];
    const double L = x(3 * i + 2);
    as.length_bound[i] = L;
    if (p.fixed_length[i]) {
      as.length_side[i] = 2;
    } else if (L >= l.length_max - tuning::kActiveTolerance) {
      as.length_side[i] = 1;
    } else if (L <= l.length_min + tuning::kActiveTolerance) {
      as.length_side[i] = -1;
    }
  }
  for (int i = 0; i < kNumSegments; ++i) {
    const Vec2 b = x.segment<2>(3 * i);
    if (b.norm() >= p.seg[i].theta_max - tuning::kActiveTolerance && as.n_rows < tuning::kMaxRows - 6) {
      ActiveSet::Row row;
      row.g.segment<2>(3 * i) = b.normalized().transpose();
      row.upper = p.seg[i].theta_max;
      row.ref = LimitRef{LimitRef::Kind::kThetaMax, i};
      row.theta_segment = i;
      as.rows[as.n_rows++] = row;
    }
  }
  for (int j = 0; j < p.n_linear; ++j) {
    const LinearLimit& l = p.linear[j];
    if (l.g.dot(x) >= l.upper - tuning::kActiveTolerance && as.n_rows < tuning::kMaxRows - 6) {
      as.rows[as.n_rows++] = ActiveSet::Row{l.g, l.upper, l.ref, -1};
    }
  }
  return as;
}

// What a QP solved at the answer x says about it: the stationarity (the
// optimality step is the projected gradient of J in the metric W), the most
// negative active multiplier, how many limits are active, and the first of
// them (binding). The KKT verdict is the caller's.
void fill_certificate(const Problem& p, const ActiveSet& as, const QpStep& qp, const Vec9& x, const Vec9& x_prev,
                      Certificate* c, LimitRef* binding) {
  const Vec9 y = x - x_prev;
  const double y_norm = std::sqrt(y.cwiseProduct(y).dot(p.w));  // |y|_W
  c->stationarity = qp.ok ? std::sqrt(qp.d_opt.cwiseProduct(qp.d_opt).dot(p.w)) / (y_norm + 1e-12) : INFINITY;
  c->active_limits = count_active(as, binding);
  double worst = INFINITY;
  for (int i = 0; i < kNumSegments; ++i)
    if (as.length_side[i] == 1 || as.length_side[i] == -1)
      worst = std::min(worst, held_length_multiplier(p, as, qp, i, x_prev, true));
  for (int k = 0; k < as.n_rows; ++k) worst = std::min(worst, -qp.lambda(6 + k));
  c->worst_multiplier = std::isfinite(worst) ? worst : 0.0;  // 0 with no active limit
}

// The certificate of x (reached by a step of the QP `qp`, and evaluated
// with its Jacobian in ev) from that QP's multipliers, without a QP at x.
// The optimality step d = -y + D C^T lambda is the W-least residual over all
// lambda, so the residual of any lambda bounds the stationarity at x from
// above: this certifies x whenever the old multipliers still do (they do
// after a full Newton step, to the order of the step times the change of C).
// False when the bound or a multiplier's sign fails, or x is not on every
// limit of the active set (its multipliers would then not belong to x).
bool certify_by_multipliers(const Problem& p, const ActiveSet& as, const QpStep& qp, const Vec9& x,
                            const Evaluation& ev, const Vec9& x_prev, Certificate* c, LimitRef* binding) {
  if (!qp.ok || !ev.has_jacobian) return false;
  // C(x)^T lambda with the position rows scaled as in the QP.
  Vec9 CtLambda = ev.A.topRows<3>().transpose() * (p.row_scale * qp.lambda.head<3>()) +
                  ev.A.bottomRows<3>().transpose() * qp.lambda.segment<3>(3);
  double worst = INFINITY;
  for (int k = 0; k < as.n_rows; ++k) {
    const ActiveSet::Row& row = as.rows[k];
    Row9 g = row.g;
    double slack;
    if (row.theta_segment >= 0) {  // the tangent of the theta_max circle at x
      const int i = row.theta_segment;
      const Vec2 b = x.segment<2>(3 * i);
      const double th = b.norm();
      if (!(th > 0.0)) return false;
      g.segment<2>(3 * i) = (b / th).transpose();
      slack = row.upper - th;
    } else {
      slack = row.upper - g.dot(x);
    }
    if (!(std::abs(slack) <= tuning::kActiveTolerance)) return false;
    CtLambda += qp.lambda(6 + k) * g.transpose();
    worst = std::min(worst, -qp.lambda(6 + k));
  }
  for (int i = 0; i < kNumSegments; ++i) {
    const int side = as.length_side[i];
    if (side != 1 && side != -1) continue;
    if (!(std::abs(x(3 * i + 2) - as.length_bound[i]) <= tuning::kActiveTolerance)) return false;
    worst = std::min(worst, side * (CtLambda(3 * i + 2) - p.w(3 * i + 2) * (as.length_bound[i] - x_prev(3 * i + 2))));
  }
  if (std::isfinite(worst) && worst < -tuning::kMultiplierTolerance) return false;
  const Vec9 d = free_metric(p, as).cwiseProduct(CtLambda) - free_pull(as, x, x_prev);
  const Vec9 y = x - x_prev;
  const double stationarity = std::sqrt(d.cwiseProduct(d).dot(p.w)) / (std::sqrt(y.cwiseProduct(y).dot(p.w)) + 1e-12);
  if (!(stationarity <= tuning::kStationarityTolerance)) return false;
  c->stationarity = stationarity;
  c->worst_multiplier = std::isfinite(worst) ? worst : 0.0;
  c->active_limits = count_active(as, binding);
  return true;
}

}  // namespace

Attempt sqp_solve(const Problem& p, const Vec9& x_prev, const Vec9& x0, const Frame& target, Pull pull,
                  int max_iterations, std::int64_t deadline_ns, Run run, const Vec9* known) noexcept {
  Attempt a;
  a.x = x0;
  clamp_to_box(p, &a.x);  // start inside the box limits
  const double floor = 0.5 * (p.tol_position * p.row_scale + p.tol_orientation);
  const double feasible_bar = 0.1 * (tuning::kAcceptPosition_m * p.row_scale + tuning::kAcceptOrientation_rad);

  // A warm start's active set starts with the limits x0 sits on (a tracking
  // step along a limit keeps it: no pass to re-add it each solve); one whose
  // multiplier has the wrong sign is released by the first pass.
  ActiveSet as;
  if (run == Run::kWarmStart || run == Run::kFromLimits) {
    as = active_set_at(p, a.x);
  } else {
    for (int i = 0; i < kNumSegments; ++i)
      if (p.fixed_length[i]) as.length_side[i] = 2;
  }
  for (int i = 0; i < kNumSegments; ++i) {  // held exactly at the bound (x0 is within kActiveTolerance)
    const int side = as.length_side[i];
    if (side != 0) as.length_bound[i] = side == 1 ? p.seg[i].length_max : p.seg[i].length_min;
  }

  evaluate(a.x, target, &a.ev, true);
  Evaluation trial;
  // The least-J iterate that was exact within the limits: an SQP run that
  // stalls or is cut after leaving the solution set (a polish from an exact
  // member, a restart) answers with it rather than with nothing.
  Vec9 x_kept = a.x;
  Evaluation ev_kept;
  double J_kept = INFINITY;
  auto keep_if_feasible = [&] {
    if (!(a.ev.position_error <= tuning::kAcceptPosition_m && a.ev.orientation_error <= tuning::kAcceptOrientation_rad))
      return;
    const double J = cost_x(p, a.x, x_prev);
    if (J < J_kept && violation(p, a.x) <= 1e-12) x_kept = a.x, ev_kept = a.ev, J_kept = J;
  };
  for (int it = 0; it < max_iterations; ++it) {
    if (deadline_ns != 0 && now_ns() > deadline_ns) break;  // the solve's time budget is spent
    a.iterations = it + 1;
    if (known && it > 0 && (a.x - *known).cwiseProduct(p.step_scale).cwiseAbs().maxCoeff() <= tuning::kSameAnswer) {
      a.arrived = true;
      break;
    }
    keep_if_feasible();
    const double res0 = scaled_residual(p, a.ev);
    const bool feasible_now = res0 <= feasible_bar;
    const bool exact_now = a.ev.position_error <= p.tol_position && a.ev.orientation_error <= p.tol_orientation;
    if (exact_now && it == 0 && a.x == x_prev) {  // holding: x' itself is exact and J = 0
      // J = 0 is the global minimum: stationary with every multiplier zero.
      a.converged = true;
      a.certificate.stationarity = 0.0;
      a.certificate.worst_multiplier = 0.0;
      a.certificate.active_limits = count_active(active_set_at(p, a.x), &a.binding);
      a.has_certificate = true;
      break;
    }
    const bool with_pull = feasible_now || pull == Pull::kFromStart;

    Mat69 A;
    Vec6 r;
    scaled_rows(p, a.ev, &A, &r);

    // ---- sqp_step: the QP of the current active set, adding limits a step
    // crosses and releasing limits whose multiplier has the wrong sign ----
    QpStep qp;
    Vec9 delta = Vec9::Zero();
    bool released[kNumSegments + tuning::kMaxRows] = {false};  // per-iteration anti-cycling
    bool released_any = false;
    for (int pass = 0; pass < tuning::kActiveSetPasses; ++pass) {
      relinearise_theta_rows(p, a.x, &as);
      qp = solve_qp(p, A, r, as, a.x, free_pull(as, a.x, x_prev), 0.0, with_pull);
      if (!qp.ok) break;
      // Multipliers of the active inequalities: mu >= 0 at a KKT point.
      double worst_mu = -tuning::kMultiplierTolerance;
      int worst_kind = -1, worst_index = -1;  // 0: held length (segment), 1: row (index)
      for (int i = 0; i < kNumSegments; ++i) {
        if (as.length_side[i] != 1 && as.length_side[i] != -1) continue;
        const double mu = held_length_multiplier(p, as, qp, i, x_prev, with_pull);
        if (mu < worst_mu && !released[i]) worst_mu = mu, worst_kind = 0, worst_index = i;
      }
      for (int k = 0; k < as.n_rows; ++k) {
        const double mu = -qp.lambda(6 + k);
        if (mu < worst_mu && !released[kNumSegments + k]) worst_mu = mu, worst_kind = 1, worst_index = k;
      }
      if (worst_kind == 0) {
        as.length_side[worst_index] = 0;
        released[worst_index] = true;
        released_any = true;
        continue;
      }
      if (worst_kind == 1) {
        as.remove_row(worst_index);
        released[kNumSegments + worst_index] = true;
        released_any = true;
        continue;
      }
      delta = qp.d_feas + (with_pull ? qp.d_opt : Vec9::Zero());
      const double tr = delta.cwiseProduct(p.step_scale).cwiseAbs().maxCoeff();  // trust region
      if (tr > 1.0) {
        qp.d_feas /= tr;
        qp.d_opt /= tr;
        delta /= tr;
      }
      // Limits crossed by this step: the worst one is added.
      double worst_v = 0.0;
      int add_kind = -1, add_index = 0;  // 0: length, 1: theta, 2: linear
      double add_bound = 0.0;
      for (int i = 0; i < kNumSegments; ++i) {
        const SegmentLimits& l = p.seg[i];
        if (as.length_side[i] == 0) {
          const double Ln = a.x(3 * i + 2) + delta(3 * i + 2);
          const double v = std::max(l.length_min - Ln, Ln - l.length_max) / l.length_nominal;
          if (v > worst_v) worst_v = v, add_kind = 0, add_index = i, add_bound = Ln < l.length_min ? -1 : 1;
        }
        if (!as.has(LimitRef{LimitRef::Kind::kThetaMax, i})) {
          const double v = (a.x.segment<2>(3 * i) + delta.segment<2>(3 * i)).norm() - l.theta_max;
          if (v > worst_v) worst_v = v, add_kind = 1, add_index = i;
        }
      }
      for (int j = 0; j < p.n_linear; ++j) {
        if (as.has(p.linear[j].ref)) continue;
        const double v = (p.linear[j].g.dot(a.x + delta) - p.linear[j].upper) * p.row_scale;
        if (v > worst_v) worst_v = v, add_kind = 2, add_index = j;
      }
      if (add_kind < 0 || worst_v <= 1e-15) break;
      const bool room = 6 + as.n_rows + as.held() < 9;  // a tenth equality would over-determine the step
      if (add_kind == 0 && room) {
        const SegmentLimits& l = p.seg[add_index];
        as.length_bound[add_index] = add_bound < 0 ? l.length_min : l.length_max;  // the step ends on it
        as.length_side[add_index] = add_bound < 0 ? -1 : 1;
        a.blocking = LimitRef{add_bound < 0 ? LimitRef::Kind::kLengthMin : LimitRef::Kind::kLengthMax, add_index};
        continue;
      }
      if (!room || as.n_rows >= tuning::kMaxRows - 6) {
        // No room for another equality: shorten the step to where it meets
        // the limit (a ratio test) and take it.
        double t = 1.0;
        for (int i = 0; i < kNumSegments; ++i) {
          const SegmentLimits& l = p.seg[i];
          if (as.length_side[i] != 0 || delta(3 * i + 2) == 0.0) continue;
          const double L = a.x(3 * i + 2), dL = delta(3 * i + 2);
          if (L + dL > l.length_max) t = std::min(t, std::max(0.0, (l.length_max - L) / dL));
          if (L + dL < l.length_min) t = std::min(t, std::max(0.0, (l.length_min - L) / dL));
        }
        for (int j = 0; j < p.n_linear; ++j) {
          const double gd = p.linear[j].g.dot(delta), slack = p.linear[j].upper - p.linear[j].g.dot(a.x);
          if (gd > 0.0 && gd > slack) t = std::min(t, std::max(0.0, slack / gd));
        }
        qp.d_feas *= t;
        qp.d_opt *= t;
        delta *= t;
        break;
      }
      ActiveSet::Row row;
      if (add_kind == 1) {
        const int i = add_index;
        const Vec2 b = a.x.segment<2>(3 * i);
        const Vec2 u = b.norm() >= p.seg[i].theta_max * (1.0 - 1e-12) ? b.normalized()
                                                                      : (b + delta.segment<2>(3 * i)).normalized();
        row.g.segment<2>(3 * i) = u.transpose();
        row.upper = p.seg[i].theta_max;
        row.ref = LimitRef{LimitRef::Kind::kThetaMax, i};
        row.theta_segment = i;
      } else {
        row.g = p.linear[add_index].g;
        row.upper = p.linear[add_index].upper;
        row.ref = p.linear[add_index].ref;
      }
      a.blocking = row.ref;
      as.rows[as.n_rows++] = row;
    }
    if (!qp.ok) break;

    // KKT test of this linearisation: exact, and the step to the KKT point
    // is below kConvergedStep (the distance to it is of the step's order).
    const double step_size = delta.cwiseProduct(p.step_scale).cwiseAbs().maxCoeff();
#ifdef PCC_SOLVER_TRACE
    std::fprintf(stderr, "it %d res %.3e step %.3e rows %d held %d rel %d pull %d J %.6g\n", it, res0, step_size, as.n_rows,
                 as.held(), released_any, with_pull, cost_x(p, a.x, x_prev));
#endif
    if (with_pull && !released_any && step_size < tuning::kConvergedStep) {
      // The step to the KKT point is below kConvergedStep. Exact already:
      // stop. Otherwise take it (it is within the active set's limits by
      // construction) and stop when the result is exact: the next step would
      // be of its square in the pose and a small multiple of it in J. One FK
      // without a Jacobian and no further QP. The certificate is this
      // linearisation's (what certify() would recompute): no active
      // multiplier was released in this pass, so all are signed right.
      Certificate c;
      LimitRef binding;
      fill_certificate(p, as, qp, a.x, x_prev, &c, &binding);
      // Only when this linearisation certifies (a step below the bar can
      // still be large against a small |x - x'|: then iterate on).
      const bool stationary = c.stationarity <= tuning::kStationarityTolerance;
      bool done = exact_now && stationary;  // exact already: stop here
      if (!done && stationary) {
        // The certificate is then an upper estimate for the point one tiny
        // step on.
        Vec9 x_last = a.x + delta;
        clamp_to_box(p, &x_last);
        // Deferred only where the linearisation is consistent: a step this
        // small can only close a residual of its order (a larger one with a
        // vanishing step is a limit blocking the pose, not convergence).
        if (run == Run::kWarmStart && res0 <= 10.0 * tuning::kConvergedStep) {
          a.x = x_last;
          a.pose_unchecked = true;
          done = true;
        } else {
          evaluate(x_last, target, &trial, false);
          done = trial.position_error <= p.tol_position && trial.orientation_error <= p.tol_orientation;
          if (done) a.x = x_last, a.ev = trial;
        }
      }
      if (done) {
        a.converged = true;
        a.certificate = c;
        a.binding = binding;
        a.has_certificate = true;
        break;
      }
    }

    // ---- globalise: the full step (alpha = 1) on ordinary tracking steps.
    // Otherwise the pull is halved until a trial meets the residual bar or,
    // from a feasible point, restores to the solution set with lower J (see
    // below); if no pull helps, the pure feasibility step is damped
    // Levenberg-Marquardt style (near the straight pose, where A loses rank).
    // Trials after the first skip the Jacobian; it is computed once for the
    // trial kept. ----
    const double accept = feasible_now ? feasible_bar : 0.9 * res0;
    const double J0 = cost_x(p, a.x, x_prev);
    Vec9 x_best = a.x;
    Evaluation ev_best = a.ev;
    double res_best = res0;
    bool taken_full = false, moved = false;
    double alpha = 1.0;
    for (int ls = 0; with_pull && ls < tuning::kPullTrials; ++ls, alpha *= 0.5) {
      // A trial with restoration costs up to kRestoreSteps evaluations and
      // QPs: the budget is checked between trials, not only per iteration.
      if (ls > 0 && deadline_ns != 0 && now_ns() > deadline_ns) break;
      // From a feasible point d_feas is the move of newly held lengths to
      // their bounds (the rest of it is ~0): it is scaled with the pull, or a
      // short trial would still carry the whole move and never restore.
      Vec9 x_try = feasible_now ? Vec9(a.x + alpha * (qp.d_feas + qp.d_opt)) : Vec9(a.x + qp.d_feas + alpha * qp.d_opt);
      clamp_to_box(p, &x_try);
      evaluate(x_try, target, &trial, ls == 0);
      double res = scaled_residual(p, trial);
      if (res <= std::max(accept, floor)) {
        x_best = x_try, ev_best = trial, res_best = res, moved = true;
        taken_full = ls == 0;
        break;
      }
      // From a feasible point (a polish): a long tangent step leaves the
      // curved solution set at second order. Restore feasibility with a few
      // minimum-norm Newton steps at fixed active set, and take the result if
      // it lowers J (a feasible descent, which converges where the plain
      // Gauss-Newton projection overshoots).
      if (feasible_now && res <= tuning::kRestoreFrom) {
        for (int k = 0; k < tuning::kRestoreSteps && res > feasible_bar; ++k) {
          if (deadline_ns != 0 && now_ns() > deadline_ns) break;
          if (!trial.has_jacobian) evaluate(x_try, target, &trial, true);
          Mat69 At;
          Vec6 rt;
          scaled_rows(p, trial, &At, &rt);
          // Held lengths stay where the trial put them (a short trial stops
          // them short of their bounds); theta_max rows are re-linearised at
          // the trial (Newton on |b| = theta_max, not on the old tangent).
          ActiveSet as_fix = as;
          for (int i = 0; i < kNumSegments; ++i)
            if (as_fix.length_side[i] == 1 || as_fix.length_side[i] == -1) as_fix.length_bound[i] = x_try(3 * i + 2);
          relinearise_theta_rows(p, x_try, &as_fix);
          const QpStep fix = solve_qp(p, At, rt, as_fix, x_try, Vec9::Zero(), 0.0, false);
          if (!fix.ok) break;
          x_try += fix.d_feas;
          clamp_to_box(p, &x_try);
          evaluate(x_try, target, &trial, true);
          res = scaled_residual(p, trial);
        }
        if (res <= feasible_bar && cost_x(p, x_try, x_prev) < J0 * (1.0 - 1e-12)) {
          x_best = x_try, ev_best = trial, res_best = res, moved = true;
          break;
        }
      }
    }
    double damping = tuning::kRegularisationFallback;
    for (int ls = 0; !moved && ls < tuning::kDampedTrials; ++ls, damping *= 100.0) {
      if (ls > 0 && deadline_ns != 0 && now_ns() > deadline_ns) break;
      const QpStep damped = ls == 0 && !with_pull ? qp : solve_qp(p, A, r, as, a.x, Vec9::Zero(), damping, false);
      if (!damped.ok) continue;
      Vec9 d = damped.d_feas;
      const double tr = d.cwiseProduct(p.step_scale).cwiseAbs().maxCoeff();
      if (tr > 1.0) d /= tr;
      Vec9 x_try = a.x + d;
      clamp_to_box(p, &x_try);
      evaluate(x_try, target, &trial, false);
      const double res = scaled_residual(p, trial);
      if (res < res_best) x_best = x_try, ev_best = trial, res_best = res;
      if (res <= std::max(accept, floor)) moved = true;
    }
    if (!moved && !(res_best < res0)) break;  // stalled: no trial helps (a cap, not convergence)
    if (!ev_best.has_jacobian) evaluate(x_best, target, &ev_best, true);
    const double taken = (x_best - a.x).cwiseProduct(p.step_scale).cwiseAbs().maxCoeff();
    a.x = x_best;
    a.ev = ev_best;
    // A warm start exact after the step: certified by this iteration's
    // multipliers, the next QP is not needed (after a predictor that was a
    // little off, this saves the second iteration).
    if (run == Run::kWarmStart && with_pull && a.ev.position_error <= p.tol_position &&
        a.ev.orientation_error <= p.tol_orientation) {
      Certificate c;
      LimitRef binding;
      if (certify_by_multipliers(p, as, qp, a.x, a.ev, x_prev, &c, &binding)) {
        a.iterations = it + 1;
        a.converged = true;
        a.certificate = c;
        a.binding = binding;
        a.has_certificate = true;
        break;
      }
    }
    // The full step, this small, from an exact point: converged (the next
    // one would be of its square).
    if (taken_full && taken < tuning::kConvergedStep * 1e-3 && a.ev.position_error <= p.tol_position &&
        a.ev.orientation_error <= p.tol_orientation) {
      a.converged = true;
      break;
    }
  }
  a.feasible = (a.pose_unchecked || (a.ev.position_error <= tuning::kAcceptPosition_m &&
                                      a.ev.orientation_error <= tuning::kAcceptOrientation_rad)) &&
               violation(p, a.x) <= 1e-12;
  a.cost = cost_x(p, a.x, x_prev);
  if (!a.feasible && J_kept < INFINITY) {
    a.pose_unchecked = false;
    // Ended outside: the best exact in-limit iterate seen (no certificate).
    a.x = x_kept;
    a.ev = ev_kept;
    a.cost = J_kept;
    a.feasible = true;
    a.has_certificate = false;
  }
#ifdef PCC_SOLVER_TRACE
  LimitRef w;
  const double v = violation(p, a.x, &w);
  std::fprintf(stderr, "end: feasible %d converged %d pos %.3e ori %.3e violation %.3e (%s %d) J %.6g\n", a.feasible,
               a.converged, a.ev.position_error, a.ev.orientation_error, v, to_string(w.kind), w.index, a.cost);
#endif
  return a;
}

void certify(const Problem& p, const Vec9& x, const Vec9& x_prev, const Frame& target, Certificate* c,
             LimitRef* binding) noexcept {
  Evaluation ev;
  evaluate(x, target, &ev, true);
  Mat69 A;
  Vec6 r;
  scaled_rows(p, ev, &A, &r);
  const ActiveSet as = active_set_at(p, x);
  const QpStep qp = solve_qp(p, A, r, as, x, free_pull(as, x, x_prev), 0.0, true);
  fill_certificate(p, as, qp, x, x_prev, c, binding);
  const Vec9 grad = p.w.cwiseProduct(x - x_prev);  // half the gradient of J
  const double mu_tol = 1e-6 * (grad.cwiseAbs().maxCoeff() + 1e-9);
  const bool exact = ev.position_error <= tuning::kAcceptPosition_m && ev.orientation_error <= tuning::kAcceptOrientation_rad;
  c->kkt = qp.ok && exact && violation(p, x) <= 1e-12 && c->stationarity <= tuning::kStationarityTolerance &&
           c->worst_multiplier >= -mu_tol;
}

}  // namespace pcc::detail
