// The minimal-change solver's global stage: far jumps against the independent
// fine search, actuator limits, the inextensible enumeration, limit corners
// and degenerate far targets. Random cases are seeded; --cases=N scales them.
// (Apart from test_solver.cpp so the two compile and run in parallel.)
#include <cstring>

#include "solver_support.hpp"

namespace pcc::test {
namespace {

// Far jumps (the 1 000-case study, at a seeded size): previous and
// target drawn independently within the limits (or half as far). Every case
// has an exact in-limit solution (its generator). The answer must be exact
// and within limits; in at least 99 % of cases no costlier than the generator
// and no independent fine search over the exact family finds anything lower
// by more than 1e-4 relative; and KKT-certified (98-99 %).
struct FarJumpStats {
  int n = 0, solved = 0, minimal = 0, kkt = 0;
  int costlier = 0;  // answers costlier than the generator (a least-change miss the generator shows)
  double worst_ratio = 1.0;
};

FarJumpStats far_jumps(const RobotModel& m, std::uint64_t seed, int n, double theta_fraction, bool half) {
  auto g = rng(seed);
  const Solver solver(m);
  FarJumpStats s;
  for (int i = 0; i < n; ++i) {
    const Configuration gen = random_configuration(g, m, theta_fraction);
    Configuration prev = random_configuration(g, m, theta_fraction);
    if (half) {  // half as far: the midpoint in (b, L)
      for (int k = 0; k < 3; ++k) {
        BendingCoords a = to_bending(gen[k]), b = to_bending(prev[k]);
        b.b = 0.5 * (a.b + b.b);
        b.length = 0.5 * (a.length + b.length);
        prev[k] = from_bending(b);
      }
    }
    const TargetPose t = target_of(gen);
    const SolveResult r = solver.solve(t, prev);
    ++s.n;
    if (r.status != SolveStatus::kOk) {  // counted and gated below
      std::cout << "[pcc] far jump " << i << " not solved: " << r.reason << "\n";
      continue;
    }
    ++s.solved;
    EXPECT_TRUE(reaches(r.configuration, t)) << "case " << i;
    EXPECT_TRUE(within_limits(m, r.configuration)) << "case " << i;
    if (r.cost > solver.cost(gen, prev) * (1 + 1e-9) + 1e-12) {
      ++s.costlier;
      std::cout << "[pcc] far jump " << i << ": J " << r.cost << " above the generator's " << solver.cost(gen, prev)
                << "\n  generator " << literal(gen) << "\n  previous " << literal(prev) << "\n";
    }
    s.kkt += r.certificate.kkt;
    if (!r.certificate.kkt && std::getenv("PCC_TRACE_FAR"))
      std::cout << "case " << i << " not KKT: stationarity " << r.certificate.stationarity << " worst mu "
                << r.certificate.worst_multiplier << " active " << r.certificate.active_limits << " it " << r.iterations
                << " seeds " << r.seeds_tried << " us " << r.solve_ns * 1e-3 << "\n";
    const double ref = fine_family_search(solver, t, prev);
    const double ratio = std::isfinite(ref) ? r.cost / std::max(ref, 1e-12) : 1.0;
    s.worst_ratio = std::max(s.worst_ratio, ratio);
    s.minimal += r.cost <= ref * (1 + 1e-4) + 1e-12;
    if (std::getenv("PCC_TRACE_FAR") && !(r.cost <= ref * (1 + 1e-4) + 1e-12))
      std::cout << "case " << i << " J " << r.cost << " reference " << ref << " kkt " << r.certificate.kkt << "\n";
  }
  return s;
}

TEST(SolverGlobal, FarJumpsAreSolvedExactlyAndLeastChange) {
  const RobotModel m = default_model();
  // The fine search is 20x slower under the sanitizers (7 min for 200 cases).
  const int n = kSanitized ? 10 : std::max(40, cases() / 20);
  for (bool half : {false, true}) {
    const FarJumpStats s = far_jumps(m, half ? 71 : 70, n, 0.9, half);
    std::cout << "[pcc] far jumps" << (half ? " (half as far)" : "") << ": solved " << s.solved << " / " << s.n
              << ", least-change (fine search, 1e-4) " << s.minimal << ", costlier than the generator " << s.costlier
              << ", KKT-certified " << s.kkt << ", worst J / reference " << s.worst_ratio << "\n";
    // Issue #12: every case solved, and 99 % least-change against a fine
    // search of the whole family (tip 2 anywhere on its circle). Measured:
    // 100 / 100 least-change, full and half-far, at seeds 20240301, 1, 2
    // and 3; 198-200 / 200 at --cases=4000 (seeds 20240301, 1, 5). KKT:
    // 99-100 % (at the default seed one answer's stationarity is 6e-6, above
    // the 1e-6 bar). An answer costlier than the generator is such a miss
    // too, and counts against the same 1 %: at 15 held-out seeds of 200
    // cases, 7 in 6 000 (4 with 64 family samples, and one at seed 11 that
    // the stalled-walk rule since found). Held out (seeds 106-130, full far
    // jumps): 2 480 / 2 500 (99.2 %). Seeds 106, 110, 112, 113 and 127 have
    // 2-3 misses and fail this gate, as a 99.2 % rate predicts for 1 seed
    // in 5 (docs/benchmarks.md, fifteenth session).
    EXPECT_EQ(s.solved, s.n);
    EXPECT_GE(s.minimal, s.n * 99 / 100);
    EXPECT_LE(s.costlier, s.n / 100);
    EXPECT_GE(s.kkt, s.n * (half ? 99 : 98) / 100);
  }
}

}  // namespace
}  // namespace pcc::test

