// Solver::solve: the phases in order (see solver.hpp). The numbers that tune
// them are in solver_internal.hpp (namespace tuning).
#include <pcc/kinematics.hpp>
#include <pcc/solver.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "global.hpp"
#include "solver_internal.hpp"

namespace pcc {

using detail::Attempt;
using detail::Best;
using detail::Pull;
using detail::Vec9;
namespace tuning = detail::tuning;

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::kOk: return "ok";
    case SolveStatus::kOutOfReach: return "out_of_reach";
    case SolveStatus::kNoSolutionInLimits: return "no_solution_in_limits";
    case SolveStatus::kInvalid: return "invalid";
    case SolveStatus::kBudgetExceeded: return "budget_exceeded";
    case SolveStatus::kSearchStopped: return "search_stopped";
    case SolveStatus::kInternalError: return "internal_error";
  }
  return "unknown";
}

const char* to_string(LimitRef::Kind k) {
  switch (k) {
    case LimitRef::Kind::kNone: return "none";
    case LimitRef::Kind::kLengthMin: return "length_min";
    case LimitRef::Kind::kLengthMax: return "length_max";
    case LimitRef::Kind::kThetaMax: return "theta_max";
    case LimitRef::Kind::kActuatorMin: return "displacement_min";
    case LimitRef::Kind::kActuatorMax: return "displacement_max";
  }
  return "unknown";
}

Configuration straight_configuration(const RobotModel& model) {
  Configuration q{};
  for (int i = 0; i < kNumSegments; ++i) q[i] = SegmentParams{0.0, 0.0, model.segments[i].length_nominal};
  return q;
}

int first_segment_beyond_limits(const RobotModel& model, const Configuration& q, double slack) {
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = model.segments[i];
    if (!(q[i].theta >= 0.0 && q[i].theta <= l.theta_max + slack)) return i;
    if (!(q[i].length >= l.length_min - slack && q[i].length <= l.length_max + slack)) return i;
  }
  return -1;
}

bool within_limits(const RobotModel& model, const Configuration& q, double slack) {
  if (first_segment_beyond_limits(model, q, slack) >= 0) return false;
  for (int i = 0; i < kNumSegments; ++i)
    if (!(q[i].phi > -M_PI - slack && q[i].phi <= M_PI + slack)) return false;
  return true;
}

Solver::Solver(const RobotModel& model, const SolverOptions& options, const ActuatorModel& actuators)
    : model_(model),
      options_(options),
      actuators_(actuators),
      problem_(std::make_shared<const detail::Problem>(detail::make_problem(model, options, actuators))),
      root_problems_(problem_->all_fixed
                         ? std::make_shared<const detail::RootProblems>(detail::derive_root_problems(*problem_))
                         : nullptr) {}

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

bool finite_config(const Configuration& q) {
  for (const auto& s : q)
    if (!std::isfinite(s.theta) || !std::isfinite(s.phi) || !std::isfinite(s.length) || !(s.length > 0.0)) return false;
  return true;
}

// validate: the target and the previous configuration. Returns false with the
// reason written when they are unusable.
bool validate(const TargetPose& target, const Configuration& previous, char* reason, std::size_t size) {
  if (!target.p_BT.allFinite() || !target.q_BT.coeffs().allFinite()) {
    std::snprintf(reason, size, "target has a non-finite position or orientation");
    return false;
  }
  const double qn = target.q_BT.norm();
  if (!(std::abs(qn - 1.0) <= tuning::kQuaternionNorm)) {
    std::snprintf(reason, size, "orientation quaternion has norm %.6g (must be within %g of 1)", qn,
                  tuning::kQuaternionNorm);
    return false;
  }
  if (!finite_config(previous)) {
    std::snprintf(reason, size, "previous configuration is non-finite or has a length <= 0");
    return false;
  }
  return true;
}

// "segment 2 theta_max (3.14159 rad)", "actuator t2.1 displacement_min (-0.01 m)":
// the description of the limit `ref` names, by its object.
int describe(const LimitRef& ref, const detail::Problem& p, const ActuatorModel& act, char* out, std::size_t size) {
  int n = -1;
  p.limits.for_each([&](const auto& l, int) {
    if (n < 0 && detail::same_limit(l.ref(), ref)) n = l.describe(act, out, size);
  });
  return n >= 0 ? n : std::snprintf(out, size, "none");
}

// The published form of a solution x: (theta, phi, L), kept within the limits
// of `clamp_to` (when given) against conversion rounding, and its errors by
// the library's FK (the independent check every answer passes). True when it
// is exact.
bool publishable(const RobotModel* clamp_to, const Vec9& x, const Frame& goal, Configuration* q,
                 double* position_error, double* orientation_error) {
  *q = from_bending_vector(x);
  for (int i = 0; clamp_to && i < kNumSegments; ++i) {
    const SegmentLimits& l = clamp_to->segments[i];
    (*q)[i].theta = std::min((*q)[i].theta, l.theta_max);
    (*q)[i].length = std::clamp((*q)[i].length, l.length_min, l.length_max);
  }
  std::array<Frame, kNumSegments + 1> tips;
  forward_kinematics(q->data(), kNumSegments, tips.data());
  *position_error = (tips[kNumSegments].p - goal.p).norm();
  *orientation_error = detail::rotation_error(tips[kNumSegments].R, goal.R).norm();
  return detail::exact_within(*position_error, *orientation_error);
}

// to_bending_vector(q), and each segment's (cos phi, sin phi).
Vec9 bending_and_direction(const Configuration& q, Vec2* dir) {
  Vec9 x;
  for (int i = 0; i < kNumSegments; ++i) {
    dir[i] = Vec2(std::cos(q[i].phi), std::sin(q[i].phi));
    x.segment<3>(3 * i) << q[i].theta * dir[i], q[i].length;
  }
  return x;
}

