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

#include "ldlt.hpp"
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
    p.fixed_length[i] = l.length_min >= l.length_max;
    reach_nominal += ln;
    p.reach_max += l.length_max;
  }
  p.w_inv = p.w.cwiseInverse();
  set_trust_region(&p, tuning::kMaxStepBending_rad, tuning::kMaxStepLengthRel);
  p.all_fixed = p.fixed_length[0] && p.fixed_length[1] && p.fixed_length[2];
  p.row_scale = 1.0 / reach_nominal;
  for (int j = 0; j < act.count; ++j) {
    const Actuator& a = act.actuators[j];
    const Row9 g = actuator_row(a);
    const double l0 = actuator_straight_length(a, m);  // displacement is measured from it
    // Actuator lengths are linear in x: each limit is a row g . x <= upper.
    LimitList& L = p.limits;
    if (std::isfinite(a.displacement_max))
      L.row[L.n_rows++] = LinearRow{g, l0 + a.displacement_max, LimitRef{LimitRef::Kind::kActuatorMax, j},
                                    p.row_scale, a.displacement_max};
    if (std::isfinite(a.displacement_min))
      L.row[L.n_rows++] = LinearRow{-g, -(l0 + a.displacement_min), LimitRef{LimitRef::Kind::kActuatorMin, j},
                                    p.row_scale, a.displacement_min};
  }
  build_segment_limits(&p);
  p.tol_position = o.tolerance_position;
  p.tol_orientation = o.tolerance_orientation;
  p.max_iterations = o.max_iterations;
  p.max_total_iterations = std::max(o.max_total_iterations, o.max_iterations);  // the warm start runs whole
  p.family_samples = std::max(1, o.family_samples);
  p.posture_weight = o.posture.weight;
  p.x_posture = to_bending_vector(o.posture.configuration ? *o.posture.configuration : straight_configuration(m));
  return p;
}

void build_segment_limits(Problem* p) noexcept {
  LimitList& L = p->limits;
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = p->seg[i];
    L.length_min[i] = LengthMin{i, l.length_min, l.length_nominal};
    L.length_max[i] = LengthMax{i, l.length_max, l.length_nominal};
    L.theta[i] = ThetaNorm{i, l.theta_max};
  }
}

void set_trust_region(Problem* p, double bending_rad, double length_rel) noexcept {
  for (int i = 0; i < kNumSegments; ++i)
    p->step_scale.segment<3>(3 * i) << 1.0 / bending_rad, 1.0 / bending_rad, 1.0 / (length_rel * p->seg[i].length_nominal);
}

double cost_x(const Problem& p, const Vec9& x, const Vec9& x_prev) noexcept {
  const Vec9 y = x - x_prev;
  return y.cwiseProduct(y).dot(p.w);
}

void clamp_to_box(const Problem& p, Vec9* x) noexcept {
  p.limits.for_each([&](const auto& l, int) { l.project(x); });
}

double violation(const Problem& p, const Vec9& x, LimitRef* worst) noexcept {
  double sum = 0.0, top = 0.0;
  auto note = [&](double v, const LimitRef& ref) {
    if (!(v > 0.0)) return;
    sum += v;
    if (v > top) {
      top = v;
      if (worst) *worst = ref;
    }
  };
  p.limits.for_each([&](const auto& l, int) { note(l.scaled(x), l.ref()); });
  return sum;
}