namespace pcc::test {
namespace {

// Actuator limits are constraints: the tendon example with its limits
// tightened so that they bind. Targets come from configurations within the
// tightened limits (so an exact in-limit solution exists).
TEST(Actuators, LimitsBindExactlyAndTheAnswerIsLeastChangeWithinThem) {
  Config cfg = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
  for (int j = 0; j < cfg.actuators.count; ++j) {
    cfg.actuators.actuators[j].displacement_min = -0.006;
    cfg.actuators.actuators[j].displacement_max = 0.006;
  }
  const Solver solver(cfg.robot, cfg.solver, cfg.actuators);
  auto g = rng(90);
  auto in_limits = [&](const Configuration& q) {
    ActuatorValues v;
    actuator_forward(cfg.actuators, cfg.robot, q, &v);
    for (int j = 0; j < v.count; ++j)
      if (std::abs(v.displacement[j]) > 0.006 + 1e-12) return false;
    return within_limits(cfg.robot, q);
  };
  int n = 0, solved = 0, no_costlier = 0, bound = 0, kkt = 0, minimal = 0;
  const int wanted = std::max(30, cases() / 40);
  for (int tries = 0; n < wanted && tries < 200 * wanted; ++tries) {
    const Configuration gen = nearby(g, cfg.robot, cfg.robot.initial, 0.4, 0.005);
    if (!in_limits(gen)) continue;
    Configuration prev = cfg.robot.initial;
    if (n % 2) prev = nearby(g, cfg.robot, gen, 0.3, 0.01);  // a jump that pulls across the limits
    const TargetPose t = target_of(gen);
    const SolveResult r = solver.solve(t, prev);
    ++n;
    if (r.status != SolveStatus::kOk) continue;  // counted: solved below
    ++solved;
    ASSERT_TRUE(reaches(r.configuration, t));
    ASSERT_TRUE(in_limits(r.configuration)) << "case " << n;
    no_costlier += r.cost <= solver.cost(gen, prev) * (1 + 1e-9) + 1e-12;
    bound += r.binding.kind == LimitRef::Kind::kActuatorMin || r.binding.kind == LimitRef::Kind::kActuatorMax;
    kkt += r.certificate.kkt;
    const double ref = fine_family_search(solver, t, prev, 16, 32, 16);
    minimal += r.cost <= ref * (1 + 1e-4) + 1e-12;
  }
  std::cout << "[pcc] actuator limits: " << n << " cases, solved " << solved << ", no costlier than the generator "
            << no_costlier << ", an actuator limit binds in " << bound << ", KKT " << kkt
            << ", least-change against the fine search " << minimal << "\n";
  // Thin in-limit sets are where the family search samples worst: gated at
  // today's level (50 / 50 solved, no costlier and least-change, 45 KKT at
  // the default seed), with a margin for other seeds.
  EXPECT_GE(bound, n / 4) << "the limits were meant to bind";
  EXPECT_GE(solved, n * 95 / 100);
  EXPECT_GE(no_costlier, n * 9 / 10);
  EXPECT_GE(kkt, n * 8 / 10);
  EXPECT_GE(minimal, n * 9 / 10);
}

// Pinning all three tendons of segment 1 holds it straight at nominal length;
// a bent target is then out of every in-limit solution, and the tendon that
// blocks is named.
TEST(Actuators, AnImpossibleLimitIsReportedWithTheActuatorThatBlocks) {
  const Config base = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
  Configuration bent = base.robot.initial;
  bent[0].theta = 0.5;
  // Pinning segment 1's three tendons (straight at its nominal length) is not
  // impossible for this target: segments 2 and 3 reach it in a planar S
  // (found since the denser family pass; it was reported blocked before).
  {
    Config cfg = base;
    for (int j = 0; j < 3; ++j) cfg.actuators.actuators[j].displacement_min = -1e-9, cfg.actuators.actuators[j].displacement_max = 1e-9;
    const Solver solver(cfg.robot, cfg.solver, cfg.actuators);
    const SolveResult r = solver.solve(target_of(bent), cfg.robot.initial);
    ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
    EXPECT_TRUE(reaches(r.configuration, target_of(bent)));
    ActuatorValues v;
    actuator_forward(cfg.actuators, cfg.robot, r.configuration, &v);
    EXPECT_EQ(first_actuator_beyond_limits(cfg.actuators, v), -1);
  }
  // Pinning every tendon leaves only the straight pose: a bent target is
  // impossible, and the reason names an actuator.
  Config cfg = base;
  for (int j = 0; j < cfg.actuators.count; ++j)
    cfg.actuators.actuators[j].displacement_min = -1e-9, cfg.actuators.actuators[j].displacement_max = 1e-9;
  const Solver solver(cfg.robot, cfg.solver, cfg.actuators);
  const SolveResult r = solver.solve(target_of(bent), cfg.robot.initial);
  ASSERT_EQ(r.status, SolveStatus::kNoSolutionInLimits) << r.reason;
  EXPECT_TRUE(r.blocking.kind == LimitRef::Kind::kActuatorMin || r.blocking.kind == LimitRef::Kind::kActuatorMax);
  EXPECT_LT(r.blocking.index, cfg.actuators.count);
  EXPECT_NE(std::string(r.reason).find("actuator t"), std::string::npos) << r.reason;
}

// All-inextensible robots: every root found is exact and distinct, the
// generator is among them, and solve() picks the least-J one within limits.
TEST(SolverGlobal, InextensibleEnumerationFindsThePlantedSolution) {
  RobotModel m = default_model();
  for (auto& s : m.segments) s.length_min = s.length_max = s.length_nominal;
  const Solver solver(m);
  auto g = rng(91);
  int found = 0, total_roots = 0, solved = 0, cheapest = 0;
  const int n = std::max(20, cases() / 100);
  for (int i = 0; i < n; ++i) {
    const Configuration gen = random_configuration(g, m, 0.8);
    const Configuration prev = random_configuration(g, m, 0.8);
    const TargetPose t = target_of(gen);
    const AllSolutions all = solver.solve_all(t, prev);
    ASSERT_EQ(all.status, SolveStatus::kOk) << all.reason << " (case " << i << ")";
    total_roots += all.count;
    bool has_gen = false;
    for (int k = 0; k < all.count; ++k) {
      ASSERT_TRUE(reaches(all.configuration[k], t)) << "root " << k;
      for (int l = 0; l < k; ++l)
        ASSERT_GT((to_bending_vector(all.configuration[k]) - to_bending_vector(all.configuration[l])).cwiseAbs().maxCoeff(), 1e-7);
      has_gen = has_gen || (to_bending_vector(all.configuration[k]) - to_bending_vector(gen)).cwiseAbs().maxCoeff() < 1e-6;
    }
    found += has_gen;
    const SolveResult r = solver.solve(t, prev);
    if (r.status == SolveStatus::kOk) {
      ++solved;
      ASSERT_TRUE(reaches(r.configuration, t));
      if (all.best >= 0) cheapest += r.cost <= all.cost[all.best] * (1 + 1e-6) + 1e-12;
    }
  }
  std::cout << "[pcc] inextensible enumeration: planted solution found in " << found << " / " << n << ", "
            << double(total_roots) / n << " roots per target; solve() answered " << solved
            << ", as cheap as the cheapest root found by solve_all in " << cheapest << "\n";
  // Issue #12 asks for all roots. Seeded Newton from members with tip 2
  // anywhere on its circle finds the planted one in 20 / 20 at the seeds
  // tried (16-19 / 20 when tip 2 was sampled only near the arc); gated a
  // little below.
  EXPECT_GE(found, n * 95 / 100);
  EXPECT_GE(solved, n * 95 / 100);
}

// All-inextensible robots, every root: an independent root finder in the
// test (Newton on the six bending coordinates with a central-difference
// Jacobian of the library FK, from 400 random starts with bends up to 1.2 pi,
// nothing of the solver's code) finds the known solutions of each target; the
// generator is among them, and solve_all must find every one.
TEST(SolverGlobal, SolveAllFindsEveryRootAnIndependentNewtonSearchFinds) {
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  RobotModel m = default_model();
  for (auto& s : m.segments) s.length_min = s.length_max = s.length_nominal;
  const Solver solver(m);
  auto config_of = [&](const Vec6& b) {
    Configuration q;
    for (int i = 0; i < 3; ++i)
      q[i] = from_bending(BendingCoords{Vec2(b(2 * i), b(2 * i + 1)), m.segments[i].length_nominal});
    return q;
  };
  auto bends_of = [](const Configuration& q) {  // the six bending coordinates of q
    const BendingVector9 v = to_bending_vector(q);
    return (Vec6() << v(0), v(1), v(3), v(4), v(6), v(7)).finished();
  };
  auto residual = [&](const Vec6& b, const TargetPose& t) {  // position over 0.3 m, orientation [rad]
    const auto f = forward_kinematics(config_of(b));
    Vec6 r;
    r.head<3>() = (f[3].p - t.p_BT) / 0.3;
    const Eigen::AngleAxisd e(t.q_BT.normalized().toRotationMatrix().transpose() * f[3].R);
    r.tail<3>() = e.angle() * e.axis();
    return r;
  };
  auto g = rng(92);
  const int n = std::max(10, cases() / 200);
  int known = 0, found = 0, with_generator = 0, known_within = 0, found_within = 0;
  for (int c = 0; c < n; ++c) {
    const Configuration gen = random_configuration(g, m, 0.8), prev = random_configuration(g, m, 0.8);
    const TargetPose t = target_of(gen);
    std::vector<Vec6> roots;
    for (int start = 0; start < 400; ++start) {
      Vec6 b;
      for (int i = 0; i < 3; ++i) {
        const double th = uniform(g, 0, 1.2 * M_PI), ph = uniform(g, -M_PI, M_PI);
        b.segment<2>(2 * i) = th * Vec2(std::cos(ph), std::sin(ph));
      }
      for (int it = 0; it < 60; ++it) {
        const Vec6 r = residual(b, t);
        if (r.norm() < 1e-13) break;
        Eigen::Matrix<double, 6, 6> J;
        for (int k = 0; k < 6; ++k) {
          const Vec6 h = Vec6::Unit(k) * 1e-7;
          J.col(k) = (residual(b + h, t) - residual(b - h, t)) / 2e-7;
        }
        Vec6 d = J.fullPivLu().solve(-r);
        if (!d.allFinite()) break;
        if (d.norm() > 0.5) d *= 0.5 / d.norm();  // a trust region keeps Newton in one basin
        b += d;
      }
      bool in_domain = true;  // bends below 2 pi: one bending vector per configuration
      for (int i = 0; i < 3; ++i) in_domain = in_domain && b.segment<2>(2 * i).norm() < 2 * M_PI - 1e-3;
      if (!in_domain || !reaches(config_of(b), t)) continue;
      bool seen = false;
      for (const Vec6& x : roots) seen = seen || (x - b).cwiseAbs().maxCoeff() < 1e-6;
      if (!seen) roots.push_back(b);
    }
    const AllSolutions all = solver.solve_all(t, prev);
    ASSERT_EQ(all.status, SolveStatus::kOk) << all.reason;
    for (const Vec6& x : roots) {
      bool match = false;
      for (int k = 0; k < all.count && !match; ++k)
        match = (bends_of(all.configuration[k]) - x).cwiseAbs().maxCoeff() < 1e-6;
      const bool within = within_limits(m, config_of(x), 1e-9);
      if (within) {  // what solve() answers from: every one
        EXPECT_TRUE(match) << "case " << c << ": a root within the limits is missing from solve_all";
        ++known_within, found_within += match;
      }
      found += match;
    }
    bool has_gen = false;
    const Vec6 xg = bends_of(gen);
    for (const Vec6& x : roots) has_gen = has_gen || (x - xg).cwiseAbs().maxCoeff() < 1e-6;
    with_generator += has_gen;
    known += static_cast<int>(roots.size());
  }
  std::cout << "[pcc] independent Newton search: " << known << " roots of " << n << " targets (" << known_within
            << " within the limits), solve_all found " << found << " (" << found_within
            << " within them); generator among them in " << with_generator << "\n";
  EXPECT_EQ(with_generator, n);  // the independent search itself is trustworthy
  EXPECT_EQ(found_within, known_within);
  // Beyond the limits "all" is all its seeds reach (solver.hpp): at held-out
  // seeds 8 and 9 one root of about 30 each, with a segment curled to about
  // 6 rad (near 2 pi, far past theta_max = pi), was not reached.
  EXPECT_GE(found, known - std::max(1, (known - known_within) / 10));
}

}  // namespace
}  // namespace pcc::test