// to_bending_vector(q) for q near a configuration q_ref whose directions
// dir_ref are known (the answers before previous on a stream): a segment's
// direction is dir_ref turned by the small phi difference, whose cos and sin
// are series exact in double below kSeriesAngle (the next terms are below
// 1e-17), instead of a sincos each; sincos beyond it. Also q's directions.
Vec9 bending_near(const Configuration& q, const Configuration& q_ref, const Vec2* dir_ref, Vec2* dir) {
  constexpr double kSeriesAngle = 0.05;  // [rad]: d^9 / 9! < 6e-18
  Vec9 x;
  for (int i = 0; i < kNumSegments; ++i) {
    double d = q[i].phi - q_ref[i].phi;  // both in (-pi, pi]
    if (d > M_PI) d -= 2.0 * M_PI;
    if (d <= -M_PI) d += 2.0 * M_PI;
    if (std::abs(d) <= kSeriesAngle) {
      const double d2 = d * d;
      const double s = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
      const double c = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
      const Vec2& r = dir_ref[i];
      dir[i] = Vec2(c * r.x() - s * r.y(), s * r.x() + c * r.y());
    } else {
      dir[i] = Vec2(std::cos(q[i].phi), std::sin(q[i].phi));
    }
    x.segment<3>(3 * i) << q[i].theta * dir[i], q[i].length;
  }
  return x;
}

// The point the solver's J is measured from. With solver.posture,
// J(x; x') + w J(x; x_posture) = (1 + w) J(x; x_anchor) + a constant, where
// x_anchor = (x' + w x_posture) / (1 + w) (J is one quadratic form W in x):
// least change from x_anchor is least change plus the pull toward the posture.
Vec9 objective_anchor(const detail::Problem& p, const Vec9& x_prev) {
  const double w = p.posture_weight;
  return w > 0.0 ? Vec9((x_prev + w * p.x_posture) / (1.0 + w)) : x_prev;
}

// The better of two attempts: exact within limits first, then lower J.
void keep_better(const Attempt& a, Attempt* best) {
  if (a.feasible && (!best->feasible || a.cost < best->cost)) *best = a;
}

}  // namespace

namespace {

// The state of one solve, shared by its phases (below, in the order
// Solver::solve runs them). Everything is on the stack: no allocation.
struct Search {
  Search(const detail::Problem& problem, const detail::RootProblems* root_problems, const RobotModel& m,
         const SolverOptions& o, const ActuatorModel& a)
      : p(problem), root_problems(root_problems), model(m), options(o), actuators(a) {}
  const detail::Problem& p;
  const detail::RootProblems* root_problems;  // all-inextensible robots' (else null)
  const RobotModel& model;
  const SolverOptions& options;
  const ActuatorModel& actuators;
  std::int64_t t0 = 0;
  std::int64_t deadline = 0;  // CLOCK_MONOTONIC [ns] past which the search stops; 0: no budget
  Frame goal{};
  Vec2 dir_prev[kNumSegments] = {};  // (cos phi, sin phi) of previous, reused by the predictor
  Vec9 x_prev = Vec9::Zero();   // previous in bending coordinates
  // Every phase minimises J from x_anchor (x' itself without a posture) and
  // starts from x' as before.
  Vec9 x_anchor = Vec9::Zero();
  SolveResult res;
  Attempt best;               // the best answer so far: exact within limits first, then lower J
  LimitRef blocking{};        // the limit that blocks, for a refusal
  bool complete = true;       // the stages were not cut by the budget (the cap: saw_everything())
  bool global_stage_due = false;  // the only phase the budget stops (the warm start is not cut by it)
  bool warm_started = false;      // warm_track ran (far targets of an inextensible robot skip it first)
  bool out_of_iterations = false;
  int polishes = 0;  // SQP runs of the global stage so far
  // The converged minima within the limits found so far (the best among
  // them): a polish that arrives at one stops.
  Vec9 minima_x[tuning::kKnownMinima];
  double minima_cost[tuning::kKnownMinima] = {};
  int minima = 0;
  // The warm start's published form, checked once (Run::kWarmStart leaves
  // the FK of its last, tiny step to it) and kept for the publish when it
  // stays the answer.
  Configuration q_checked{};
  Vec9 x_checked = Vec9::Constant(NAN);
  double position_checked = 0.0, orientation_checked = 0.0;
  // The dense family pass's nearest member per cell, for refine_in_family
  // (empty until that pass runs: nothing is initialised on the tracking path).
  detail::NearestCells dense_cells;