namespace {

// At a bound (not fixed by the robot): its multiplier is signed.
bool at_bound(Held h) { return h == Held::kAtMax || h == Held::kAtMin; }
// +1 at length_max, -1 at length_min: the sign of the bound's multiplier.
double side_sign(Held h) { return h == Held::kAtMax ? 1.0 : h == Held::kAtMin ? -1.0 : 0.0; }

// The active set of one SQP run: held lengths and general rows (theta_max
// tangents, actuator limits).
struct ActiveSet {
  Held length_side[kNumSegments] = {Held::kFree, Held::kFree, Held::kFree};
  double length_bound[kNumSegments] = {0, 0, 0};  // [m] where a held length is held (the step moves it there)
  using Row = LimitRow;
  int n_rows = 0;
  std::array<Row, tuning::kMaxRows - 6> rows{};
  int held() const {
    return (length_side[0] != Held::kFree) + (length_side[1] != Held::kFree) + (length_side[2] != Held::kFree);
  }
  bool has(const LimitRef& ref) const {
    for (int k = 0; k < n_rows; ++k)
      if (same_limit(rows[k].ref, ref)) return true;
    return false;
  }
  void remove_row(int k) {
    for (int m = k; m + 1 < n_rows; ++m) rows[m] = rows[m + 1];
    --n_rows;
  }
};

// The equality-constrained QP of one active set: the two step parts and the
// multipliers of the rows (lambda_e + pull * lambda_y), in C's row order.
struct QpStep {
  Vec9 d_feas = Vec9::Zero();
  Vec9 d_opt = Vec9::Zero();
  Eigen::Matrix<double, tuning::kMaxRows, 1> lambda = Eigen::Matrix<double, tuning::kMaxRows, 1>::Zero();
  Vec9 CtLambda = Vec9::Zero();  // C^T lambda (for held-length multipliers)
  bool ok = false;
};

// Ct = C^T (9 x N): each constraint row is a contiguous column, so every
// product below is a contiguous dot or axpy of 9. y is null for the
// feasibility step alone (d_opt, C^T lambda left zero).
template <int N>
QpStep solve_qp_n(const Eigen::Matrix<double, 9, N>& Ct, const Eigen::Matrix<double, N, 1>& e, const Vec9& D,
                  const Vec9* y, double damping_rel, bool pull) {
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
  for (int i = 0; i < N; ++i) z_feas[i] = e(i);
  ldlt_solve<N>(L, inv_d, z_feas);
  if (y) {
    PCC_UNROLL
    for (int i = 0; i < N; ++i) z_opt[i] = Ct.col(i).dot(*y);
    ldlt_solve<N>(L, inv_d, z_opt);
  }
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> lambda_feas(z_feas);
  s.d_feas.noalias() = CDt * lambda_feas;
  s.lambda.template head<N>() = lambda_feas;
  s.ok = true;
  if (!y) return s;  // the feasibility step alone
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> lambda_opt(z_opt);
  if (pull) s.lambda.template head<N>() += lambda_opt;
  s.d_opt.noalias() = CDt * lambda_opt;
  s.d_opt -= *y;
  s.CtLambda.noalias() = Ct * s.lambda.template head<N>();
  return s;
}

// W^-1 restricted to the free coordinates (zero on held lengths).
Vec9 free_metric(const Problem& p, const ActiveSet& as) {
  Vec9 D = p.w_inv;
  for (int i = 0; i < kNumSegments; ++i)
    if (as.length_side[i] != Held::kFree) D(3 * i + 2) = 0.0;
  return D;
}

// Builds C, e for the active set and dispatches on the row count (the
// metric is W^-1 on the free coordinates). y null: the feasibility step
// alone (restoration, damped steps), without the pull's half.
QpStep solve_qp(const Problem& p, const Mat69& A_scaled, const Vec6& r_scaled, const ActiveSet& as, const Vec9& x,
                const Vec9* y, double damping_rel, bool pull) {
  const Vec9 D = free_metric(p, as);
  // Held lengths move to their bound within this step: d_k = delta_k, and
  // the free part of the step sees the rest, e - C delta.
  Vec9 delta = Vec9::Zero();
  bool moved = false;
  for (int i = 0; i < kNumSegments; ++i)
    if (as.length_side[i] != Held::kFree) {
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
    if (as.length_side[i] != Held::kFree) y(3 * i + 2) = 0.0;
  return y;
}


// The active rows re-linearised at x by their limits (theta_max: u = b / |b|
// where |b| is above kThetaTangentFrom of theta_max; actuator rows are
// linear and stay).
void relinearise_rows(const Problem& p, const Vec9& x, ActiveSet* as) {
  for (int k = 0; k < as->n_rows; ++k) {
    LimitRow& row = as->rows[k];
    p.limits.visit(row.limit, [&](const auto& l) {
      if constexpr (!std::decay_t<decltype(l)>::kSimpleBound) l.relinearise(x, tuning::kThetaTangentFrom, &row);
    });
  }
}

// The multiplier mu >= 0 (at a KKT point) of the bound segment i's length is
// held at (kAtMax or kAtMin), from the QP's C^T lambda and the pull term W y_k.
double held_length_multiplier(const Problem& p, const ActiveSet& as, const QpStep& qp, int i, const Vec9& x_prev,
                              bool with_pull) {
  const double pull_term = with_pull ? p.w(3 * i + 2) * (as.length_bound[i] - x_prev(3 * i + 2)) : 0.0;
  return side_sign(as.length_side[i]) * (qp.CtLambda(3 * i + 2) - pull_term);
}

// How many limits an active set holds (held lengths at a bound, then its
// rows), and the first of them (kNone when there is none).
int count_active(const ActiveSet& as, LimitRef* first) {
  *first = LimitRef{};
  int held = 0;
  for (int i = 0; i < kNumSegments; ++i) {
    const Held side = as.length_side[i];
    if (!at_bound(side)) continue;
    if (held++ == 0) *first = LimitRef{side == Held::kAtMax ? LimitRef::Kind::kLengthMax : LimitRef::Kind::kLengthMin, i};
  }
  if (held == 0 && as.n_rows > 0) *first = as.rows[0].ref;
  return held + as.n_rows;
}

// The limits x sits on (within kActiveTolerance) as an active set: lengths
// held where they are, theta_max tangent rows, actuator rows.
ActiveSet active_set_at(const Problem& p, const Vec9& x) {
  ActiveSet as;
  for (int i = 0; i < kNumSegments; ++i) {
    as.length_bound[i] = x(3 * i + 2);
    if (p.fixed_length[i]) as.length_side[i] = Held::kFixed;
  }
  p.limits.for_each([&](const auto& l, int k) {
      using L = std::decay_t<decltype(l)>;
      if (!l.on(x, tuning::kActiveTolerance)) return;
      if constexpr (L::kSimpleBound) {
        Held& side = as.length_side[l.segment];
        if (side == Held::kFree || (side == Held::kAtMin && l.side == Held::kAtMax)) side = l.side;  // max first
      } else if (as.n_rows < tuning::kMaxRows - 6) {
        LimitRow row = l.active_row(x);
        row.limit = k;
        as.rows[as.n_rows++] = row;
      }
  });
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
    if (at_bound(as.length_side[i])) worst = std::min(worst, held_length_multiplier(p, as, qp, i, x_prev, true));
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
    // The row's limit at x (theta_max: the tangent of its circle there).
    Row9 g;
    double slack = 0.0;
    const bool ok = p.limits.visit(as.rows[k].limit, [&](const auto& l) {
      if constexpr (std::decay_t<decltype(l)>::kSimpleBound)
        return false;  // held lengths are not rows
      else
        return l.row_at(x, &g, &slack);
    });
    if (!ok || !(std::abs(slack) <= tuning::kActiveTolerance)) return false;
    CtLambda += qp.lambda(6 + k) * g.transpose();
    worst = std::min(worst, -qp.lambda(6 + k));
  }
  for (int i = 0; i < kNumSegments; ++i) {
    const Held side = as.length_side[i];
    if (!at_bound(side)) continue;
    if (!(std::abs(x(3 * i + 2) - as.length_bound[i]) <= tuning::kActiveTolerance)) return false;
    worst = std::min(worst, side_sign(side) * (CtLambda(3 * i + 2) - p.w(3 * i + 2) * (as.length_bound[i] - x_prev(3 * i + 2))));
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

bool exact_at(const Evaluation& ev, double tol_position, double tol_orientation) {
  return exact_within(ev.position_error, ev.orientation_error, tol_position, tol_orientation);
}

// The active set a run starts with: a warm start's, and a walk in clamped
// onto the limits, the limits x0 sits on (a tracking step along a limit
// keeps it: no pass to re-add it each solve; one whose multiplier has the
// wrong sign is released by the first pass); a search run's, only the
// robot's fixed lengths. Held lengths are held exactly at their bound.
ActiveSet initial_active_set(const Problem& p, const Vec9& x0, Run run) {
  ActiveSet as;
  if (run == Run::kWarmStart || run == Run::kFromLimits) {
    as = active_set_at(p, x0);
  } else {
    for (int i = 0; i < kNumSegments; ++i)
      if (p.fixed_length[i]) as.length_side[i] = Held::kFixed;
  }
  for (int i = 0; i < kNumSegments; ++i) {
    const Held side = as.length_side[i];
    if (side != Held::kFree) as.length_bound[i] = side == Held::kAtMax ? p.seg[i].length_max : p.seg[i].length_min;
  }
  return as;
}

// The least-J iterate that was exact within the limits: an SQP run that
// stalls or is cut after leaving the solution set (a polish from an exact
// member, a restart) answers with it rather than with nothing.
struct KeptIterate {
  Vec9 x = Vec9::Zero();
  Evaluation ev{};
  double J = INFINITY;
  void offer(const Problem& p, const Vec9& xk, const Evaluation& evk, const Vec9& x_prev) {
    if (!exact_within(evk.position_error, evk.orientation_error)) return;
    const double Jk = cost_x(p, xk, x_prev);
    if (Jk < J && violation(p, xk) <= tuning::kWithinLimits) x = xk, ev = evk, J = Jk;
  }
};

// Which active limit a pass releases (the most negative multiplier).
enum class Release : std::uint8_t { kNone, kHeldLength, kRow };
// The limit a step crosses most (the pass adds it).
struct CrossedLimit {
  int limit = -1;        // its object in Problem::limits; -1: none
  double amount = 0.0;   // by how much, scaled to its size
};

// Whether limit l is in the active set already (a held length, or a row).
template <typename L>
bool is_active(const L& l, const ActiveSet& as) {
  if constexpr (L::kSimpleBound)
    return as.length_side[l.segment] != Held::kFree;
  else
    return as.has(l.ref());
}

// The limit not yet active that x + delta crosses most.
CrossedLimit worst_crossing(const Problem& p, const ActiveSet& as, const Vec9& x, const Vec9& delta) {
  CrossedLimit c;
  const Vec9 x_next = x + delta;
  p.limits.for_each([&](const auto& l, int k) {
    if (is_active(l, as)) return;
    const double v = l.scaled(x_next);
    if (v > c.amount) c = CrossedLimit{k, v};
  });
  return c;
}

// The ratio test: the share t in [0, 1] of delta that stays within the free
// lengths' bounds and the linear limits.
double ratio_to_limits(const Problem& p, const ActiveSet& as, const Vec9& x, const Vec9& delta) {
  double t = 1.0;
  p.limits.for_each([&](const auto& l, int) {
    using L = std::decay_t<decltype(l)>;
    if constexpr (L::kSimpleBound)
      if (as.length_side[l.segment] != Held::kFree) return;
    t = std::min(t, l.ratio(x, delta));
  });
  return t;
}

// The active limit whose multiplier is most negative (below
// -kMultiplierTolerance) and not released before in this iteration.
Release worst_multiplier(const Problem& p, const ActiveSet& as, const QpStep& qp, const Vec9& x_prev, bool with_pull,
                         const bool* released, int* index) {
  double worst_mu = -tuning::kMultiplierTolerance;
  Release which = Release::kNone;
  for (int i = 0; i < kNumSegments; ++i) {
    if (!at_bound(as.length_side[i])) continue;
    const double mu = held_length_multiplier(p, as, qp, i, x_prev, with_pull);
    if (mu < worst_mu && !released[i]) worst_mu = mu, which = Release::kHeldLength, *index = i;
  }
  for (int k = 0; k < as.n_rows; ++k) {
    const double mu = -qp.lambda(6 + k);
    if (mu < worst_mu && !released[kNumSegments + k]) worst_mu = mu, which = Release::kRow, *index = k;
  }
  return which;
}

// One iteration's step and the active set it ends with.
struct Step {
  QpStep qp;
  Vec9 delta = Vec9::Zero();  // d_feas, plus d_opt with the pull
  bool released_any = false;
  double secant_factor = 1.0;  // != 1: the full pull step is also tried scaled by it (globalise, tuning::kSecant*)
};

// ---- sqp_step: the QP of the current active set, releasing limits whose
// multiplier has the wrong sign and adding the limit a step crosses most,
// until the step crosses none (or a pass cap, or no room for another
// equality: then the step is shortened to the first limit it meets) ----
Step active_set_step(const Problem& p, const Mat69& A, const Vec6& r, const Vec9& x, const Vec9& x_prev,
                     bool with_pull, ActiveSet* as, LimitRef* blocking) {
  Step st;
  bool released[kNumSegments + tuning::kMaxRows] = {false};  // per-iteration anti-cycling
  for (int pass = 0; pass < tuning::kActiveSetPasses; ++pass) {
    relinearise_rows(p, x, as);
    const Vec9 y = free_pull(*as, x, x_prev);
    st.qp = solve_qp(p, A, r, *as, x, &y, 0.0, with_pull);
    if (!st.qp.ok) return st;
    int index = 0;
    const Release release = worst_multiplier(p, *as, st.qp, x_prev, with_pull, released, &index);
    if (release != Release::kNone) {
      if (release == Release::kHeldLength) as->length_side[index] = Held::kFree;
      if (release == Release::kRow) as->remove_row(index);
      released[release == Release::kHeldLength ? index : kNumSegments + index] = true;
      st.released_any = true;
      continue;
    }
    st.delta = st.qp.d_feas + (with_pull ? st.qp.d_opt : Vec9::Zero());
    const double tr = trust_units(p, st.delta);
    if (tr > 1.0) {
      st.qp.d_feas /= tr;
      st.qp.d_opt /= tr;
      st.delta /= tr;
    }
    const CrossedLimit c = worst_crossing(p, *as, x, st.delta);
    if (c.limit < 0 || c.amount <= tuning::kCrossingNoise) return st;
    const bool room = 6 + as->n_rows + as->held() < 9;  // a tenth equality would over-determine the step
    // The crossed limit joins the active set: a length is held at its bound
    // (the step ends on it), another limit becomes a row.
    const bool added = p.limits.visit(c.limit, [&](const auto& l) {
      if constexpr (std::decay_t<decltype(l)>::kSimpleBound) {
        if (!room) return false;
        as->length_bound[l.segment] = l.bound;
        as->length_side[l.segment] = l.side;
      } else {
        if (!room || as->n_rows >= tuning::kMaxRows - 6) return false;
        LimitRow row = l.crossing_row(x, st.delta, tuning::kOnThetaMax);
        row.limit = c.limit;
        as->rows[as->n_rows++] = row;
      }
      *blocking = l.ref();
      return true;
    });
    if (added) continue;
    // No room for another equality: shorten the step to where it meets the
    // limit (a ratio test) and take it.
    const double t = ratio_to_limits(p, *as, x, st.delta);
    st.qp.d_feas *= t;
    st.qp.d_opt *= t;
    st.delta *= t;
    return st;
  }
  return st;
}

// What one SQP run carries from iteration to iteration.
struct RunContext {
  const Problem& p;
  const Vec9& x_prev;
  const Frame& target;
  std::int64_t deadline_ns;
  Run run;
  double floor;         // the convergence target (half the tolerances), scaled like the residual
  double feasible_bar;  // a tenth of the acceptance bar, scaled like the residual
  bool past_deadline() const { return detail::past_deadline(deadline_ns); }
};

// The KKT test of this linearisation, when the step to the KKT point is
// below kConvergedStep (the distance to it is of the step's order): exact
// already, stop; otherwise take the step (within the active set's limits by
// construction) and stop when the result is exact (the next step would be of
// its square in the pose and a small multiple of it in J): one FK without a
// Jacobian and no further QP. The certificate is this linearisation's (what
// certify() would recompute): no multiplier was released in this pass, so
// all are signed right. True when the run has converged (a is final).
bool converged_at_step(const RunContext& R, const ActiveSet& as, const Step& st, double res0, bool exact_now, Attempt* a) {
  Certificate c;
  LimitRef binding;
  fill_certificate(R.p, as, st.qp, a->x, R.x_prev, &c, &binding);
  // Only when this linearisation certifies (a step below the bar can still
  // be large against a small |x - x'|: then iterate on).
  if (!(c.stationarity <= tuning::kStationarityTolerance)) return false;
  bool done = exact_now;
  if (!done) {
    // The certificate is then an upper estimate for the point one tiny step on.
    Vec9 x_last = a->x + st.delta;
    clamp_to_box(R.p, &x_last);
    // Deferred only where the linearisation is consistent: a step this small
    // can only close a residual of its order (a larger one with a vanishing
    // step is a limit blocking the pose, not convergence).
    if (R.run == Run::kWarmStart && res0 <= tuning::kDeferredResidual * tuning::kConvergedStep) {
      a->x = x_last;
      a->pose_unchecked = true;
      done = true;
    } else {
      Evaluation last;
      evaluate(x_last, R.target, &last, false);
      done = exact_at(last, R.p.tol_position, R.p.tol_orientation);
      if (done) a->x = x_last, a->ev = last;
      // At the rounding floor: certified, exact to the acceptance bar, and
      // the step no longer lowers the residual (this configuration's FK does
      // not resolve the convergence target: iterating on only repeats the
      // step, and the run would end unconverged, with no answer for later
      // runs to arrive at).
      if (!done) done = exact_within(a->ev.position_error, a->ev.orientation_error) &&
                        !(scaled_residual(R.p, last) < tuning::kResidualDecrease * res0);
    }
  }
  if (!done) return false;
  a->converged = true;
  a->certificate = c;
  a->binding = binding;
  a->has_certificate = true;
  return true;
}

// Restores a trial a long tangent step took off the curved solution set
// with at most kRestoreSteps minimum-norm Newton steps at the fixed active
// set (held lengths stay where the trial put them: a short trial stops them
// short of their bounds; theta_max rows are re-linearised at the trial, so
// it is Newton on |b| = theta_max, not on the old tangent). Returns the
// trial's scaled residual.
double restore(const RunContext& R, const ActiveSet& as, double res, Vec9* x_try, Evaluation* trial) {
  for (int k = 0; k < tuning::kRestoreSteps && res > R.feasible_bar; ++k) {
    if (R.past_deadline()) break;
    if (!trial->has_jacobian) evaluate(*x_try, R.target, trial, true);
    Mat69 At;
    Vec6 rt;
    scaled_rows(R.p, *trial, &At, &rt);
    ActiveSet as_fix = as;
    for (int i = 0; i < kNumSegments; ++i)
      if (at_bound(as_fix.length_side[i])) as_fix.length_bound[i] = (*x_try)(3 * i + 2);
    relinearise_rows(R.p, *x_try, &as_fix);
    const QpStep fix = solve_qp(R.p, At, rt, as_fix, *x_try, nullptr, 0.0, false);
    if (!fix.ok) break;
    *x_try += fix.d_feas;
    clamp_to_box(R.p, x_try);
    evaluate(*x_try, R.target, trial, true);
    res = scaled_residual(R.p, *trial);
  }
  return res;
}

// The point an iteration moves to. Its evaluation is one of the run's two
// trial buffers (an Evaluation is 600 bytes: trials are evaluated in place,
// not copied around); null when it is the start itself.
struct Trial {
  Vec9 x = Vec9::Zero();
  Evaluation* ev = nullptr;
  double res = INFINITY;    // its scaled residual
  bool moved = false;       // a trial met the bar (or restored with lower J)
  bool taken_full = false;  // the full step (alpha = 1) was taken
  bool full_pull = false;   // the full pull (alpha = 1) was taken, restored or not
};

// The full pull step from a feasible point scaled by st.secant_factor,
// restored onto the solution set: taken instead of `plain` (the full step's
// accepted trial) when it is feasible there, within every limit (the
// active-set step's ratio test saw only the plain step), and lower in the
// merit J + mu res (tuning::kSecantMeritWeight): both are within the
// feasibility bar, where J alone rewards the trial that strays further off
// the solution set.
Trial secant_if_better(const RunContext& R, const ActiveSet& as, const Step& st, const Vec9& x, const Trial& plain,
                       Evaluation* trial) {
  Vec9 x_try = x + st.secant_factor * (st.qp.d_feas + st.qp.d_opt);
  clamp_to_box(R.p, &x_try);
  evaluate(x_try, R.target, trial, false);
  double res = scaled_residual(R.p, *trial);
  if (res <= R.p.restore_from) res = restore(R, as, res, &x_try, trial);  // no step when already feasible
  const double mu = tuning::kSecantMeritWeight * st.qp.lambda.head<6>().norm();
  const double merit = cost_x(R.p, x_try, R.x_prev) + mu * res;
  const double merit_plain = cost_x(R.p, plain.x, R.x_prev) + mu * plain.res;
  if (res <= R.feasible_bar && merit < merit_plain && violation(R.p, x_try) <= tuning::kWithinLimits)
    return Trial{x_try, trial, res, true, false, false};
  return plain;
}

// ---- globalise: the full step (alpha = 1) on ordinary tracking steps.
// Otherwise the pull is shortened until a trial meets the residual bar or,
// from a feasible point, restores to the solution set with lower J (a
// feasible descent, which converges where the plain Gauss-Newton projection
// overshoots; a full pull that continues the last one linearly is also
// tried at its secant length, secant_if_better); if no pull helps, the pure
// feasibility step is damped Levenberg-Marquardt style (near the straight
// pose, where A loses rank).
// Trials after the first skip the Jacobian; the caller computes it once for
// the trial kept. ----

// The pull's trials: alpha = 1, then half the last alpha or, from the
// solution set, less where the residual's growth predicts the restoration
// bar (kCurvatureTrial). A trial taken (moved), or the start.
Trial pull_trials(const RunContext& R, const ActiveSet& as, const Step& st, const Attempt& a, double res0,
                  bool feasible_now, double accept, Evaluation (&buffer)[2]) {
  const Problem& p = R.p;
  const double J0 = cost_x(p, a.x, R.x_prev);
  const double bar = std::max(accept, R.floor);
  Evaluation* trial = &buffer[0];
  // A step the ratio test cut to nothing leaves every pull trial at the
  // start, which cannot cut the residual: straight to the damped steps.
  const bool no_step = !feasible_now && res0 > R.floor && st.qp.d_feas.isZero(0.0) && st.qp.d_opt.isZero(0.0);
  double alpha = 1.0, next_alpha = 0.5, res_last = INFINITY;
  for (int ls = 0; !no_step && ls < tuning::kPullTrials; ++ls, alpha = next_alpha) {
    // A trial with restoration costs up to kRestoreSteps evaluations and
    // QPs: the budget is checked between trials, not only per iteration.
    if (ls > 0 && R.past_deadline()) break;
    // From a feasible point d_feas is the move of newly held lengths to their
    // bounds (the rest of it is ~0): it is scaled with the pull, or a short
    // trial would still carry the whole move and never restore.
    Vec9 x_try = feasible_now ? Vec9(a.x + alpha * (st.qp.d_feas + st.qp.d_opt))
                              : Vec9(a.x + st.qp.d_feas + alpha * st.qp.d_opt);
    clamp_to_box(p, &x_try);
    evaluate(x_try, R.target, trial, ls == 0);
    double res = scaled_residual(p, *trial);
    next_alpha = 0.5 * alpha;
    if (feasible_now && res > 0.0)  // the pull is tangent there: the residual grows as alpha^2
      next_alpha = std::min(next_alpha, alpha * tuning::kCurvatureTrial * std::sqrt(tuning::kRestoreFromShort / res));
    bool taken = res <= bar;
    // From outside, two trials that fail predict (linearly in alpha) the
    // residual at alpha = 0: above the bar, no shorter pull meets it.
    if (!feasible_now && !taken && ls > 0 && 2.0 * res - res_last > bar) break;
    res_last = res;
    const bool full = taken && ls == 0;
    if (!taken && feasible_now && res <= (ls == 0 ? p.restore_from : tuning::kRestoreFromShort)) {
      res = restore(R, as, res, &x_try, trial);
      taken = res <= R.feasible_bar && cost_x(p, x_try, R.x_prev) < J0 * (1.0 - tuning::kFeasibleDescent);
    }
    if (!taken) continue;
    if (ls == 0 && st.secant_factor != 1.0)
      return secant_if_better(R, as, st, a.x, Trial{x_try, trial, res, true, full, true}, &buffer[1]);
    return Trial{x_try, trial, res, true, full, ls == 0};
  }
  return Trial{a.x, nullptr, res0, false, false};
}

Trial globalise(const RunContext& R, const ActiveSet& as, const Step& st, const Mat69& A, const Vec6& r, const Attempt& a,
                double res0, bool feasible_now, bool with_pull, Evaluation (&buffer)[2]) {
  const Problem& p = R.p;
  const double accept = feasible_now ? R.feasible_bar : tuning::kResidualDecrease * res0;
  if (with_pull) {
    const Trial t = pull_trials(R, as, st, a, res0, feasible_now, accept, buffer);
    if (t.moved) return t;
  }
  Trial best{a.x, nullptr, res0, false, false};
  int free_buffer = 0;  // the buffer the next trial is evaluated into (the other may hold the best)
  Evaluation* trial = &buffer[free_buffer];
  double damping = tuning::kRegularisationFallback;
  for (int ls = 0; ls < tuning::kDampedTrials; ++ls, damping *= 100.0) {
    if (ls > 0 && R.past_deadline()) break;
    const QpStep damped = ls == 0 && !with_pull ? st.qp : solve_qp(p, A, r, as, a.x, nullptr, damping, false);
    if (!damped.ok) continue;
    Vec9 d = damped.d_feas;
    const double tr = trust_units(p, d);
    if (tr > 1.0) d /= tr;
    Vec9 x_try = a.x + d;
    clamp_to_box(p, &x_try);
    evaluate(x_try, R.target, trial, ls == 0 && !with_pull);  // the plain Newton step is usually taken
    const double res = scaled_residual(p, *trial);
    if (res < best.res) {  // kept: the next trial goes to the other buffer
      best.x = x_try, best.ev = trial, best.res = res;
      free_buffer ^= 1;
      trial = &buffer[free_buffer];
    }
    if (res <= std::max(accept, R.floor)) {
      best.moved = true;
      return best;
    }
  }
  return best;
}

// After the step: a warm start exact after it is certified by this
// iteration's multipliers, the next QP is not needed (after a predictor that
// was a little off, this saves the second iteration); the full step, this
// small, from an exact point has converged (the next one would be of its
// square). True when the run stops (converged, or at its rounding floor).
bool converged_after_step(const RunContext& R, const ActiveSet& as, const Step& st, const Trial& t, double taken,
                          double res0, bool with_pull, Attempt* a) {
  const bool exact = exact_at(a->ev, R.p.tol_position, R.p.tol_orientation);
  if (R.run == Run::kWarmStart && with_pull && exact) {
    Certificate c;
    LimitRef binding;
    if (certify_by_multipliers(R.p, as, st.qp, a->x, a->ev, R.x_prev, &c, &binding)) {
      a->converged = true;
      a->certificate = c;
      a->binding = binding;
      a->has_certificate = true;
      return true;
    }
  }
  if (!(t.taken_full && taken < tuning::kConvergedStep * tuning::kTinyFullStep)) return false;
  if (exact) {
    a->converged = true;
    return true;
  }
  // At the rounding floor: exact to the acceptance bar, and the step no
  // longer lowers the residual (the tolerances are finer than this
  // configuration's FK resolves: iterating on only repeats the step, to the
  // iteration cap). The run stops there, not converged: no KKT test ran.
  return with_pull && !(t.res < tuning::kResidualDecrease * res0) &&
         exact_within(a->ev.position_error, a->ev.orientation_error);
}

// The end of a run: feasible (exact to the acceptance bar, within limits),
// its J, or, ended outside, the best exact in-limit iterate seen (no
// certificate).
void finish_run(const RunContext& R, const KeptIterate& kept, Attempt* a) {
  a->feasible = (a->pose_unchecked || exact_within(a->ev.position_error, a->ev.orientation_error)) &&
                violation(R.p, a->x) <= tuning::kWithinLimits;
  a->cost = cost_x(R.p, a->x, R.x_prev);
  if (!a->feasible && kept.J < INFINITY) {
    a->pose_unchecked = false;
    a->x = kept.x;
    a->ev = kept.ev;
    a->cost = kept.J;
    a->feasible = true;
    a->has_certificate = false;
  }
#ifdef PCC_SOLVER_TRACE
  LimitRef w;
  const double v = violation(R.p, a->x, &w);
  std::fprintf(stderr, "end: feasible %d converged %d pos %.3e ori %.3e violation %.3e (%s %d) J %.6g\n", a->feasible,
               a->converged, a->ev.position_error, a->ev.orientation_error, v, to_string(w.kind), w.index, a->cost);
#endif
}

// Holding: x' itself is exact and J = 0, the global minimum: stationary with
// every multiplier zero.
void certify_hold(const Problem& p, Attempt* a) {
  a->converged = true;
  a->certificate.stationarity = 0.0;
  a->certificate.worst_multiplier = 0.0;
  a->certificate.active_limits = count_active(active_set_at(p, a->x), &a->binding);
  a->has_certificate = true;
}

// x within known.radius of an answer in `known`, or, on the solution set
// (`feasible`) with J no lower than one's, within kDescendingInto of it.
bool near_known(const Problem& p, const KnownAnswers& known, const Vec9& x, const Vec9& x_prev, bool feasible) {
  if (known.count == 0) return false;
  const double J = feasible && known.cost ? cost_x(p, x, x_prev) : -INFINITY;
  for (int k = 0; k < known.count; ++k) {
    const bool descending = known.cost && J >= known.cost[k];
    if (trust_units(p, x - known.x[k]) <= (descending ? std::max(known.radius, tuning::kDescendingInto) : known.radius))
      return true;
  }
  return false;
}

// The last full pull step taken from a feasible point, and which limits
// its active set held (Step::secant_factor).
struct LastPull {
  Vec9 d = Vec9::Zero();
  Held side[kNumSegments] = {Held::kFree, Held::kFree, Held::kFree};
  int n_rows = 0;
  LimitRef rows[tuning::kMaxRows - 6];
  bool valid = false;
  void record(bool full_pull, const Vec9& step, const ActiveSet& as) {
    valid = full_pull;
    if (!valid) return;
    d = step;
    for (int i = 0; i < kNumSegments; ++i) side[i] = as.length_side[i];
    n_rows = as.n_rows;
    for (int k = 0; k < as.n_rows; ++k) rows[k] = as.rows[k].ref;
  }
  bool same_set(const ActiveSet& as) const {
    bool same = n_rows == as.n_rows;
    for (int i = 0; i < kNumSegments; ++i) same = same && side[i] == as.length_side[i];
    for (int k = 0; same && k < n_rows; ++k) same = same_limit(rows[k], as.rows[k].ref);
    return same;
  }
  // How `step` continues d in the W metric: along = <step, d>_W, their
  // norms' product, rho = along / |d|^2. False for another active set or
  // a zero step.
  bool continues(const Problem& p, const ActiveSet& b, const Vec9& step, double* along, double* norms,
                 double* rho) const {
    if (!valid || !same_set(b)) return false;
    const Vec9 Wd = p.w.cwiseProduct(d);
    const double last2 = d.dot(Wd), now2 = step.dot(p.w.cwiseProduct(step));
    if (!(last2 > 0.0 && now2 > 0.0)) return false;
    *along = step.dot(Wd);
    *norms = std::sqrt(last2 * now2);
    *rho = *along / last2;
    return true;
  }
  // 1 / (1 - rho) when `step` continues d at the ratio rho
  // (tuning::kSecant*), else 1.
  double secant_factor(const Problem& p, const ActiveSet& b, const Vec9& step) const {
    double along, norms, rho;
    if (!continues(p, b, step, &along, &norms, &rho)) return 1.0;
    const bool aligned = std::abs(along) >= tuning::kSecantCosine * norms;
    if (!aligned || std::abs(rho) < tuning::kSecantRhoMin || rho < tuning::kSecantRhoLow || rho > tuning::kSecantRhoHigh)
      return 1.0;
    return 1.0 / (1.0 - rho);
  }
  // 1 / (1 - rho) when `step` continues d (W-metric cosine above
  // kHeadingCosine) at a ratio rho in (0, kSecantRhoHigh]: the run's steps
  // then sum to that many times `step`. Else 0.
  double heading_factor(const Problem& p, const ActiveSet& b, const Vec9& step) const {
    double along, norms, rho;
    if (!continues(p, b, step, &along, &norms, &rho)) return 0.0;
    const bool aligned = along >= tuning::kHeadingCosine * norms;
    return aligned && rho > 0.0 && rho <= tuning::kSecantRhoHigh ? 1.0 / (1.0 - rho) : 0.0;
  }
};

// A run on the solution set converging linearly (LastPull::heading_factor)
// whose steps, summed, end within kDescendingInto of a known minimum with J
// no higher than here: it would arrive there (docs/benchmarks.md,
// seventeenth session).
bool heads_into_known(const Problem& p, const KnownAnswers& known, const LastPull& last, const ActiveSet& as,
                      const Vec9& x, const Vec9& step, const Vec9& x_prev) {
  if (!known.has_minimum()) return false;
  const double f = last.heading_factor(p, as, step);
  if (!(f > 0.0)) return false;
  const Vec9 x_end = x + f * step;
  const double J = cost_x(p, x, x_prev);
  for (int k = 0; k < known.count; ++k)
    if (J >= known.cost[k] && trust_units(p, x_end - known.x[k]) <= tuning::kDescendingInto) return true;
  return false;
}

// A pull step from the solution set: true when the run heads into a known
// minimum (it has arrived); else st's secant factor for its full step.
bool pull_on_the_set(const Problem& p, const KnownAnswers& known, const LastPull& last, const ActiveSet& as,
                     const Vec9& x, const Vec9& x_prev, Step* st) {
  const Vec9 full = st->qp.d_feas + st->qp.d_opt;
  if (heads_into_known(p, known, last, as, x, full, x_prev)) return true;
  st->secant_factor = last.secant_factor(p, as, full);
  return false;
}

// One line per SQP iteration on stderr in a -DPCC_SOLVER_TRACE build.
void trace_iteration([[maybe_unused]] const Problem& p, [[maybe_unused]] int it, [[maybe_unused]] double res0,
                     [[maybe_unused]] double step_size, [[maybe_unused]] const ActiveSet& as,
                     [[maybe_unused]] const Step& st, [[maybe_unused]] bool with_pull,
                     [[maybe_unused]] const Vec9& x, [[maybe_unused]] const Vec9& x_prev) {
#ifdef PCC_SOLVER_TRACE
  std::fprintf(stderr, "it %d res %.3e step %.3e rows %d held %d rel %d pull %d J %.6g\n", it, res0, step_size,
               as.n_rows, as.held(), st.released_any, with_pull, cost_x(p, x, x_prev));
#endif
}

// When a run stops early: at a known answer (`arrived`), or off the
// solution set while a minimum is known (or in a warm start) with its
// residual stalled (kStalledRatio), or, a minimum known, falling too slowly
// to reach kOutrunBar in the iterations it has left.
struct EarlyStop {
  const KnownAnswers& known;
  Run run;
  double res_last = INFINITY;
  int slow = 0;
  int outside = 0;  // iterations in a row off the solution set
  bool stalled(double res0, bool feasible_now, int iterations_left) {
    const bool slower = !feasible_now && res0 > tuning::kStalledFloor && res0 > tuning::kStalledRatio * res_last;
    slow = slower ? slow + 1 : 0;
    const double rate = res0 / res_last;
    outside = feasible_now ? 0 : outside + 1;
    res_last = res0;
    if ((known.has_minimum() || run == Run::kWarmStart) && slow >= tuning::kStalledIterations) return true;
    return known.has_minimum() && outside > tuning::kOutrunAfter && rate < 1.0 &&
           res0 * std::pow(rate, iterations_left) > tuning::kOutrunBar;
  }
};

}  // namespace

Attempt sqp_solve(const Problem& p, const Vec9& x_prev, const Vec9& x0, const Frame& target, Pull pull,
                  int max_iterations, std::int64_t deadline_ns, Run run, KnownAnswers known) noexcept {
  const RunContext R{p, x_prev, target, deadline_ns, run,
                     tuning::kFloorShare * (p.tol_position * p.row_scale + p.tol_orientation),
                     tuning::kFeasibleShare * (tuning::kAcceptPosition_m * p.row_scale + tuning::kAcceptOrientation_rad)};
  Attempt a;
  a.x = x0;
  clamp_to_box(p, &a.x);  // start inside the box limits
  ActiveSet as = initial_active_set(p, a.x, run);
  evaluate(a.x, target, &a.ev, true);
  KeptIterate kept;
  Evaluation trial_buffer[2];
  EarlyStop stop{known, run};
  LastPull last;
  for (int it = 0; it < max_iterations; ++it) {
    if (R.past_deadline()) break;  // the solve's time budget is spent
    a.iterations = it + 1;
    const double res0 = scaled_residual(p, a.ev);
    const bool feasible_now = res0 <= R.feasible_bar;
    if (it > 0 && near_known(p, known, a.x, x_prev, feasible_now)) {
      a.arrived = true;
      break;
    }
    if (stop.stalled(res0, feasible_now, max_iterations - it)) break;
    kept.offer(p, a.x, a.ev, x_prev);
    const bool exact_now = exact_at(a.ev, p.tol_position, p.tol_orientation);
    if (exact_now && it == 0 && a.x == x_prev) {
      certify_hold(p, &a);
      break;
    }
    const bool with_pull = feasible_now || pull == Pull::kFromStart;
    Mat69 A;
    Vec6 r;
    scaled_rows(p, a.ev, &A, &r);
    Step st = active_set_step(p, A, r, a.x, x_prev, with_pull, &as, &a.blocking);
    if (!st.qp.ok) break;
    a.arrived = with_pull && feasible_now && pull_on_the_set(p, known, last, as, a.x, x_prev, &st);
    if (a.arrived) break;
    const double step_size = trust_units(p, st.delta);
    trace_iteration(p, it, res0, step_size, as, st, with_pull, a.x, x_prev);
    if (with_pull && !st.released_any && step_size < tuning::kConvergedStep &&
        converged_at_step(R, as, st, res0, exact_now, &a))
      break;
    const Trial t = globalise(R, as, st, A, r, a, res0, feasible_now, with_pull, trial_buffer);
    if (!t.moved && !(t.res < res0)) break;  // stalled: no trial helps (a cap, not convergence)
    last.record(with_pull && feasible_now && t.full_pull, t.x - a.x, as);
    const double taken = trust_units(p, t.x - a.x);
    if (t.ev) {  // else the start stays (a damped trial met a floor above the start's residual)
      if (!t.ev->has_jacobian) evaluate(t.x, target, t.ev, true);
      a.x = t.x, a.ev = *t.ev;
    }
    if (converged_after_step(R, as, st, t, taken, res0, with_pull, &a)) {
      a.iterations = it + 1;
      break;
    }
  }
  finish_run(R, kept, &a);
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
  const Vec9 y = free_pull(as, x, x_prev);
  const QpStep qp = solve_qp(p, A, r, as, x, &y, 0.0, true);
  fill_certificate(p, as, qp, x, x_prev, c, binding);
  const bool exact = exact_within(ev.position_error, ev.orientation_error);
  c->kkt = qp.ok && exact && violation(p, x) <= tuning::kWithinLimits && is_kkt_point(c->stationarity, c->worst_multiplier);
}

}  // namespace pcc::detail