namespace pcc::test {
namespace {
// Tracking along limit corners (issue #12): trajectories generated within the
// limits that ride theta_max and the length bounds (each segment's bend and
// length clamped at their limits for part of the path), and inextensible
// planar trajectories whose bends pass through zero (the bifurcations where
// two root branches meet). Each step is solved from the solver's own previous
// answer, as the daemon does (with its second-order predictor). No step may be
// refused, and no step may cost more (1e-4 relative) than the least-change
// step available from the same previous configuration: the generator's
// configuration at that step always, and on every 40th step also the
// independent fine search of the family (extensible) or every root solve_all
// finds (inextensible).
struct CornerStats {
  int steps = 0, refused = 0, costlier = 0, checked = 0, worse_than_reference = 0;
  double largest_step = 0.0;  // bending [rad] or length / nominal
};

template <typename Path>
void track_corner_path(const Solver& solver, int steps, Path q_at, bool inextensible, CornerStats* st) {
  const RobotModel& m = solver.model();
  Configuration prev = q_at(0.0), before = prev, before_that = prev;
  for (int k = 1; k <= steps; ++k) {
    const Configuration gen = q_at(double(k) / steps);
    ASSERT_TRUE(within_limits(m, gen, 0.0)) << "the generator leaves the limits at step " << k;
    const TargetPose t = target_of(gen);
    const SolveResult r = solver.solve(t, prev, &before, &before_that);
    ++st->steps;
    if (r.status != SolveStatus::kOk) {
      ++st->refused;
      ADD_FAILURE() << "step " << k << " refused: " << r.reason;
      continue;
    }
    EXPECT_TRUE(reaches(r.configuration, t)) << "step " << k;
    EXPECT_TRUE(within_limits(m, r.configuration)) << "step " << k;
    const double J_gen = solver.cost(gen, prev);
    if (r.cost > J_gen * (1 + 1e-4) + 1e-12) {
      ++st->costlier;
      ADD_FAILURE() << "step " << k << ": J " << r.cost << " above the generator's step " << J_gen << "\n  generator "
                    << literal(gen) << "\n  previous " << literal(prev) << "\n  before " << literal(before)
                    << "\n  before that " << literal(before_that);
    }
    if (k % 40 == 0) {
      double ref = J_gen;
      if (inextensible) {
        const AllSolutions all = solver.solve_all(t, prev);
        for (int i = 0; i < all.count; ++i)
          if (all.within_limits[i]) ref = std::min(ref, all.cost[i]);
      } else {
        ref = std::min(ref, fine_family_search(solver, t, prev, 12, 24, 12));
      }
      ++st->checked;
      if (r.cost > ref * (1 + 1e-4) + 1e-12) {
        ++st->worse_than_reference;
        ADD_FAILURE() << "step " << k << ": J " << r.cost << " above the least-change step found, " << ref;
      }
    }
    st->largest_step = std::max(st->largest_step, step_size(m, r.configuration, prev));
    before_that = before;
    before = prev;
    prev = r.configuration;
  }
}

TEST(Solver, TracksTrajectoriesAlongLimitCornersWithLeastChangeSteps) {
  auto g = rng(73);
  // Extensible: theta_max lowered to 2 rad so that bends ride it.
  RobotModel m = default_model();
  for (auto& l : m.segments) l.theta_max = 2.0;
  const Solver solver(m);
  CornerStats ext;
  const int steps = 400;
  for (int trajectory = 0; trajectory < (kSanitized ? 2 : 6); ++trajectory) {  // sanitizers: the first two
    double f[3][3], ph[3][3], phi0[3];
    for (int i = 0; i < 3; ++i) {
      phi0[i] = uniform(g, -M_PI, M_PI);
      for (int j = 0; j < 3; ++j) f[i][j] = uniform(g, 0.5, 1.5), ph[i][j] = uniform(g, 0, 2 * M_PI);
    }
    auto q_at = [&](double s) {
      Configuration q;
      for (int i = 0; i < 3; ++i) {
        const SegmentLimits& l = m.segments[i];
        const double theta = l.theta_max * (0.85 + 0.3 * std::sin(2 * M_PI * f[i][0] * s + ph[i][0]));
        const double mid = 0.5 * (l.length_min + l.length_max), half = 0.5 * (l.length_max - l.length_min);
        q[i].theta = std::min(theta, l.theta_max);  // rides theta_max
        q[i].phi = wrap_to_pi(phi0[i] + 1.2 * std::sin(2 * M_PI * f[i][1] * s + ph[i][1]));
        q[i].length = std::clamp(mid + 1.4 * half * std::sin(2 * M_PI * f[i][2] * s + ph[i][2]), l.length_min,
                                 l.length_max);  // rides both length bounds
      }
      return q;
    };
    track_corner_path(solver, steps, q_at, false, &ext);
  }
  std::cout << "[pcc] limit corners: " << ext.steps << " steps, refused " << ext.refused << ", costlier than the "
            << "generator's step " << ext.costlier << ", above the fine search " << ext.worse_than_reference << " of "
            << ext.checked << ", largest step " << ext.largest_step << "\n";
  EXPECT_EQ(ext.refused, 0);
  EXPECT_EQ(ext.costlier, 0);
  EXPECT_EQ(ext.worse_than_reference, 0);

  // All inextensible, planar: every segment bends in one plane, its signed
  // bend passing through zero (phi flips by pi there).
  RobotModel fixed = default_model();
  for (auto& l : fixed.segments) l.theta_max = 2.0, l.length_min = l.length_max = l.length_nominal;
  const Solver stiff(fixed);
  CornerStats inx;
  for (int trajectory = 0; trajectory < (kSanitized ? 2 : 4); ++trajectory) {
    const double plane = uniform(g, -M_PI, M_PI);
    double a[3], f[3], ph[3];
    for (int i = 0; i < 3; ++i) a[i] = uniform(g, 0.6, 0.95) * 2.0, f[i] = uniform(g, 0.5, 1.5), ph[i] = uniform(g, 0, 2 * M_PI);
    auto q_at = [&](double s) {
      Configuration q;
      for (int i = 0; i < 3; ++i) {
        const double signed_bend = a[i] * std::sin(2 * M_PI * f[i] * s + ph[i]);
        q[i] = SegmentParams{std::abs(signed_bend), wrap_to_pi(signed_bend >= 0 ? plane : plane + M_PI),
                             fixed.segments[i].length_nominal};
      }
      return q;
    };
    track_corner_path(stiff, steps, q_at, true, &inx);
  }
  std::cout << "[pcc] inextensible planar through zero bend: " << inx.steps << " steps, refused " << inx.refused
            << ", costlier than the generator's step " << inx.costlier << ", above the least root "
            << inx.worse_than_reference << " of " << inx.checked << ", largest step " << inx.largest_step << "\n";
  EXPECT_EQ(inx.refused, 0);
  EXPECT_EQ(inx.costlier, 0);
  EXPECT_EQ(inx.worse_than_reference, 0);
}

// A prediction in another root's basin (seed 5 of the test above, an
// inextensible planar path whose first bend has just passed through zero):
// the second-order prediction from a stream starting at rest lands nearer a
// second root, to which the run from it converges (J 0.0062, every root is a
// KKT point), while the generator's configuration is a step of J 0.0014. The
// answer was taken, and the path jumped by 2 rad two steps later. A converged
// answer from a prediction that costs more than kPredictorStepRatio times the
// step before is checked by a run from previous.
TEST(Solver, APredictionInAnotherRootsBasinIsCheckedFromPrevious) {
  RobotModel fixed = default_model();
  for (auto& l : fixed.segments) l.theta_max = 2.0, l.length_min = l.length_max = l.length_nominal;
  const Solver stiff(fixed);
  const Configuration previous{{{0.018684765148010068, -0.20495873101241721, 0.12},
                                {0.26918520874695873, -0.20495873101241915, 0.12},
                                {1.491143940818086, 2.9366339225773741, 0.09}}};
  const Configuration before{{{0.012894254429640165, 2.9366339225773741, 0.12},
                              {0.25114447995440509, -0.20495873101241902, 0.12},
                              {1.4835485311192427, 2.9366339225773741, 0.09}}};
  const Configuration generator{{{0.050256207348429574, -0.20495873101241902, 0.12},
                                 {0.28716699972630966, -0.20495873101241902, 0.12},
                                 {1.4983822045695683, 2.9366339225773741, 0.09}}};
  const TargetPose t = target_of(generator);
  const double J_generator = stiff.cost(generator, previous);
  for (const Configuration* before_that : {&before, static_cast<const Configuration*>(nullptr)}) {
    const SolveResult r = stiff.solve(t, previous, &before, before_that);
    ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
    EXPECT_TRUE(reaches(r.configuration, t));
    EXPECT_LE(r.cost, J_generator * (1 + 1e-9)) << "the root the prediction led to, not the nearest";
    // Without a prediction the same answer: the prediction only saves work.
    EXPECT_NEAR(r.cost, stiff.solve(t, previous).cost, 1e-12);
  }
}

// Segments 2 and 3 two near-half-turns in one plane, closing a loop (tip 1
// lies within 2 cm of the tip), or segment 1 near a half-turn on a near-
// coplanar target: the family's in-limit region is a band about 0.04 rad wide
// in (theta_1, phi_1) over 3 % of the tip circle, which neither 4 352 samples
// nor the walks from the members nearest the limits reach (the SQP's basin
// around it is 0.4 rad wide). Found by study_false_refusals at 100 000
// targets (seeds 2, 5, 8 on config/default.yaml), all refused before the
// compass search within the family (refine_nearest_members), from straight.
TEST(SolverGlobal, TwoNearHalfTurnsClosingALoopAreFound) {
  const RobotModel m = default_model();
  const Solver solver(m);
  const Configuration generators[] = {
      {{{2.4688090755164187, 2.0167699228288001, 0.10368985556285781},
        {3.0138590946048684, -0.57562205869176042, 0.086348769161138331},
        {3.0160668989413506, -0.5369871401197357, 0.10828315810781908}}},
      {{{3.0017154597531053, -2.6945128009931327, 0.08021964100738295},
        {3.14159, 1.1313422272155238, 0.13899467936091214},
        {3.1066686762868998, 1.2893257567362051, 0.10806089998141186}}},
      {{{2.4302936780730029, 0.8481936323508048, 0.09266402913542536},
        {2.836469597668505, -3.1273068229665051, 0.08},
        {3.14159, -3.1243597981829332, 0.10903424556841063}}},
      {{{2.5035446952910521, -0.8611540840907792, 0.10860736724977178},
        {3.0149063008157477, 2.4567818118910667, 0.085696464446881254},
        {3.0515400877988137, 2.4721538613007699, 0.10907252104727692}}},
  };
  for (const Configuration& gen : generators) {
    ASSERT_TRUE(within_limits(m, gen, 0.0));
    const TargetPose t = target_of(gen);
    const SolveResult r = solver.solve(t, straight_configuration(m));
    ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
    EXPECT_TRUE(reaches(r.configuration, t));
    EXPECT_TRUE(within_limits(m, r.configuration));
  }
  // The same loop on a corner (seed 7): segment 2 on theta_max, lengths 1
  // and 2 at length_min. The compass search stops short of the limits;
  // the pinned walk from where it stopped arrives. With the iteration cap
  // lifted, as the study runs: the default 800 are spent before this stage
  // (search_stopped, honestly).
  SolverOptions uncapped;
  uncapped.max_total_iterations = 1 << 20;
  const Solver patient(m, uncapped);
  const Configuration corner{{{2.3315625868414509, -2.1056263483839408, 0.08},
                              {3.14159, 2.4873423712790519, 0.08},
                              {3.0975960409249992, 2.3132061939842075, 0.083059136675832229}}};
  const Configuration previous{{{2.5664534913305634, 0.63195044731247574, 0.13522196947808743},
                                {1.3767847366876278, 2.7552177047958519, 0.12984894053013593},
                                {0.91983549862893277, 0.70272520920020209, 0.06}}};
  ASSERT_TRUE(within_limits(m, corner, 0.0));
  for (const Configuration& from : {previous, straight_configuration(m)}) {
    const SolveResult r = patient.solve(target_of(corner), from);
    ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
    EXPECT_TRUE(reaches(r.configuration, target_of(corner)));
    EXPECT_TRUE(within_limits(m, r.configuration));
  }
}

// A search cut by max_total_iterations must say so, also when the cut fell on
// its last run (given the last of the iterations, with no run after it
// refused): every cap from 20 to 400 on a target no configuration within the
// limits reaches (bench_solver's BM_WorstCaseUnreachable, theta_max = 0.2).
// Before the fix a cap that the last walk used up exactly gave
// no_solution_in_limits.
TEST(SolverGlobal, ASearchCutByTheIterationCapSaysSoAtEveryCap) {
  RobotModel m = default_model();
  for (auto& s : m.segments) s.theta_max = 0.2;
  TargetPose t;
  t.p_BT = Vec3(0.15, 0, 0.1);
  t.q_BT = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
  const Configuration prev = straight_configuration(m);
  SolverOptions o;
  o.max_total_iterations = 1 << 20;
  const SolveResult full = Solver(m, o).solve(t, prev);
  ASSERT_EQ(full.status, SolveStatus::kNoSolutionInLimits) << full.reason;
  int stopped = 0, complete = 0;
  for (int cap = 20; cap <= 400; cap += kSanitized ? 37 : 5) {
    o.max_total_iterations = cap;
    const SolveResult r = Solver(m, o).solve(t, prev);
    ASSERT_NE(r.status, SolveStatus::kOk) << cap;
    if (r.iterations >= cap) {
      EXPECT_EQ(r.status, SolveStatus::kSearchStopped) << "cap " << cap << ", " << r.iterations << " iterations: "
                                                       << r.reason;
      ++stopped;
    } else {
      EXPECT_EQ(r.status, SolveStatus::kNoSolutionInLimits) << "cap " << cap << ": " << r.reason;
      ++complete;
    }
  }
  std::cout << "[pcc] iteration caps: " << stopped << " searches stopped by the cap, " << complete
            << " complete (the full search takes " << full.iterations << " iterations)\n";
  EXPECT_GT(stopped, 0);
}

// The anytime search cut before any polish: with an iteration budget of two
// (max_iterations = max_total_iterations = 2), a far jump's warm start spends
// it, and the best family member seen within the limits is the answer,
// unpolished (exact by construction, and checked). It must be exact, within
// limits, and never claimed minimal.
TEST(SolverGlobal, ASearchCutBeforeAnyPolishAnswersWithAnExactMember) {
  const RobotModel m = default_model();
  SolverOptions o;
  o.max_iterations = o.max_total_iterations = 2;
  const Solver solver(m, o);
  auto g = rng(72);
  const int n = std::max(40, cases() / 50);
  // About 1 in 4 000 of these targets is not answered within 2 iterations
  // (the last resorts' member scans answer the rest without one): the draw
  // goes on past n (up to 400 n) until one is, so that the status of a cut
  // search is checked at every seed, from generators with every length in
  // the top tenth of its range, where few members are within the limits
  // (about 1 in 22 is cut; seed 7 drew none in 16 000 of the first kind).
  int members = 0, refused = 0, drawn = 0;
  for (int i = 0; i < 400 * n && (i < n || refused == 0); ++i, ++drawn) {
    Configuration gen = random_configuration(g, m, 0.9);
    if (i >= n)
      for (int k = 0; k < kNumSegments; ++k) {
        const SegmentLimits& l = m.segments[k];
        gen[k].length = uniform(g, l.length_max - 0.1 * (l.length_max - l.length_min), l.length_max);
      }
    const Configuration prev = random_configuration(g, m, 0.9);
    const TargetPose t = target_of(gen);
    const SolveResult r = solver.solve(t, prev);
    if (r.status != SolveStatus::kOk) {
      // Every target here is reachable within the limits (the FK of `gen`):
      // a search cut short must say so, never no_solution_in_limits (#22).
      EXPECT_EQ(r.status, SolveStatus::kSearchStopped) << "case " << i << ": " << r.reason;
      EXPECT_NE(std::strstr(r.reason, "search stopped at max_total_iterations"), nullptr) << r.reason;
      EXPECT_STREQ(to_string(r.status), "search_stopped");
      ++refused;
      continue;
    }
    EXPECT_TRUE(reaches(r.configuration, t)) << "case " << i;
    EXPECT_TRUE(within_limits(m, r.configuration)) << "case " << i;
    if (r.seeds_tried == 1 && r.certificate.global_stage) {  // no polish ran: the warm start's or a member
      EXPECT_FALSE(r.certificate.minimal) << "case " << i;
      ++members;
    }
  }
  std::cout << "[pcc] search cut before any polish: " << members << " / " << drawn << " answered without a polish, "
            << refused << " refused\n";
  EXPECT_GE(members, n / 4);
  EXPECT_GT(refused, 0) << "no search was cut short: the search_stopped status went untested";
}


// Far targets of the degenerate kinds that are the norm, each from a far
// previous configuration, passed to check(generator, previous, kind):
// planar configurations (every bend in one plane: the family's degenerate-
// plane chart, Eq. (56)), tip half-turns (a planar C-shape whose bends add
// up to pi: the tip frame turned by pi from the base), the straight home
// pose, and with `general` a general configuration too.
template <typename Check>
void for_degenerate_far_targets(std::mt19937_64& g, const RobotModel& m, int n, bool general, Check check) {
  for (int i = 0; i < n; ++i) {
    Configuration planar = random_configuration(g, m, 0.8);
    for (int k = 0; k < 3; ++k) planar[k].phi = uniform(g, 0, 1) < 0.5 ? 0.0 : M_PI;
    check(planar, random_configuration(g, m, 0.8), "planar");
    Configuration half = planar;
    const double a = uniform(g, 0.2, 0.8), b = uniform(g, 0.1, 1.0 - a);
    half[0].theta = a * M_PI, half[1].theta = b * M_PI, half[2].theta = (1.0 - a - b) * M_PI;
    for (auto& seg : half) seg.phi = 0.0;
    check(half, random_configuration(g, m, 0.8), "half-turn");
    check(straight_configuration(m), random_configuration(g, m, 0.8), "straight");
    if (general) check(random_configuration(g, m, 0.9), random_configuration(g, m, 0.9), "general");
  }
}

struct FarCounts {
  int solved = 0, no_costlier = 0, total = 0;
};

// The target of gen solved from prev: exact and within the limits when
// solved (counted), and whether it is no costlier than the generator.
void count_far_answer(const Solver& solver, const Configuration& gen, const Configuration& prev, const char* kind,
                      FarCounts* c) {
  const TargetPose t = target_of(gen);
  const SolveResult r = solver.solve(t, prev);
  ++c->total;
  if (r.status != SolveStatus::kOk) {
    std::cout << "[pcc] " << kind << " far target not solved: " << r.reason << "\n";
    return;
  }
  ++c->solved;
  EXPECT_TRUE(reaches(r.configuration, t)) << kind;
  EXPECT_TRUE(within_limits(solver.model(), r.configuration)) << kind;
  c->no_costlier += r.cost <= solver.cost(gen, prev) * (1 + 1e-9) + 1e-12;
}

// The global stage on the degenerate targets: exact, within limits, no
// costlier than the generator; with the bundled configs' posture pull too.
TEST(SolverGlobal, DegenerateFarTargetsAreSolvedExactly) {
  auto g = rng(92);
  const RobotModel m = default_model();
  const Solver solver(m);
  SolverOptions pulled;
  pulled.posture.weight = 0.02;  // the bundled configs': answers pulled toward straight are exact too
  const Solver posture(m, pulled);
  FarCounts plain, pull;
  for_degenerate_far_targets(g, m, std::max(30, cases() / 40), false,
                             [&](const Configuration& gen, const Configuration& prev, const char* kind) {
                               count_far_answer(posture, gen, prev, kind, &pull);
                               count_far_answer(solver, gen, prev, kind, &plain);
                             });
  std::cout << "[pcc] degenerate far targets: solved " << plain.solved << " / " << plain.total
            << ", no costlier than the generator " << plain.no_costlier << "; with the posture solved " << pull.solved
            << "\n";
  EXPECT_GE(plain.solved, plain.total * 99 / 100);
  EXPECT_GE(pull.solved, pull.total * 99 / 100);
  EXPECT_GE(plain.no_costlier, plain.total * 95 / 100);
}

// The same on an all-inextensible robot, where the roots are found by Newton
// in the family's chart (tip 1 on the tip sphere, or on the plane of a
// coplanar target: the planar and half-turn targets) and the SQP where that
// fails: every one is solved exactly (the generator is a root within the
// limits), and nearly none costs more than the generator's root. The
// straight home pose, at full reach, is singular (a double root): Newton
// stops at near-straight points exact to the bar but up to 1e-4 costlier
// than straight, and without add_root's straight try 8-58 % of the answers
// were such points (nine seeds of 50; docs/benchmarks.md, twelfth session).
// None may be now.
TEST(SolverGlobal, DegenerateFarTargetsOfAnInextensibleRobotAreSolvedExactly) {
  auto g = rng(93);
  RobotModel m = default_model();
  for (auto& seg : m.segments) seg.length_min = seg.length_max = seg.length_nominal;
  const Solver solver(m);
  FarCounts c, straight;
  for_degenerate_far_targets(g, m, std::max(30, cases() / 40), true,
                             [&](const Configuration& gen, const Configuration& prev, const char* kind) {
                               const bool home = std::string(kind) == "straight";
                               count_far_answer(solver, gen, prev, kind, home ? &straight : &c);
                             });
  std::cout << "[pcc] inextensible degenerate far targets: solved " << c.solved << " / " << c.total
            << ", no costlier than the generator " << c.no_costlier << "; straight: solved " << straight.solved
            << " / " << straight.total << ", no costlier " << straight.no_costlier << "\n";
  EXPECT_EQ(c.solved, c.total);
  EXPECT_GE(c.no_costlier, c.total * 95 / 100);
  EXPECT_EQ(straight.solved, straight.total);
  EXPECT_EQ(straight.no_costlier, straight.total);
}

// Targets whose only in-limit solutions are corner slivers (two or three
// segments at or near theta_max; issue #22's false refusals): FK of a
// configuration within every limit, from a random or straight previous one.
// The family samples miss the sliver; the walk-in clamped onto the limits
// it crosses (Run::kFromLimits) finds it. Seeded cases of a 3 000-target
// study on config/default.yaml in which 10 were refused; these 6 are solved
// by that change (the other 4 were left to later ones; today's gate is
// the false-refusal study, ctest false_refusals_*).
// The generator is within the limits, and the solve from prev answers it
// exactly within them (the checks of the false-refusal tests below).
SolveResult expect_in_limit_target_solved(const Solver& solver, const Configuration& gen, const Configuration& prev,
                                          std::size_t k) {
  const RobotModel& m = solver.model();
  EXPECT_TRUE(within_limits(m, gen)) << k;
  const TargetPose t = target_of(gen);
  const SolveResult r = solver.solve(t, prev);
  EXPECT_EQ(r.status, SolveStatus::kOk) << "case " << k << ": " << r.reason;
  EXPECT_TRUE(r.status != SolveStatus::kOk || reaches(r.configuration, t)) << k;
  EXPECT_TRUE(r.status != SolveStatus::kOk || within_limits(m, r.configuration)) << k;
  return r;
}

// A config's solver with its iteration cap set; uncapped_solver() lifts it,
// as the false-refusal study runs ("without a budget").
Solver capped_solver(const Config& c, int max_total_iterations) {
  SolverOptions o = c.solver;
  o.max_total_iterations = max_total_iterations;
  return Solver(c.robot, o, c.actuators);
}

Solver uncapped_solver(const Config& c) { return capped_solver(c, 1 << 20); }

// The shipped cap before it was raised to SolverOptions' 4000: the cap
// under which the fallbacks' share of it was found to matter.
constexpr int kOldDefaultCap = 800;

TEST(SolverGlobal, CornerSliversWithinTheLimitsAreFound) {
  const RobotModel m = default_model();
  const Solver solver(m);
  struct Case {
    std::array<double, 9> gen, prev;  // (theta, phi, length) per segment
  };
  const std::vector<Case> cases = {
      {{3.14159, 0.5080855216114446, 0.09609398064984473, 3.0832983245066305, 2.283555128226455, 0.11047385260657518, 3.14159, -2.43562127123974, 0.07490829510843526},
       {0.0, 0.0, 0.12, 0.0, 0.0, 0.12, 0.0, 0.0, 0.09}},
      {{3.14159, -2.5709498612206314, 0.1386828152427169, 2.060749753051966, -1.5985149313256968, 0.08, 3.14159, -1.2566064579473306, 0.07634128226852253},
       {0.0, 0.0, 0.12, 0.0, 0.0, 0.12, 0.0, 0.0, 0.09}},
      {{2.4467146967860325, -2.508757078314634, 0.15302721731026592, 3.14159, -0.19179050374752515, 0.08, 0.24557623531169187, -0.6140491502812391, 0.08461087719204698},
       {3.14159, 0.2947881931592149, 0.11644583807308032, 2.3878392733430407, -0.9885059954531235, 0.0965832567988767, 2.6372744597663145, -0.09579689509289446, 0.08356031343932757}},
      {{3.14159, -2.2477069032579493, 0.11997681523325798, 0.684305069034596, -3.0628528528677883, 0.15835165557311942, 2.4435849127823155, -1.6970848977943864, 0.10714688959869753},
       {0.0, 0.0, 0.12, 0.0, 0.0, 0.12, 0.0, 0.0, 0.09}},
      {{3.14159, -2.379241661900615, 0.16, 0.0, -0.8182469426653798, 0.16, 3.14159, -0.32224493069774063, 0.08503330358726716},
       {0.0, 0.0, 0.12, 0.0, 0.0, 0.12, 0.0, 0.0, 0.09}},
      {{3.14159, -1.5883412085231485, 0.08, 1.6167027602527044, -0.7249711227612292, 0.15851954315083386, 2.7247213049515113, -2.53304750380009, 0.06293549877730893},
       {2.466252801459681, 0.3362133333978967, 0.16, 2.29607355510364, 2.461540276255641, 0.13507989775328927, 1.5117573526451666, 1.035699312644227, 0.10728083579663111}},
  };
  auto config = [](const std::array<double, 9>& v) {
    Configuration q;
    for (int i = 0; i < kNumSegments; ++i) q[i] = SegmentParams{v[3 * i], v[3 * i + 1], v[3 * i + 2]};
    return q;
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const Configuration gen = config(cases[k].gen), prev = config(cases[k].prev);
    const SolveResult r = expect_in_limit_target_solved(solver, gen, prev, k);
    if (r.status == SolveStatus::kOk) {
      EXPECT_LE(r.cost, solver.cost(gen, prev) * (1 + 1e-9) + 1e-12) << k;
    }
  }
}

// Corners of three limits, isolated points of the in-limit set: segment 2
// on theta_max with lengths 1 and 2 on length_min (config/default.yaml,
// seed 66 of the false-refusal study, target 16111, from its previous and
// from straight), and segments 1 and 2 on theta_max with segment 2's length
// fixed (bench/robots/long_reach.yaml, seed 32, target 7018, from
// straight). The compass search within the family stops short of them and
// the pinned walks from there do not arrive; Newton in the family's chart
// on the three limits as equalities (corner_newton in global.cpp) lands on
// them. Without the iteration cap, as the study runs.
TEST(SolverGlobal, CornersOfThreeLimitsAreFoundByNewtonInTheChart) {
  struct Case {
    const char* config;
    Configuration gen, prev;
  };
  const Configuration gen_default{{{2.9413835182185881, 0.60354892319428322, 0.08},
                                   {3.1415899999999999, -0.64627097004511924, 0.08},
                                   {2.9392480713728539, -0.46593598003502601, 0.11980794696347596}}};
  const Case cases[] = {
      {"/config/default.yaml", gen_default,
       {{{3.1415899999999999, -2.4447471964226759, 0.16},
         {0.93804621507820074, -2.7057927194383686, 0.098298055220104763},
         {0.25510672408551355, -2.7376684336579822, 0.09171996976120772}}}},
      {"/config/default.yaml", gen_default, {{{0, 0, 0.12}, {0, 0, 0.12}, {0, 0, 0.09}}}},
      {"/bench/robots/long_reach.yaml",
       {{{2.0, 0.31595011195587119, 0.27772109165338354},
         {1.6000000000000001, 0.91883723398460493, 0.25},
         {1.5074940045017184, 0.096872080046626508, 0.17868083519377453}}},
       {{{0, 0, 0.26}, {0, 0, 0.25}, {0, 0, 0.16}}}},
  };
  for (std::size_t k = 0; k < std::size(cases); ++k) {
    const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + cases[k].config);
    const Solver solver = uncapped_solver(c);
    expect_in_limit_target_solved(solver, cases[k].gen, cases[k].prev, k);
  }
}

// Segments 2 and 3 near half-turns that nearly close a loop behind a bent
// segment 1, segment 3 on theta_max, from straight, on config/chamber.yaml
// (seeds 44 and 74 of the false-refusal study, targets 12526 and 16458):
// no family sample, compass search or corner comes near, and the SQP from
// straight ends elsewhere. Seeds with segment 1 from the goal's z axis and
// distance and the pair on theta_max in one plane (Search::try_loops) do.
TEST(SolverGlobal, NearLoopsOfTwoHalfTurnsAreFoundFromLoopSeeds) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/chamber.yaml");
  const Solver solver = uncapped_solver(c);
  const Configuration generators[] = {
      {{{1.4835334328292917, -0.48713551815930334, 0.15967588897773638},
        {2.9869981361001083, 1.5860192217088649, 0.13118414236521175},
        {3.1415899999999999, 1.2026930809697101, 0.10891694175514544}}},
      {{{0.5592665404182523, -1.224303634332448, 0.15721219413765308},
        {2.7340539430166002, -1.6914939055208495, 0.12814882586705542},
        {3.1415899999999999, -1.4884259762331509, 0.08804337073451704}}},
  };
  for (std::size_t k = 0; k < std::size(generators); ++k)
    expect_in_limit_target_solved(solver, generators[k], c.robot.initial, k);
}