  bool out_of_time() const { return detail::past_deadline(deadline); }
  // The search saw everything it was meant to: not cut by the budget, and
  // not by max_total_iterations (a run given the last of them was cut too,
  // even when no run after it was refused).
  bool saw_everything() const { return complete && !out_of_iterations && res.iterations < p.max_total_iterations; }
  bool may_go_on() const { return !out_of_time() && !out_of_iterations; }
  // SolverOptions::max_total_iterations bounds the work of all phases: each
  // SQP run gets what is left.
  int cap(int wanted) const { return std::min(wanted, p.max_total_iterations - res.iterations); }
  // The change from previous (the jump test, the published cost): J from x'.
  double step_cost(const Attempt& a) const { return p.posture_weight > 0.0 ? detail::cost_x(p, a.x, x_prev) : a.cost; }
  SolveResult finish(SolveStatus st) {
    res.status = st;
    // Only the global stage is stopped by the deadline: a solve that needed
    // none (a tracking step) is the unbudgeted one however long it took.
    // Conservative beyond that: past the deadline now also when the work
    // that stopped on it had ended (the clock only moves on).
    res.budget_cut = global_stage_due && out_of_time();
    res.solve_ns = detail::now_ns() - t0;
    return res;
  }
  // A candidate after the stage's first whose J is beyond kPolishCostRatio
  // times the best answer's (and the samples' resolution) is not polished:
  // its walk downhill rarely ends below that answer; nor is one that starts
  // in the converged best answer's basin (within kSameBasin of it, J no
  // lower), or in another converged minimum's (docs/benchmarks.md).
  bool worth_polishing(const Vec9& x0) const {
    if (polishes == 0 || !best.feasible) return true;
    const double J0 = detail::cost_x(p, x0, x_anchor);
    if (J0 > tuning::kPolishCostRatio * best.cost + tuning::kPolishCostFloor) return false;
    for (int k = 0; k < minima; ++k)
      if (J0 >= minima_cost[k] && detail::trust_units(p, x0 - minima_x[k]) < tuning::kSameBasin) return false;
    return true;
  }
  // A converged answer within the limits, unless one already known is at it.
  void remember_minimum(const Attempt& a) {
    if (!a.feasible || !a.converged || minima == tuning::kKnownMinima) return;
    for (int k = 0; k < minima; ++k)
      if (detail::trust_units(p, a.x - minima_x[k]) <= tuning::kSameAnswer) return;
    minima_x[minima] = a.x;
    minima_cost[minima++] = a.cost;
  }
  // An SQP run from a candidate of the global stage (max_iterations times
  // `runs` iterations), kept when it is better. A run that arrives at the
  // best converged answer stops there (it would only reach it again).
  void polish(const Vec9& x0, Pull pull, int runs, detail::Run run = detail::Run::kSearch) {
    remember_minimum(best);  // before the test: it measures from every known minimum
    if (!worth_polishing(x0)) return;
    ++polishes;
    Attempt a;
    if (!run_sqp(x0, pull, runs * p.max_iterations, run, &a) || a.arrived) return;
    // A walk in from outside that stalled at once (clamped onto more limits
    // than the active set can hold: every length on a bound and a theta_max)
    // from a start cheaper than the best answer: the pinned walk, which holds
    // them all (docs/benchmarks.md: 6 more least-change answers in 2 000).
    if (pull == Pull::kOnceFeasible && !a.feasible && a.iterations <= 1 && best.feasible &&
        detail::cost_x(p, x0, x_anchor) < best.cost && !out_of_time())
      walk_pinned(x0);
  }
  // One SQP run from x0 of at most `wanted` iterations (within the cap),
  // kept when better unless it arrived at a known minimum; false when the
  // cap left none.
  bool run_sqp(const Vec9& x0, Pull pull, int wanted, detail::Run run, Attempt* a) {
    const int n = cap(wanted);
    if (n <= 0) {
      out_of_iterations = true;
      return false;
    }
    const detail::KnownAnswers known{minima_x, minima, tuning::kSameAnswer, minima_cost};
    *a = detail::sqp_solve(p, x_anchor, x0, goal, pull, n, deadline, run, known);
    res.iterations += a->iterations;
    ++res.seeds_tried;
    if (a->arrived) return true;
    keep_better(*a, &best);
    remember_minimum(*a);
    return true;
  }
  // The last resort where nothing within the limits was found: a pinned walk
  // from x0 (global.hpp), and from its answer, when it finds one, an SQP run
  // along the limits it reached that can only lower J (kept when better).
  void walk_pinned(const Vec9& x0, int iterations = tuning::kPinnedIterations) {
    const int n = cap(iterations);
    if (n <= 0) {
      out_of_iterations = true;
      return;
    }
    const Attempt a = detail::pinned_walk(p, x_anchor, x0, goal, n, deadline);
    res.iterations += a.iterations;
    ++res.seeds_tried;
    if (!a.feasible) return;
    keep_better(a, &best);
    if (!out_of_time()) polish(a.x, Pull::kFromStart, 1, detail::Run::kFromLimits);
  }
  // Still nothing: a corner of two segments on theta_max and the lengths on
  // their bounds (fewer unknowns than pose equations, and no member of the
  // 3-D set near it), walked with its pins from two sets of seeds: the
  // family's slice with segment 1 on theta_max, its members nearest the
  // limits first.
  void walk_two_on_theta_max() {
    if (best.feasible || out_of_time()) return;
    Best<tuning::kPinnedSeeds> seeds;
    detail::theta_max_slice(p, goal, tuning::kSliceSamples, deadline, &seeds);
    for (int k = 0; k < seeds.count && !best.feasible && may_go_on(); ++k) walk_pinned(seeds.x[k]);
    if (best.feasible || out_of_time()) return;
    // Then the corners of any two on theta_max, from points of their exact
    // orientation curves.
    // A seed that the search along its curve brought within the limits
    // (score 0) is a solution.
    Best<tuning::kPinnedSeeds> corners;
    detail::corner_two_on_theta_max(p, goal, &corners, deadline);
    take_or_walk(corners, corners);
  }
  // The points of `arrived` within the limits (score 0; exact by
  // construction, checked here) taken, then an SQP run from the best along
  // the limits while iterations are left; with none, the pinned walk from
  // each of `seeds` until one arrives.
  void take_or_walk(const Best<tuning::kPinnedSeeds>& arrived, const Best<tuning::kPinnedSeeds>& seeds) {
    for (int k = 0; k < arrived.count && arrived.score[k] == 0.0; ++k) take_if_exact(arrived.x[k]);
    if (best.feasible) {
      if (!out_of_time()) polish(best.x, Pull::kFromStart, 1, detail::Run::kFromLimits);
      return;
    }
    for (int k = 0; k < seeds.count && !best.feasible && may_go_on(); ++k)
      walk_pinned(seeds.x[k], tuning::kCornerWalkIterations);
  }
  // Still nothing: the corner with every segment on theta_max, solved as
  // its own problem (global.hpp), each of its configurations taken and an
  // SQP run from it along the limits (kept when it lowers J).
  // It runs no SQP iteration, so only the budget stops it (the other stages'
  // iteration cap does not).
  void try_all_on_theta_max() {
    if (best.feasible || out_of_time()) return;
    Best<tuning::kCornerRoots> corners;
    detail::corner_all_theta_max(p, x_anchor, goal, &corners, deadline);
    for (int k = 0; k < corners.count; ++k) take_unpolished(corners.x[k], corners.score[k]);
    for (int k = 0; k < corners.count && may_go_on(); ++k) polish(corners.x[k], Pull::kFromStart, 1, detail::Run::kFromLimits);
  }
  // Still nothing: the members nearest the limits moved within the family
  // toward less violation (global.hpp); where none arrives, the pinned walk
  // from where the nearest ones stopped (a corner of the limits).
  void refine_in_family() {
    if (best.feasible || out_of_time()) return;
    Best<tuning::kPinnedSeeds> found, nearest;
    detail::refine_nearest_members(p, goal, tuning::kRefineSamples, deadline, &dense_cells, &found, &nearest);
    detail::corner_newton(p, goal, deadline, &nearest);
    take_or_walk(found, nearest);
  }
  // Still nothing: two adjacent segments near half-turns closing a loop
  // (the pair's rotation and displacement near the identity), the third
  // segment alone reaching the goal's pose. Seeds: that segment's bend
  // from the goal's z axis, its length from the goal's distance as its
  // chord (Eq. (10)), the pair on theta_max in one plane at kLoopSamples
  // azimuths, each run for kLoopIterations; an answer is then polished
  // along the limits. The family's samples miss these: tip 1 (or tip 2)
  // lies near the goal (or the base), where its tip circle degenerates.
  // When no seed finds an answer, the run that ended nearest the solution
  // set is walked pinned: a root with a segment exactly on theta_max, where
  // the SQP's steps from the limit stop short (on half_turns.yaml such runs
  // ended 1e-4 m off it).
  void try_loops() {
    // The lone segment's bend and its chord: the goal's, whichever it is.
    const double theta_f = std::acos(std::clamp(goal.R(2, 2), -1.0, 1.0)), phi_f = std::atan2(goal.R(1, 2), goal.R(0, 2));
    const double sinc = theta_f > 0.0 ? std::sin(0.5 * theta_f) / (0.5 * theta_f) : 1.0;
    Vec9 nearest_x = Vec9::Zero();  // the run that ended nearest the solution set, and its scaled residual
    double nearest_res = INFINITY;
    for (int pair = 0; pair < kNumSegments - 1 && !best.feasible && may_go_on(); ++pair) {
      const int a = pair, b = pair + 1, f = pair == 0 ? 2 : 0;
      if (!(p.seg[a].theta_max > tuning::kLoopThetaMax && p.seg[b].theta_max > tuning::kLoopThetaMax)) continue;
      const double L_f = std::clamp(goal.p.norm() / sinc, p.seg[f].length_min, p.seg[f].length_max);
      const double theta_pair = std::min(p.seg[a].theta_max, p.seg[b].theta_max);
      const double L_pair = std::clamp(std::min(p.seg[a].length_nominal, p.seg[b].length_nominal),
                                       std::max(p.seg[a].length_min, p.seg[b].length_min),
                                       std::min(p.seg[a].length_max, p.seg[b].length_max));
      Vec9 x0;
      x0.segment<3>(3 * f) << theta_f * std::cos(phi_f), theta_f * std::sin(phi_f), L_f;
      for (int k = 0; k < tuning::kLoopSamples && !best.feasible && may_go_on(); ++k) {
        const double alpha = -M_PI + 2.0 * M_PI * k / tuning::kLoopSamples;
        for (int i : {a, b}) x0.segment<3>(3 * i) << theta_pair * std::cos(alpha), theta_pair * std::sin(alpha), L_pair;
        Attempt run;
        if (!run_sqp(x0, Pull::kOnceFeasible, tuning::kLoopIterations, detail::Run::kSearch, &run)) return;
        const double res = detail::scaled_residual(p, run.ev);
        if (!run.feasible && !run.arrived && res < nearest_res) nearest_x = run.x, nearest_res = res;
      }
    }
    if (!best.feasible && nearest_res < INFINITY && may_go_on()) {
      walk_pinned(nearest_x);  // which polishes what it finds
      return;
    }
    if (best.feasible && !out_of_time()) polish(best.x, Pull::kFromStart, 1, detail::Run::kFromLimits);
  }
  // x taken as it is when the FK shows it exact and it is within the limits.
  void take_if_exact(const Vec9& x) {
    detail::Evaluation ev;
    detail::evaluate(x, goal, &ev, false);
    if (detail::exact_within(ev.position_error, ev.orientation_error) && detail::violation(p, x) <= tuning::kWithinLimits)
      take_unpolished(x, detail::cost_x(p, x, x_anchor));
  }
  // An exact, in-limit point of the global stage taken as it is, without a
  // polish (the budget is spent): certify() gives its certificate.
  void take_unpolished(const Vec9& x, double J) {
    Attempt a;
    a.x = x;
    a.cost = J;
    a.feasible = true;
    keep_better(a, &best);
  }
};

// validate, then the reach: false with the status and reason set when the
// solve ends here. Also sets the goal, the deadline and x', x_anchor.
bool check_input(const TargetPose& target, const Configuration& previous, Search& s) {
  if (!validate(target, previous, s.res.reason, sizeof s.res.reason)) {
    s.res.status = SolveStatus::kInvalid;
    return false;
  }
  s.goal = Frame{target.q_BT.normalized().toRotationMatrix(), target.p_BT};
  // Out of reach: a chord is never longer than its arc.
  const double distance = s.goal.p.norm();
  if (distance > s.p.reach_max) {
    std::snprintf(s.res.reason, sizeof s.res.reason,
                  "target is %.6g m from the base, beyond the maximum reach %.6g m (sum of length_max)", distance,
                  s.p.reach_max);
    s.res.status = SolveStatus::kOutOfReach;
    return false;
  }
  // The search stops kBudgetReserve before the budget ends: what runs after
  // it (one SQP iteration or sample block in flight, the certificate, the
  // published form and its FK check) fits in the rest, so the whole solve
  // fits its budget.
  const std::int64_t budget = s.options.time_budget_ns;
  const std::int64_t reserve = std::min<std::int64_t>(tuning::kBudgetReserve_ns, budget / 10);
  s.deadline = budget > 0 ? s.t0 + budget - reserve : 0;
  s.x_prev = bending_and_direction(previous, s.dir_prev);
  s.x_anchor = objective_anchor(s.p, s.x_prev);
  return true;
}

// One warm-start SQP run from x0 (Run::kWarmStart), its published form
// checked here when the run left the FK of its last step to that check.
Attempt warm_run(Search& s, const Vec9& x0) {
  Attempt a = detail::sqp_solve(s.p, s.x_anchor, x0, s.goal, Pull::kFromStart, s.cap(s.p.max_iterations), 0,
                                detail::Run::kWarmStart);
  s.res.iterations += a.iterations;
  ++s.res.seeds_tried;
  if (!a.pose_unchecked) return a;
  if (publishable(&s.model, a.x, s.goal, &s.q_checked, &s.position_checked, &s.orientation_checked)) {
    s.x_checked = a.x;
    a.pose_unchecked = false;
  } else {  // not exact after all: the SQP goes on from it with its own checks
    a = detail::sqp_solve(s.p, s.x_anchor, a.x, s.goal, Pull::kFromStart, s.cap(s.p.max_iterations), 0);
    s.res.iterations += a.iterations;
  }
  return a;
}

// The predictor of a smooth stream, 2 x[k-1] - x[k-2] (first order) or
// 3 x[k-1] - 3 x[k-2] + x[k-3] (second order), when the configurations
// before previous are given and their steps were near (stream steps, not
// jumps). False when there is no usable prediction.
bool predict(const Search& s, const Configuration& previous, const Configuration* before_previous,
             const Configuration* before_that, Vec9* x_pred, double* step_before) {
  if (!before_previous || !finite_config(*before_previous)) return false;
  Vec2 dir_before[kNumSegments];
  const Vec9 x_before = bending_near(*before_previous, previous, s.dir_prev, dir_before);
  *step_before = detail::cost_x(s.p, x_before, s.x_prev);
  if (*step_before > tuning::kPredictorCost) return false;
  *x_pred = 2.0 * s.x_prev - x_before;
  if (before_that && finite_config(*before_that)) {
    Vec2 dir_third[kNumSegments];
    const Vec9 x_third = bending_near(*before_that, *before_previous, dir_before, dir_third);
    if (detail::cost_x(s.p, x_third, x_before) <= tuning::kPredictorCost) *x_pred = 3.0 * (s.x_prev - x_before) + x_third;
  }
  return true;
}

// ---- warm_track: the SQP from the previous configuration (or its
// prediction; J is still measured from previous, so the prediction only
// shortens the walk to the same KKT point, and when the run from it fails,
// previous is the start as without it).
// It is not cut by the time budget: bounded by max_iterations (30, about
// 30-60 us here; fewer when its residual stalls, sqp.cpp's EarlyStop), it
// is the tracking path, and a budget below it (a slow
// host, a sanitizer build) must not turn every step into a hold. The budget
// bounds the global stage (docs/benchmarks.md: cutting it at half the budget
// held every tick in the sanitizer build).
void warm_track(Search& s, const Configuration& previous, const Configuration* before_previous,
                const Configuration* before_that) {
  s.warm_started = true;
  Vec9 x_pred;
  double step_before = 0.0;
  bool done = false;
  if (predict(s, previous, before_previous, before_that, &x_pred, &step_before)) {
    s.best = warm_run(s, x_pred);
    // (A prediction equal to previous, a stream at rest, is the run below.)
    done = s.best.feasible && s.best.converged &&
           (x_pred == s.x_prev || s.step_cost(s.best) <= tuning::kPredictorStepRatio * step_before);
  }
  if (!done) {
    const Attempt a = warm_run(s, s.x_prev);
    if (!s.best.feasible || (a.feasible && a.cost < s.best.cost)) s.best = a;
  }
  s.blocking = s.best.blocking;
}

// The warm start after an enumeration that found nothing within the limits
// (or was cut by the budget): the answer it may find is taken; otherwise the
// refusal keeps what the enumeration saw (the blocking limit).
void warm_after_all(Search& s, const Configuration& previous, const Configuration* before_previous,
                    const Configuration* before_that) {
  const LimitRef blocking = s.blocking;
  warm_track(s, previous, before_previous, before_that);
  if (!s.best.feasible) s.blocking = blocking;
}

// An all-inextensible robot's far target (previous's pose beyond
// kFarTargetReach of the reach or kFarTarget_rad from it) goes to the
// enumeration first: its run from previous (Newton in the family's chart,
// then the SQP) stands for the warm start at a fraction of the cost. On
// 3 600 held-out far jumps: 11 % fewer instructions, 4 answers costlier and
// 6 cheaper (docs/benchmarks.md, twelfth session). The warm start still
// runs when the enumeration finds nothing within the limits (solve()). On
// extensible robots it leads to the least-change branch: without it 10 of
// 3 600 answers were costlier, none cheaper.
bool warm_start_first(const Search& s) {
  if (!s.p.all_fixed) return true;
  detail::Evaluation ev;
  detail::evaluate(s.x_prev, s.goal, &ev, false);
  return ev.position_error <= tuning::kFarTargetReach * s.p.reach_max && ev.orientation_error <= tuning::kFarTarget_rad;
}

// The global stage runs when the warm start fails, or its answer is a jump
// (J beyond kFarJumpCost) that a nearby branch may have answered.
bool needs_global_stage(const Search& s) {
  return !s.best.feasible || !s.best.converged || s.step_cost(s.best) > tuning::kFarJumpCost;
}

// Pass `pass` of the enumeration: 0 the first (kRootSampleFactor x
// family_samples members), 1 the set continued to kDenserPass times that
// with twice the seeds, 2 solve_all's dense set. Passes 0 and 1 leave
// kFallbackShare of the iteration cap to the fallbacks after them.
void root_pass(Search& s, int pass, detail::Roots* roots) {
  const detail::Problem& p = s.p;
  const int reserve = pass < 2 ? static_cast<int>(tuning::kFallbackShare * p.max_total_iterations) : 0;
  const int n0 = tuning::kRootSampleFactor * p.family_samples;
  const int first = pass == 0 ? 0 : pass == 1 ? n0 : tuning::kDenserPass * n0;
  const int n = pass == 0 ? n0 : pass == 1 ? (tuning::kDenserPass - 1) * n0 : tuning::kFamilySamplesAll;
  const int seeds = pass == 0   ? tuning::kInextensibleSeeds
                    : pass == 1 ? 2 * tuning::kInextensibleSeeds
                                : tuning::kInextensibleSeedsAll;
  // A failed warm start's end is part of the way from previous to its
  // nearest root (beyond a limit, where the warm start stopped): the run
  // toward that root starts there (docs/benchmarks.md).
  detail::enumerate_inextensible(p, *s.root_problems, s.x_anchor, s.goal, first, n, seeds, s.deadline,
                                 p.max_total_iterations - reserve, roots, &s.res.iterations, detail::Seeds::kAnswer,
                                 s.warm_started && !s.best.feasible ? &s.best.x : nullptr);
}

// Roots [from, count) beyond the limits walked onto them (a root on a
// corner of them is missed by Newton's runs, which solve for all six
// bending coordinates with theta_max open), while nothing is found.
void walk_roots_beyond(Search& s, const detail::Roots& roots, int from) {
  for (int k = from, walks = 0; !s.best.feasible && k < roots.count && walks < tuning::kPinnedSeeds; ++k) {
    if (roots.within_limits[k] || s.out_of_time() || s.out_of_iterations) continue;
    s.walk_pinned(roots.x[k]);
    ++walks;
  }
}

// The corner searches, while nothing is found.
void corner_searches(Search& s) {
  s.walk_two_on_theta_max();
  s.try_all_on_theta_max();
  s.refine_in_family();  // two near-half-turns closing a loop (bench/robots/half_turns.yaml)
  s.try_loops();
}

// What root_passes() did: the fallbacks ran on the roots [0, walked).
struct RootPasses {
  bool fallbacks = false;
  int walked = 0;
};

// The passes of root_pass() while none finds a root within the limits.
// Before the dense pass, which can take the whole iteration cap, the
// fallbacks (on half_turns.yaml a loop of two half-turns on theta_max took
// 2 158 iterations in the passes, 370 in the fallbacks); the dense pass
// then runs even after they found an answer, for a root of less J.
RootPasses root_passes(Search& s, detail::Roots* roots) {
  root_pass(s, 0, roots);
  if (roots->any_within_limits() || s.out_of_time()) return {};
  root_pass(s, 1, roots);
  if (roots->any_within_limits() || s.out_of_time()) return {};
  const RootPasses done{true, roots->count};
  walk_roots_beyond(s, *roots, 0);
  corner_searches(s);
  if (!s.out_of_time() && !s.out_of_iterations)
    root_pass(s, 2, roots);
  else
    roots->complete = false;  // the dense pass did not run: nothing is proved
  return done;
}

// ---- enumerate_inextensible (every length fixed): the isolated roots
// (root_passes), each root within the limits polished under the real
// problem (actuator limits included; a root is isolated, so this only
// confirms it), or past the budget taken as it is (exact and within every
// limit, checked by the enumeration; certify() gives its certificate).
void inextensible_stage(Search& s) {
  const detail::Problem& p = s.p;
  detail::Roots roots;
  // A converged warm start is the root nearest previous: the enumeration's
  // run from previous found the same root in 73 of 77 such far jumps, at a
  // quarter of its iterations (docs/benchmarks.md); it starts as known.
  if (s.best.feasible && s.best.converged) {
    roots.x[0] = s.best.x;
    roots.within_limits[0] = true;
    roots.count = 1;
  }
  const RootPasses passes = root_passes(s, &roots);
  s.res.seeds_tried += roots.tried;
  s.res.certificate.candidates = roots.seen;
  s.res.certificate.solutions = roots.count;
  s.complete = roots.complete;
  for (int k = 0; k < roots.count; ++k) {
    if (!roots.within_limits[k]) continue;
    if (!s.out_of_time())
      s.polish(roots.x[k], Pull::kFromStart, 1);
    else
      s.take_unpolished(roots.x[k], detail::cost_x(p, roots.x[k], s.x_anchor));
  }
  if (!s.best.feasible) {
    walk_roots_beyond(s, roots, passes.walked);
    if (!passes.fallbacks) corner_searches(s);
  }
  if (!s.best.feasible && roots.count > 0) detail::violation(p, roots.x[0], &s.blocking);
  if (s.out_of_time()) s.complete = false;
}

// What the family passes leave for after them.
struct FamilyLeftovers {
  decltype(detail::FamilyCandidates::outside) outside_more;  // a thin pass's nearest members outside
  int more_from = 0;                                          // the first of them not yet polished
  Vec9 member_x = Vec9::Zero();  // the least-J member within the limits seen by any pass
  double member_J = INFINITY;
};

// One pass of global_family_search, members [first, first + n): the best
// members within the limits polished; with none within them at this
// resolution, the nearest ones outside walked into the limits and onto the
// solution set (all of them: the first that arrives need not be the
// cheapest), also when the warm start answered (its answer is only the
// nearest branch's, and may not even be a KKT point).
void family_pass(Search& s, int first, int n, detail::TipTwo tip2, FamilyLeftovers* left,
                 detail::NearestCells* cells = nullptr) {
  detail::FamilyCandidates fc;
  detail::global_family_search(s.p, s.x_anchor, s.goal, first, n, tip2, s.deadline, &fc, cells);
  if (fc.in_limits.count > 0 && fc.in_limits.score[0] < left->member_J) {
    left->member_x = fc.in_limits.x[0];
    left->member_J = fc.in_limits.score[0];
  }
  s.res.certificate.candidates += fc.seen;
  s.complete = fc.complete;
  for (int k = 0; k < fc.in_limits.count && !s.out_of_time(); ++k) s.polish(fc.in_limits.x[k], Pull::kFromStart, 2);
  const bool walk_in = !s.best.feasible || fc.in_limits.count == 0;
  const int n_walks = walk_in ? std::min(fc.outside.count, tuning::kPolishInfeasible) : 0;
  for (int k = 0; k < n_walks && !s.out_of_time(); ++k) s.polish(fc.outside.x[k], Pull::kOnceFeasible, 2);
  // A thin in-limit set (fewer members than polish slots): the nearest
  // members outside get further polishes after the search.
  if (fc.in_limits.count < fc.in_limits.kSize) {
    left->outside_more = fc.outside;
    left->more_from = walk_in ? tuning::kPolishInfeasible : 0;
  }
  if (fc.outside.count > 0) s.blocking = fc.blocking;
}

// Nothing within the limits: the last pass's nearest members outside, each
// clamped onto the limits it crosses and walked in along them; then walked
// onto the limits with every limit they reach pinned (a corner where more
// limits are active than the SQP's active set holds).
void walk_in(Search& s, const FamilyLeftovers& left) {
  for (int k = 0; !s.best.feasible && k < left.outside_more.count && s.may_go_on(); ++k)
    s.polish(left.outside_more.x[k], Pull::kOnceFeasible, 2, detail::Run::kFromLimits);
  for (int k = 0; !s.best.feasible && k < std::min(left.outside_more.count, tuning::kPinnedSeeds) && s.may_go_on(); ++k)
    s.walk_pinned(left.outside_more.x[k]);
}

// ---- global_family_search, then polish (extensible robots) ----
// A second, denser pass (the sample set continued to kDenserPass x
// family_samples, tip 2 also on the rest of its circle) only when the first
// leaves no converged answer within the limits: a thin in-limit set, or
// polishes that stalled (docs/benchmarks.md: running it more often cost
// twice the median time for 1-2 % more least-change answers).
void family_stage(Search& s) {
  FamilyLeftovers left;
  left.member_x = s.x_anchor;
  // A step at the scale of tracking (where the warm start ended, answer or
  // not, costs less than the samples' resolution in J, kPolishCostFloor: a
  // step along limit corners the warm start could not hold) samples twice
  // as many members: its branch is small against their spacing, and the J
  // of a member outside the limits says little about where its walk in ends
  // (docs/benchmarks.md).
  const bool tracking_scale = s.best.cost < tuning::kPolishCostFloor;
  const int n0 = (tracking_scale ? 2 : 1) * s.p.family_samples;
  family_pass(s, 0, n0, detail::TipTwo::kArc, &left);
  int first = n0;
  if (!s.out_of_time() && !(s.best.feasible && s.best.converged)) {
    const int n = tuning::kFamilyDenserPass * s.p.family_samples - first;
    family_pass(s, first, n, detail::TipTwo::kArcAndCircle, &left);
    first += n;
  }
  if (s.out_of_time()) s.complete = false;
  // The budget spent before any polish answered: the best member seen within
  // the limits is an exact solution itself (the family is exact by
  // construction; the FK of its published form checks it here), taken
  // unpolished, as the inextensible search takes its roots.
  if (!s.best.feasible && std::isfinite(left.member_J)) {
    Configuration q_member;
    double position_error, orientation_error;
    if (publishable(&s.model, left.member_x, s.goal, &q_member, &position_error, &orientation_error))
      s.take_unpolished(left.member_x, left.member_J);
  }
  // With an answer to improve: the last thin pass's members outside not yet
  // polished, nearest first, while the budget lasts. They can only lower J,
  // so the search's certificate stands when the budget cuts them short.
  // (Without an answer, the denser pass has run and found none; more walks
  // from outside would only slow the no-solution verdict.)
  for (int k = left.more_from; s.best.feasible && k < left.outside_more.count && s.may_go_on(); ++k)
    s.polish(left.outside_more.x[k], Pull::kOnceFeasible, 2);
  walk_in(s, left);
  // Still nothing: solve_all's dense set, for a small in-limit region the
  // sparser sets step over, and its nearest members walked in the same way.
  if (!s.best.feasible && s.may_go_on()) {
    family_pass(s, first, tuning::kFamilySamplesAll, detail::TipTwo::kArcAndCircle, &left, &s.dense_cells);
    if (s.out_of_time()) s.complete = false;
    walk_in(s, left);
  }
  s.walk_two_on_theta_max();
  s.try_all_on_theta_max();
  s.refine_in_family();
  s.try_loops();
}

// ---- no exact answer within the limits: which status, and why ----
SolveResult refuse(Search& s) {
  SolveResult& res = s.res;
  if (s.out_of_time()) {
    std::snprintf(res.reason, sizeof res.reason,
                  "time budget of %.0f us spent after %d iterations (%d seeds) without an exact answer",
                  static_cast<double>(s.options.time_budget_ns) * 1e-3, res.iterations, res.seeds_tried);
    return s.finish(SolveStatus::kBudgetExceeded);
  }
  res.blocking = s.blocking;
  // no_solution_in_limits only when the search was complete: one cut short
  // has not proved it, and says so with its own status.
  const bool complete = s.saw_everything();
  const int n = complete
                    ? std::snprintf(res.reason, sizeof res.reason,
                                    "no exact solution within the limits (%d exact members seen); blocked by ",
                                    res.certificate.candidates)
                    : std::snprintf(res.reason, sizeof res.reason,
                                    "search stopped at max_total_iterations (%d iterations, %d seeds) before it was "
                                    "complete: %d exact members seen, none within the limits; the nearest blocked by ",
                                    res.iterations, res.seeds_tried, res.certificate.candidates);
  if (n > 0 && n < static_cast<int>(sizeof res.reason))
    describe(s.blocking, s.p, s.actuators, res.reason + n, sizeof res.reason - n);
  return s.finish(complete ? SolveStatus::kNoSolutionInLimits : SolveStatus::kSearchStopped);
}

// The solver's own failure (validate() passed the input): previous is
// returned (res.configuration, set at the start).
SolveResult internal_error(Search& s) {
  s.res.position_error = s.res.orientation_error = 0.0;
  return s.finish(SolveStatus::kInternalError);
}

// ---- certify and publish: the published form of the best answer, checked
// by the library's FK, with its certificate ----
SolveResult publish(Search& s) {
  SolveResult& res = s.res;
  const Attempt& best = s.best;
  Configuration q;
  if (best.x == s.x_checked) {  // the warm start's answer, checked in warm_run
    q = s.q_checked;
    res.position_error = s.position_checked;
    res.orientation_error = s.orientation_checked;
  } else if (!publishable(&s.model, best.x, s.goal, &q, &res.position_error, &res.orientation_error)) {
    std::snprintf(res.reason, sizeof res.reason,
                  "internal error: the solution lost accuracy in conversion (%.3g m, %.3g rad); please report it",
                  res.position_error, res.orientation_error);
    return internal_error(s);
  }
  if (!std::isfinite(best.cost)) {
    std::snprintf(res.reason, sizeof res.reason,
                  "internal error: the change from the previous configuration is not finite; please report it");
    return internal_error(s);
  }
  const Certificate search = res.certificate;  // what the global stage recorded
  if (best.has_certificate) {  // the KKT test of its last linearisation: no second evaluation needed
    res.certificate = best.certificate;
    res.certificate.kkt = best.feasible && detail::is_kkt_point(res.certificate.stationarity,
                                                                res.certificate.worst_multiplier);
    res.binding = best.binding;
  } else {
    detail::certify(s.p, best.x, s.x_anchor, s.goal, &res.certificate, &res.binding);
  }
  res.certificate.global_stage = search.global_stage;
  res.certificate.candidates = search.candidates;
  res.certificate.solutions = search.solutions;
  res.certificate.minimal = res.certificate.kkt && s.saw_everything();
  res.configuration = q;
  res.cost = s.step_cost(best);  // J from previous in the solver's coordinates, cost(q, previous) up to rounding
  return s.finish(SolveStatus::kOk);
}

}  // namespace