// A far jump whose least-change answer (J 9.68, the generator's 15.62) is
// reached only from members outside the limits whose walks in stalled at
// their first iteration: clamped with every length on length_min, the active
// set cannot hold all the limits. The answer was a corner at J 21.63, costlier
// than the generator (seed 11, case 75 of FarJumpsAreSolvedExactlyAndLeastChange
// at --cases=2000); the pinned walk from a stalled member that starts below
// the best J finds it.
TEST(SolverGlobal, AWalkInThatStallsAtACornerIsWalkedPinned) {
  const Solver solver(default_model());
  const Configuration gen{{{2.7523437400656423, -2.7582210345223341, 0.14752748918420033},
                           {2.7251528794219357, -1.8182837869784747, 0.15895251684446185},
                           {1.3649188059515402, -1.000009825783613, 0.070838357619330272}}};
  const Configuration prev{{{0.037668637700712049, -0.28470709666528515, 0.08411483183472282},
                            {0.019359878225698825, -0.91408351698453982, 0.12227956618459149},
                            {1.6213358293974516, -1.112539100278132, 0.091832808285934792}}};
  const SolveResult r = expect_in_limit_target_solved(solver, gen, prev, 0);
  ASSERT_EQ(r.status, SolveStatus::kOk);
  EXPECT_LE(r.cost, solver.cost(gen, prev)) << "the generator is a cheaper answer";
  const double reference = fine_family_search(solver, target_of(gen), prev);
  EXPECT_LE(r.cost, reference * (1 + 1e-4)) << "the fine search finds J " << reference;
}

// Curled targets near the base (every segment bent by 2-3 rad): the chord of
// segment 1 meets the tip sphere again only in a thin band of directions, and
// the family search saw 13-31 exact members of 256 and refused them, from
// straight and from a random previous configuration alike (a held-out study
// of 10 000 in-limit targets per config found them). Inputs from that study.
TEST(SolverGlobal, CurledTargetsNearTheBaseAreFound) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  const Solver solver(c.robot, c.solver, c.actuators);  // as shipped: the posture on, no budget
  ASSERT_EQ(c.solver.time_budget_ns, 0);
  const std::vector<Configuration> gens = {
      {{{3.0747892267345183, -2.1740347532206474, 0.092975529401787632},
        {2.1625328035864211, -1.889382482608444, 0.16},
        {2.7227694616387672, 2.7996249924646719, 0.064664694303905271}}},
      {{{3.1415899999999999, 1.4647448076200238, 0.11102789444320726},
        {2.8175282202990961, 1.8291953484396011, 0.14124854914258841},
        {2.9539447478925256, 1.7054541611190581, 0.059999999999999998}}},
      {{{3.0770396318352331, 0.10607446077898697, 0.15473689505332705},
        {2.2824306937446601, -1.56649424245771, 0.081922640215033066},
        {3.1415899999999999, -1.1784894454914516, 0.060008554877525502}}},
  };
  for (std::size_t k = 0; k < gens.size(); ++k) {
    for (const Configuration& prev : {c.robot.initial, gens[(k + 1) % gens.size()]})
      expect_in_limit_target_solved(solver, gens[k], prev, k);
  }
}