SolveResult Solver::solve(const TargetPose& target, const Configuration& previous) const noexcept {
  return solve(target, previous, nullptr, nullptr);
}

// The phases of solver.hpp in order; each is a function above.
SolveResult Solver::solve(const TargetPose& target, const Configuration& previous,
                          const Configuration* before_previous, const Configuration* before_that) const noexcept {
  Search s(*problem_, root_problems_.get(), model_, options_, actuators_);
  s.t0 = detail::now_ns();
  s.res.configuration = previous;
  if (!check_input(target, previous, s)) return s.finish(s.res.status);
  if (warm_start_first(s)) warm_track(s, previous, before_previous, before_that);
  if (needs_global_stage(s)) {
    s.global_stage_due = true;
    if (s.out_of_time()) {
      s.complete = false;  // the global stage was due and the budget left it no time
    } else {
      s.res.certificate.global_stage = true;
      if (s.p.all_fixed)
        inextensible_stage(s);
      else
        family_stage(s);
    }
  }
  if (!s.warm_started && !s.best.feasible) warm_after_all(s, previous, before_previous, before_that);
  return s.best.feasible ? publish(s) : refuse(s);
}

AllSolutions Solver::solve_all(const TargetPose& target, const Configuration& previous) const noexcept {
  const detail::Problem& p = *problem_;
  AllSolutions out;
  if (!validate(target, previous, out.reason, sizeof out.reason)) return out;
  if (!p.all_fixed) {
    std::snprintf(out.reason, sizeof out.reason,
                  "the solutions form a continuum unless every segment is inextensible (length_min = length_max)");
    return out;
  }
  const Frame goal{target.q_BT.normalized().toRotationMatrix(), target.p_BT};
  if (goal.p.norm() > p.reach_max) {
    out.status = SolveStatus::kOutOfReach;
    std::snprintf(out.reason, sizeof out.reason, "target is %.6g m from the base, beyond the reach %.6g m",
                  goal.p.norm(), p.reach_max);
    return out;
  }
  const Vec9 x_prev = to_bending_vector(previous);
  const Vec9 x_anchor = objective_anchor(p, x_prev);  // `best` includes the posture's pull
  detail::Roots roots;
  int iterations = 0;
  detail::enumerate_inextensible(p, *root_problems_, x_prev, goal, 0, tuning::kFamilySamplesAll,
                                 tuning::kInextensibleSeedsAll, 0, std::numeric_limits<int>::max(), &roots, &iterations,
                                 detail::Seeds::kEveryRoot);
  double best = INFINITY;
  for (int k = 0; k < roots.count; ++k) {
    // Roots are found with theta_max relaxed: those within the limits are
    // kept in them against rounding, the others keep their form; all are
    // checked by FK.
    Configuration q;
    double ep = 0.0, eo = 0.0;
    if (!publishable(roots.within_limits[k] ? &model_ : nullptr, roots.x[k], goal, &q, &ep, &eo)) continue;
    const int n = out.count++;
    out.configuration[n] = q;
    out.cost[n] = detail::cost_x(p, roots.x[k], x_prev);
    out.within_limits[n] = roots.within_limits[k];
    const double objective = detail::cost_x(p, roots.x[k], x_anchor);
    if (roots.within_limits[k] && objective < best) best = objective, out.best = n;
  }
  out.status = out.count > 0 ? SolveStatus::kOk : SolveStatus::kNoSolutionInLimits;
  if (out.count == 0) std::snprintf(out.reason, sizeof out.reason, "no exact solution found");
  return out;
}

}  // namespace pcc