// An inextensible robot with a stiff base segment (bench/robots/short_curl.yaml):
// targets whose generator has a segment exactly at theta_max. Newton's root
// came out a rounding error beyond the limit and was discarded as outside
// it, and the few seeds were mostly members beyond theta_max of segment 1
// (1 rad); the study refused 502 of 20 000 such targets, now 36.
TEST(SolverGlobal, InextensibleRootsOnALimitAreAnswers) {
  RobotModel m;
  m.segments = {SegmentLimits{0.05, 0.05, 0.05, 1.0}, SegmentLimits{0.04, 0.04, 0.04, 3.0},
                SegmentLimits{0.03, 0.03, 0.03, 3.14159}};
  m.initial = straight_configuration(m);
  const Solver solver(m);
  const std::vector<std::pair<Configuration, Configuration>> cases = {
      {{{{0.39339276778991261, -0.38051507656704864, 0.05}, {3.0, 1.0091712136489095, 0.04},
         {2.7393498641498399, 0.13493277989716157, 0.03}}},
       m.initial},
      {{{{0.7005676621405087, 0.078514633584846116, 0.05}, {0.79475655227284858, 2.1062563295615542, 0.04},
         {3.14159, 1.2475048412623195, 0.03}}},
       {{{0.018609262878235566, -1.875991104602357, 0.05}, {1.7573387122038198, -1.6803452492292663, 0.04},
         {2.5567322578312952, 0.3327834072065059, 0.03}}}},
      {{{{0.66195760727770525, -0.020603520749253867, 0.05}, {1.616757114829686, -0.45106744923463626, 0.04},
         {3.14159, 2.6138514433755544, 0.03}}},
       m.initial},
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    expect_in_limit_target_solved(solver, cases[k].first, cases[k].second, k);
  }
}


// Every segment exactly on theta_max = 3.14159, a hair below a half-turn:
// the only configurations within the limits are at that corner or within
// ~(pi - theta_max) of it, where the pose's Jacobian has two orientation
// rows of that size. Every walk in crawled along them to ~1e-7 and the
// study refused 14 of its 20 such targets in 20 000; corner_all_theta_max
// solves the corner as its own problem. Seeded: lengths anywhere in their
// range or on a bound, from straight or from a random in-limit previous.
TEST(SolverGlobal, ThreeSegmentsOnThetaMaxNearAHalfTurnAreFound) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  const Solver solver(c.robot, c.solver, c.actuators);  // as shipped: the posture on, no budget
  // Found at seed 11: lengths 1 and 2 on length_max. The corner's lengths
  // come out of the ill-conditioned 3 x 3 system 1.6e-10 m beyond the bound
  // (refused while the snap onto a bound allowed 1.2e-10 m).
  expect_in_limit_target_solved(solver,
                                {{{3.1415899999999999, 2.4163324098337871, 0.16},
                                  {3.1415899999999999, 0.012777235759779071, 0.16},
                                  {3.1415899999999999, 2.3741829771810155, 0.094595133933720071}}},
                                {{{0.84562998085551155, 3.0576365785378457, 0.10560838660022236},
                                  {0.057042203034928719, -0.95287705582213356, 0.14718984540552305},
                                  {2.6215336789989152, 3.0118722914026392, 0.059999999999999998}}},
                                1000);
  // Found by study_false_refusals at 100 000 targets (tendon, seed 9; from
  // straight): length 3 on length_min came out 2e-9 m beyond it. With a
  // length this near a bound it is put on it and the others solved again
  // (kCornerLengthSnap_m). Without the iteration cap, as in the study (the
  // corner is the last resort but one: 1 255 iterations before it).
  {
    const Config t = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
    SolverOptions uncapped = t.solver;
    uncapped.max_total_iterations = 1 << 20;
    expect_in_limit_target_solved(Solver(t.robot, uncapped, t.actuators),
                                  {{{3.14159, -0.17275964659873733, 0.14998127201162625},
                                    {3.14159, -1.263732340434027, 0.14518273280225236},
                                    {3.14159, -0.17582099250708616, 0.06}}},
                                  t.robot.initial, 1001);
  }
  std::mt19937_64 g = rng(2201);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto length = [&](const SegmentLimits& l) {
    const double a = u(g);
    return a < 0.2 ? l.length_min : a < 0.4 ? l.length_max : l.length_min + (l.length_max - l.length_min) * u(g);
  };
  const int n = std::max(10, cases() / 100);
  for (int k = 0; k < n; ++k) {
    Configuration gen, prev;
    for (int i = 0; i < kNumSegments; ++i) {
      const SegmentLimits& l = c.robot.segments[i];
      gen[i] = SegmentParams{l.theta_max, -M_PI + 2.0 * M_PI * u(g), length(l)};
      prev[i] = SegmentParams{l.theta_max * u(g), -M_PI + 2.0 * M_PI * u(g), length(l)};
    }
    expect_in_limit_target_solved(solver, gen, k % 2 ? prev : c.robot.initial, k);
  }
}

// Two segments on theta_max = 3.14159 and the lengths on their bounds: four
// or five unknowns for the six pose equations, an isolated corner that no
// member of the 3-D family comes near (the study's last refusals: default
// and tendon, seed 7, 0.63 from the nearest of 4 352 members; chamber, seed
// 20261217, with segment 1 free). Found by the pinned walk from the family's
// slice theta_1 = theta_max (case 0) and from points of the two-on-theta_max
// orientation curves (cases 1-4, chamber's). Then seeded: every length at
// length_min, segment 1 and another on theta_max (45 of 4 000 refused
// without both, 7 with the slice alone). Without the iteration cap, as in
// the study.
TEST(SolverGlobal, TwoSegmentsOnThetaMaxWithTheLengthsOnTheirBoundsAreFound) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  const Solver solver = uncapped_solver(c);
  const std::vector<Configuration> corners = {
      {{{3.1415899999999999, 2.1167670291641354, 0.08}, {2.7851546804162712, -2.2162130248006275, 0.08},
        {3.1415899999999999, 2.9517874061731089, 0.06}}},
      {{{3.1415899999999999, -2.1151530757210129, 0.08}, {3.0394497789624122, 2.0746080885405416, 0.08},
        {3.1415899999999999, -0.95128219397029845, 0.06}}},
      {{{3.1415899999999999, 0.83606655966652799, 0.08}, {3.1302572069948691, 1.9530097951169534, 0.08},
        {3.1415899999999999, -0.63442479517461559, 0.06}}},
      {{{3.1415899999999999, 2.1587354694768086, 0.08}, {3.0766789844941358, -1.5827324173677166, 0.08},
        {3.1415899999999999, 1.0558391579558508, 0.06}}},
      {{{3.1415899999999999, 1.47751639958026, 0.08}, {3.1359082508052714, 2.9357607415561287, 0.08},
        {3.1415899999999999, 2.2951474193879733, 0.06}}},
  };
  for (std::size_t k = 0; k < corners.size(); ++k) expect_in_limit_target_solved(solver, corners[k], c.robot.initial, k);
  const Config chamber = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/chamber.yaml");
  expect_in_limit_target_solved(uncapped_solver(chamber),
                                {{{1.344997264114574, -1.6139859189918189, 0.16},
                                  {3.1415899999999999, 2.6555424904286591, 0.13480805334579954},
                                  {3.1415899999999999, 2.7821263585438718, 0.089521337535847942}}},
                                chamber.robot.initial, 100);
  std::mt19937_64 g = rng(2203);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = std::max(40, cases() / 5);
  for (int k = 0; k < n; ++k) {
    Configuration gen, prev;
    const int other = u(g) < 0.5 ? 1 : 2;  // the second segment on theta_max
    for (int i = 0; i < kNumSegments; ++i) {
      const SegmentLimits& l = c.robot.segments[i];
      const double theta = i == 0 || i == other ? l.theta_max : l.theta_max * u(g);
      gen[i] = SegmentParams{theta, -M_PI + 2.0 * M_PI * u(g), l.length_min};
      prev[i] = SegmentParams{l.theta_max * u(g), -M_PI + 2.0 * M_PI * u(g),
                              l.length_min + (l.length_max - l.length_min) * u(g)};
    }
    expect_in_limit_target_solved(solver, gen, k % 2 ? prev : c.robot.initial, 200 + k);
  }
}

// An isolated corner of the limits: segments 1 and 3 on theta_max, segment 2
// within 0.0021 rad of it, every length at length_min (near three
// half-turns). Its one solution within the limits is a point of the
// two-on-theta_max curve between the scan's rows, found by the search along
// the curve (corner.cpp); found at seed 6 of TwoSegmentsOnThetaMax... below,
// refused before (after exactly 800 iterations, as no_solution_in_limits).
TEST(SolverGlobal, AnIsolatedCornerNearThreeHalfTurnsIsFoundWithinTheDefaultCap) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  const Solver solver(c.robot, c.solver, c.actuators);
  const Configuration gen{{{3.1415899999999999, -1.4317826318503759, 0.080000000000000002},
                           {3.1395010227701241, 1.3962454086815015, 0.080000000000000002},
                           {3.1415899999999999, -3.0269466361756932, 0.059999999999999998}}};
  const Configuration prev{{{0.023630656871804687, -0.79302805549695066, 0.095235262057495038},
                            {0.2770864494913558, 2.5959552092060871, 0.089698445536727553},
                            {2.0519262202197339, -2.2837702728736011, 0.085697669081919461}}};
  expect_in_limit_target_solved(solver, gen, prev, 0);
}

// The inextensible study robot (bench/robots/short_curl.yaml): roots within
// the limits that Newton's runs from the seeds never reached. Cases 0 and 1
// sit on theta_max of two segments (or one and a bend of 0) and are found by
// the pinned walk from the roots beyond the limits; cases 2 and 3 only have
// a seed near them in solve_all's dense set, the third pass. Inputs from the
// study (seed 20261217), without the iteration cap, as there.
TEST(SolverGlobal, InextensibleRootsTheSeedsMissAreFound) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/bench/robots/short_curl.yaml");
  const Solver solver = uncapped_solver(c);
  const std::vector<std::pair<Configuration, Configuration>> cases = {
      {{{{1.0, 2.3762523147796681, 0.05}, {1.3269893320733599, 1.7690124795808178, 0.04},
         {3.14159, 0.15612581247079538, 0.03}}},
       {{{0.75323251120085344, 1.4811622940705567, 0.05}, {3.0, -1.8992484078247376, 0.04},
         {3.14159, -2.1384650385567721, 0.03}}}},
      {{{{1.0, -1.0228890031859246, 0.05}, {0.54450379437059071, 0.92238414663752444, 0.04},
         {0.0, 0.12096481270834847, 0.03}}},
       {{{0.48925112575524027, -1.6104355231513718, 0.05}, {3.0, 0.93992040393656495, 0.04},
         {0.53725732397820458, 2.2444601256983461, 0.03}}}},
      {{{{0.71436997777773292, 2.624344240723226, 0.05}, {3.0, 1.7472385626778335, 0.04},
         {3.1353682437262997, 1.6594243329741651, 0.03}}},
       {{{0.7727389675776839, 0.85037538850383143, 0.05}, {3.0, -2.7440507325359702, 0.04},
         {0.51169345043809222, -2.4634819633167693, 0.03}}}},
      {{{{1.0, 3.0356242333226007, 0.05}, {2.565795497430265, -0.59716194689517899, 0.04},
         {3.14159, -1.2468594909053021, 0.03}}},
       c.robot.initial},
  };
  for (std::size_t k = 0; k < cases.size(); ++k)
    expect_in_limit_target_solved(solver, cases[k].first, cases[k].second, k);
}

// An inextensible robot of three half-turn segments
// (bench/robots/half_turns.yaml): segments 2 and 3 on theta_max in nearly
// one plane, from straight (seed 10 of the false-refusal study, target
// 18438).
// No seed's Newton run reaches the root and the corner searches need a
// segment on theta_max; the members nearest the limits moved within the
// family (refine_in_family, also run for inextensible robots when nothing
// else was found) reach it.
TEST(SolverGlobal, InextensibleNearHalfTurnsClosingALoopAreFound) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/bench/robots/half_turns.yaml");
  const Solver solver = uncapped_solver(c);
  const Configuration generator = {{{1.5878661032404668, -2.0524737870758702, 0.1},
                                    {3.1415899999999999, 0.41371116116557793, 0.1},
                                    {3.1415899999999999, 0.37262370215830432, 0.1}}};
  expect_in_limit_target_solved(solver, generator, c.robot.initial, 0);
}

// The same robot with segments 2 and 3 exactly on theta_max (seed 80 of the
// study, target 17365, from a far previous configuration): a corner of two
// on theta_max. The corner scan reads a curve point's lengths off the
// position; with every length fixed it cannot, so every point was within
// the limits by their violation alone and the walks started from arbitrary
// ones. Its points are ranked by their position miss too (curve_score in
// corner.cpp).
TEST(SolverGlobal, InextensibleLoopOnTwoThetaMaxIsFoundByItsPositionMiss) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/bench/robots/half_turns.yaml");
  const Solver solver = uncapped_solver(c);
  const auto& [generator, previous] = kHalfTurnsLoopOnThetaMax;
  expect_in_limit_target_solved(solver, generator, previous, 0);
  // Also within a cap of 800: with nothing within the limits after the
  // first two passes, the fallbacks run before the dense pass, which took
  // the whole cap (2 158 iterations) and found nothing here. The dense pass
  // is cut after the answer, so it is not certified minimal.
  const SolveResult r = expect_in_limit_target_solved(capped_solver(c, kOldDefaultCap), generator, previous, 1);
  EXPECT_FALSE(r.certificate.minimal);
  expect_in_limit_target_solved(Solver(c.robot, c.solver, c.actuators), generator, previous, 2);  // as shipped
}

// Near-loops of the same robot with one segment of the pair exactly on
// theta_max and the other within 0.12 rad of it (seeds 37, 53 and 88 of the
// study, targets 651, 9426 and 9846). The loop seeds' SQP runs stop at the
// limit, about 1e-4 m short of the root; the run that ended nearest is
// walked pinned (Search::try_loops). The first is found within a cap of
// 800 too.
TEST(SolverGlobal, NearLoopsWithASegmentOnThetaMaxAreWalkedPinnedFromTheNearestLoopSeed) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/bench/robots/half_turns.yaml");
  const Solver solver = uncapped_solver(c);
  const Configuration straight = c.robot.initial;
  const GeneratedCase cases[] = {
      {{{{0.0, -0.80939831744464952, 0.1}, {3.0192664222717385, -2.5425391066116392, 0.1},
         {3.1415899999999999, -2.5854382989109963, 0.1}}},
       {{{0.27919637116727658, 1.1188273439770846, 0.1}, {2.5653303059804737, -3.1106047570788062, 0.1},
         {0.0, -1.8217443231196477, 0.1}}}},
      {{{{0.0, 1.160532869326766, 0.1}, {3.0390646582236522, -1.3692805869676321, 0.1},
         {3.1415899999999999, -1.3789991811581814, 0.1}}},
       straight},
      {{{{1.9433630293326016, 2.1882306724175615, 0.1}, {3.1415899999999999, -2.2182867480691892, 0.1},
         {3.141113388864432, -2.2297364991599564, 0.1}}},
       straight},
  };
  for (std::size_t k = 0; k < std::size(cases); ++k)
    expect_in_limit_target_solved(solver, cases[k].generator, cases[k].previous, k);
  expect_in_limit_target_solved(capped_solver(c, kOldDefaultCap), cases[0].generator, cases[0].previous,
                                std::size(cases));
}

// Half-turn, straight, half-turn on the same robot, from straight (seed 3 of
// the study at a cap of 800, targets 886 and 4584): a corner of two
// segments on theta_max that walk_two_on_theta_max reaches in 7 iterations,
// but the first two root passes took all 800 and the solve ended
// search_stopped. They leave kFallbackShare of the cap to the fallbacks.
TEST(SolverGlobal, TheRootPassesLeaveTheFallbacksAShareOfTheIterationCap) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/bench/robots/half_turns.yaml");
  const Solver capped = capped_solver(c, kOldDefaultCap);
  const Configuration generators[] = {
      {{{3.1415899999999999, 0.39769835855020963, 0.1}, {0.0, 1.0541203004030626, 0.1},
        {3.1415899999999999, 0.87611309950963978, 0.1}}},
      {{{3.1415899999999999, -0.55168988969575539, 0.1}, {0.0, -1.6002840197161214, 0.1},
        {3.1415899999999999, -0.910886056244951, 0.1}}},
  };
  for (std::size_t k = 0; k < std::size(generators); ++k) {
    const SolveResult r = expect_in_limit_target_solved(capped, generators[k], c.robot.initial, k);
    EXPECT_LE(r.iterations, kOldDefaultCap) << k;
    EXPECT_FALSE(r.certificate.minimal) << k << ": the dense pass did not run";
  }
}

// Mixed robots (the default robot with one or two segments made
// inextensible, posture off) and corner targets of the false-refusal study
// at the shipped cap (targets with segments on theta_max and lengths on
// their bounds, seeds 1-4): a cap of 800 stopped 88 of 400 000, where the
// sparse passes found nothing within the limits and the walks in from
// outside took the cap before the dense pass or its walks could answer
// (search_stopped, honestly). They need 803-2 058 iterations; the shipped
// cap of 4000 answers them all (docs/benchmarks.md, twentieth session).
TEST(SolverGlobal, MixedRobotsAnswerCornerTargetsWithinTheShippedCap) {
  struct MixedCase {
    std::vector<int> fixed;  // the inextensible segments, at length_nominal
    GeneratedCase c;
  };
  const Configuration straight = straight_configuration(default_model());  // the same with any segment fixed
  const MixedCase cases[] = {
      {{0},
       {{{{3.1415899999999999, 2.8456585626889428, 0.12}, {3.1415899999999999, -2.0759879072930372, 0.11205933631325658},
          {3.1333226968953993, 2.8017608211747538, 0.11408275630899239}}},
        straight}},
      {{0, 1},
       {{{{3.0625915765018341, -2.2083996203144753, 0.12}, {1.0150627084706196, -0.58476952175020935, 0.12},
          {3.1415899999999999, -2.6674468502750539, 0.060000856772732071}}},
        straight}},
      {{1, 2},
       {{{{2.5405982891960512, -2.486537242348152, 0.15624648233133698}, {3.1415899999999999, -1.6871885522458472, 0.12},
          {2.5681613742016074, -1.2471832359980946, 0.089999999999999997}}},
        straight}},
  };
  for (std::size_t k = 0; k < std::size(cases); ++k) {
    RobotModel m = default_model();
    for (int i : cases[k].fixed) m.segments[i].length_min = m.segments[i].length_max = m.segments[i].length_nominal;
    SolverOptions old_cap;
    old_cap.max_total_iterations = kOldDefaultCap;
    const SolveResult stopped = Solver(m, old_cap).solve(target_of(cases[k].c.generator), cases[k].c.previous);
    EXPECT_EQ(stopped.status, SolveStatus::kSearchStopped) << k << ": " << stopped.reason;
    const Solver shipped(m);
    const SolveResult r = expect_in_limit_target_solved(shipped, cases[k].c.generator, cases[k].c.previous, k);
    EXPECT_LE(r.iterations, SolverOptions{}.max_total_iterations) << k;
  }
}

// A target of the bundled robot beyond its limits (the FK of segment 1 at
// 0.19 m against length_max 0.16 m): a cap of 800 stopped its search before
// the dense pass's walks had run (search_stopped: not a proof). Within the
// shipped cap the search completes and proves it (no_solution_in_limits),
// in about the same time: a refusal's time is the dense pass's 4 096
// members and the corner searches, not the iterations
// (docs/benchmarks.md, twentieth session).
TEST(SolverGlobal, AnUnreachableTargetIsProvedWithinTheShippedCap) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  const Configuration beyond{{{1.5494284302460213, -2.9416664213423576, 0.19029173902732555},
                              {0.7463026434860871, -0.88740147613188913, 0.16394673314759653},
                              {1.6721892415488018, -3.0753818091724572, 0.1522859191926289}}};
  ASSERT_FALSE(within_limits(c.robot, beyond));
  const TargetPose t = target_of(beyond);
  const SolveResult stopped = capped_solver(c, kOldDefaultCap).solve(t, c.robot.initial);
  EXPECT_EQ(stopped.status, SolveStatus::kSearchStopped) << stopped.reason;
  const SolveResult r = Solver(c.robot, c.solver, c.actuators).solve(t, c.robot.initial);
  ASSERT_EQ(r.status, SolveStatus::kNoSolutionInLimits) << r.reason;
  EXPECT_NE(std::strstr(r.reason, "no exact solution within the limits"), nullptr) << r.reason;
  EXPECT_LT(r.iterations, c.solver.max_total_iterations);
  EXPECT_EQ(r.configuration[0].length, c.robot.initial[0].length);  // previous, unchanged
}

}  // namespace
}  // namespace pcc::test
