// The minimal-change solver: exactness, optimality, continuity, limits and
// bad input. Random cases are seeded; --cases=N scales them.
#include <pcc/jacobian.hpp>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <cstring>
#include <functional>

#include "solver_support.hpp"

namespace pcc::test {
namespace {

BendingVector9 to_x(const Configuration& q) { return to_bending_vector(q); }
Configuration from_x(const BendingVector9& x) { return from_bending_vector(x); }

TEST(Jacobian, FkMatchesLibraryAndJacobianMatchesFiniteDifferences) {
  auto g = rng(60);
  const RobotModel m = default_model();
  for (int i = 0; i < cases() / 4; ++i) {
    Configuration q = random_configuration(g, m, 0.9);
    if (i % 4 == 1) q[i % 3].theta = std::pow(10.0, -uniform(g, 3, 12));
    if (i % 4 == 2) q = straight_configuration(m);
    const BendingVector9 x = to_x(q);
    Jacobian69 J;
    const Frame f = forward_kinematics_bending(x, &J);
    const auto ref = forward_kinematics(q);
    ASSERT_EIGEN_NEAR(f.p, ref[3].p, 1e-15);
    ASSERT_EIGEN_NEAR(f.R, ref[3].R, 1e-14);
    const double h = 1e-6;
    for (int k = 0; k < 9; ++k) {
      BendingVector9 xp = x, xm = x;
      xp(k) += h;
      xm(k) -= h;
      const Frame fp = forward_kinematics_bending(xp), fm = forward_kinematics_bending(xm);
      const Vec3 dp = (fp.p - fm.p) / (2 * h);
      const Vec3 dw = rotation_vector(fp.R * fm.R.transpose()) / (2 * h);
      ASSERT_EIGEN_NEAR((J.block<3, 1>(0, k).eval()), dp, 1e-8) << "column " << k;
      ASSERT_EIGEN_NEAR((J.block<3, 1>(3, k).eval()), dw, 1e-8) << "column " << k;
    }
  }
}

TEST(Solver, HomePoseIsAFixedPoint) {
  const RobotModel m = default_model();
  const Solver solver(m);
  const Configuration home = straight_configuration(m);
  const SolveResult r = solver.solve(target_of(home), home);
  ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
  EXPECT_EQ(r.cost, 0.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(r.configuration[i].theta, 0.0);
    EXPECT_EQ(r.configuration[i].length, home[i].length);
  }
  EXPECT_GT(r.solve_ns, 0);
}

TEST(Solver, NearbyTargetsAreSolvedExactlyAndNoWorseThanTheirGenerator) {
  auto g = rng(61);
  const RobotModel m = default_model();
  const Solver solver(m);
  int worse = 0;
  for (int i = 0; i < cases(); ++i) {
    const Configuration prev = random_configuration(g, m);
    const double scale = std::pow(10.0, -uniform(g, 0, 4));  // steps from 0.05 rad down to 5e-6 rad
    const Configuration gen = nearby(g, m, prev, 0.05 * scale, 0.005 * scale);
    const TargetPose t = target_of(gen);
    const SolveResult r = solver.solve(t, prev);
    ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
    ASSERT_TRUE(reaches(r.configuration, t));
    ASSERT_TRUE(within_limits(m, r.configuration));
    ASSERT_LE(r.position_error, 1e-9);
    ASSERT_LE(r.orientation_error, 1e-9);
    ASSERT_NEAR(r.cost, solver.cost(r.configuration, prev), 1e-15);
    if (r.cost > solver.cost(gen, prev) * (1 + 1e-9) + 1e-18) ++worse;
  }
  EXPECT_EQ(worse, 0);
}

// The budget stops only the global stage: a step the warm start answers
// (no jump) is the unbudgeted answer however far past a 1 ns budget it
// ends, and says so (budget_cut false: the daemon does not send it off the
// tick). A far jump under that budget is cut and says so too.
TEST(Solver, OnlyTheGlobalStageIsCutByTheBudget) {
  auto g = rng(62);
  const RobotModel m = default_model();
  SolverOptions tiny;
  tiny.time_budget_ns = 1;
  const Solver budgeted(m, tiny), unbudgeted(m);
  int far_cut = 0, far = 0;
  for (int i = 0; i < cases(); ++i) {
    const Configuration prev = random_configuration(g, m);
    const TargetPose near = target_of(nearby(g, m, prev, 0.01, 0.001));
    const SolveResult r = budgeted.solve(near, prev), want = unbudgeted.solve(near, prev);
    ASSERT_EQ(want.status, SolveStatus::kOk) << want.reason;
    if (want.certificate.global_stage) continue;  // this step needed the search after all
    EXPECT_FALSE(r.budget_cut) << i;
    ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
    for (int k = 0; k < kNumSegments; ++k)
      EXPECT_TRUE(r.configuration[k].theta == want.configuration[k].theta &&
                  r.configuration[k].phi == want.configuration[k].phi &&
                  r.configuration[k].length == want.configuration[k].length) << i;
    const TargetPose jump = target_of(random_configuration(g, m));
    const SolveResult j = budgeted.solve(jump, prev);
    if (unbudgeted.solve(jump, prev).certificate.global_stage) ++far, far_cut += j.budget_cut;
  }
  EXPECT_GT(far, 0);
  EXPECT_EQ(far_cut, far);
}

// Independent optimality check: move along the solution manifold (the null
// space of a finite-difference Jacobian), project back onto FK = target with
// a finite-difference Gauss-Newton, and confirm that J does not go down.
TEST(Solver, AnswersAreLocalMinimaOfJOnTheSolutionManifold) {
  auto g = rng(62);
  const RobotModel m = default_model();
  const Solver solver(m);
  auto residual = [](const BendingVector9& x, const TargetPose& t) {
    const Configuration q = from_x(x);
    const auto f = forward_kinematics(q);
    Eigen::Matrix<double, 6, 1> r;
    r << f[3].p - t.p_BT, rotation_vector(f[3].R * t.q_BT.toRotationMatrix().transpose());
    return r;
  };
  auto fd_jacobian = [&](const BendingVector9& x, const TargetPose& t) {
    Eigen::Matrix<double, 6, 9> J;
    for (int k = 0; k < 9; ++k) {
      BendingVector9 xp = x, xm = x;
      xp(k) += 1e-7;
      xm(k) -= 1e-7;
      J.col(k) = (residual(xp, t) - residual(xm, t)) / 2e-7;
    }
    return J;
  };
  int checked = 0;
  for (int i = 0; i < std::max(10, cases() / 20); ++i) {
    const Configuration prev = random_configuration(g, m, 0.5);
    const Configuration gen = nearby(g, m, prev, 0.1, 0.01);
    const TargetPose t = target_of(gen);
    const SolveResult r = solver.solve(t, prev);
    ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
    bool on_bound = false;
    for (int s = 0; s < 3; ++s)
      on_bound = on_bound || r.configuration[s].length <= m.segments[s].length_min + 1e-9 ||
                 r.configuration[s].length >= m.segments[s].length_max - 1e-9;
    if (on_bound) continue;  // a constrained minimum need not be stationary along the manifold
    const BendingVector9 x_star = to_x(r.configuration);
    const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 9>> svd(fd_jacobian(x_star, t), Eigen::ComputeFullV);
    const Eigen::Matrix<double, 9, 3> N = svd.matrixV().rightCols<3>();
    for (int d = 0; d < 6; ++d) {
      const Eigen::Vector3d c = Eigen::Vector3d(uniform(g, -1, 1), uniform(g, -1, 1), uniform(g, -1, 1)).normalized();
      BendingVector9 x = x_star + 1e-3 * (N * c);
      for (int it = 0; it < 20; ++it) {  // project back: min-norm Gauss-Newton
        const auto J = fd_jacobian(x, t);
        x -= J.transpose() * (J * J.transpose()).ldlt().solve(residual(x, t));
      }
      if (residual(x, t).norm() > 1e-11) continue;
      const Configuration q = from_x(x);
      if (!within_limits(m, q)) continue;
      ASSERT_GE(solver.cost(q, prev), r.cost - 1e-12) << "a neighbour on the manifold has lower J";
      ++checked;
    }
  }
  EXPECT_GT(checked, 30);
}

struct PathCase {
  const char* name;
  std::function<Configuration(double)> q;  // t in [0, 1]
  int steps;
};

TEST(Solver, TracksSmoothTrajectoriesExactlyWithoutJumps) {
  const RobotModel m = default_model();
  const Solver solver(m);
  const double tw = 2 * M_PI;
  const std::vector<PathCase> paths = {
      {"general",
       [&](double t) {
         return Configuration{{{0.8 + 0.4 * std::sin(tw * t), wrap_to_pi(0.3 + tw * t), 0.12 + 0.02 * std::sin(tw * t)},
                               {0.6, wrap_to_pi(-1.0 + 0.5 * std::sin(tw * t)), 0.13},
                               {0.5 + 0.3 * std::cos(tw * t), wrap_to_pi(2.0 - tw * t), 0.09}}};
       },
       1000},
      {"planar",
       [&](double t) {
         const double a = 0.9 * std::sin(tw * t), b = 0.6 * std::cos(tw * t), c = 0.4 * std::sin(2 * tw * t);
         auto seg = [](double th, double L) { return SegmentParams{std::abs(th), th >= 0 ? 0.5 : wrap_to_pi(0.5 + M_PI), L}; };
         return Configuration{{seg(a, 0.12), seg(b, 0.12), seg(c, 0.09)}};
       },
       1000},
      {"through straight",
       [&](double t) {
         const double s = 2 * t - 1;  // all bends pass through zero together at t = 0.5
         auto seg = [](double th, double phi, double L) {
           return SegmentParams{std::abs(th), th >= 0 ? phi : wrap_to_pi(phi + M_PI), L};
         };
         return Configuration{{seg(0.5 * s, 0.2, 0.12), seg(0.7 * s, 1.9, 0.12), seg(-0.4 * s, -2.5, 0.09)}};
       },
       1001},
      {"fast",
       [&](double t) {
         return Configuration{{{1.2 + 0.8 * std::sin(3 * tw * t), wrap_to_pi(tw * 2 * t), 0.12 + 0.03 * std::sin(tw * t)},
                               {0.9 + 0.5 * std::sin(2 * tw * t), wrap_to_pi(-tw * t), 0.12},
                               {0.7, wrap_to_pi(1.0 + 3 * tw * t), 0.09 + 0.02 * std::cos(2 * tw * t)}}};
       },
       300},
  };
  for (const PathCase& p : paths) {
    Configuration prev = p.q(0.0);
    double max_ratio = 0.0;
    int checked_by_substeps = 0;
    for (int k = 1; k <= p.steps; ++k) {
      const double t = double(k) / p.steps;
      const Configuration gen = p.q(t);
      const TargetPose target = target_of(gen);
      const SolveResult r = solver.solve(target, prev);
      ASSERT_EQ(r.status, SolveStatus::kOk) << p.name << " step " << k << ": " << r.reason;
      ASSERT_TRUE(reaches(r.configuration, target)) << p.name << " step " << k;
      // No jumps. The minimal-change answer may drift along the solution
      // family and at times move faster than the generator; where it moves
      // more than 3 times as far, the same target reached in 20 sub-steps
      // (through the generator's intermediate targets) must give the same
      // answer: the step followed the continuous path, not a branch jump.
      const double gen_step = step_size(m, gen, p.q(double(k - 1) / p.steps));
      const double step = step_size(m, r.configuration, prev);
      if (step > 3.0 * gen_step) {
        Configuration sub = prev;
        for (int j = 1; j <= 20; ++j) {
          const SolveResult rs = solver.solve(target_of(p.q((k - 1 + j / 20.0) / p.steps)), sub);
          ASSERT_EQ(rs.status, SolveStatus::kOk) << rs.reason;
          sub = rs.configuration;
        }
        // Minimal steps do not compose exactly, so the two answers differ a
        // little; a branch jump would differ by the whole step.
        ASSERT_LE(step_size(m, sub, r.configuration), 0.25 * step) << p.name << " step " << k;
        ASSERT_LE(r.cost, solver.cost(sub, prev) * (1 + 1e-9)) << p.name << " step " << k;
        ++checked_by_substeps;
      }
      max_ratio = std::max(max_ratio, step / (gen_step + 1e-300));
      prev = r.configuration;
    }
    std::cout << "[pcc] " << p.name << ": largest step / generator step = " << max_ratio << " ("
              << checked_by_substeps << " steps confirmed by sub-steps)\n";
  }
}

// The predictor (solve with the configurations before previous) changes where
// the warm iteration starts, not what it converges to: on the same smooth
// streams the answers of the first- and second-order predictors agree with
// the plain solve to well below the exactness bar and take fewer iterations
// in total. A hint that is non-finite, or that extrapolates a jump, is
// ignored.
TEST(Solver, PredictedStartGivesTheSameAnswersInFewerIterations) {
  const RobotModel m = default_model();
  const Solver solver(m);
  auto g = rng(91);
  const double tw = 2 * M_PI;
  long plain_iterations = 0, first_order_iterations = 0, predicted_iterations = 0;
  double worst_difference = 0.0;
  for (int path = 0; path < 8; ++path) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const Configuration centre = random_configuration(g, m, 0.8);
    double amp[9], freq[9];
    for (int j = 0; j < 9; ++j) amp[j] = 0.3 * u(g), freq[j] = 1.0 + std::floor(2.0 * (u(g) + 1.0));
    auto q = [&](double t) {
      Configuration c = centre;
      for (int i = 0; i < kNumSegments; ++i) {
        // A path in bending coordinates, so it may pass through straight.
        Vec2 b = c[i].theta * Vec2(std::cos(c[i].phi), std::sin(c[i].phi));
        b += Vec2(amp[3 * i] * std::sin(tw * freq[3 * i] * t), amp[3 * i + 1] * std::cos(tw * freq[3 * i + 1] * t));
        const double L = std::clamp(c[i].length * (1.0 + 0.2 * amp[3 * i + 2] * std::sin(tw * freq[3 * i + 2] * t)),
                                    m.segments[i].length_min, m.segments[i].length_max);
        c[i] = from_bending(BendingCoords{b, L});
        c[i].theta = std::min(c[i].theta, m.segments[i].theta_max);
      }
      return c;
    };
    Configuration prev = q(0.0), before_prev = q(0.0), before_that = q(0.0), prev_answer;
    for (int k = 1; k <= 2000; ++k) {  // 2 s of a 1 kHz stream
      const TargetPose target = target_of(q(k / 2000.0));
      const SolveResult plain = solver.solve(target, prev);
      ASSERT_EQ(plain.status, SolveStatus::kOk) << "path " << path << " step " << k << ": " << plain.reason;
      plain_iterations += plain.iterations;
      for (const bool second_order : {false, true}) {
        const SolveResult r = solver.solve(target, prev, &before_prev, second_order ? &before_that : nullptr);
        const std::string where = "path " + std::to_string(path) + " step " + std::to_string(k) +
                                  (second_order ? " (second order)" : " (first order)");
        ASSERT_EQ(r.status, SolveStatus::kOk) << where << ": " << r.reason;
        ASSERT_TRUE(reaches(r.configuration, target)) << where;
        const double d = (to_bending_vector(plain.configuration) - to_bending_vector(r.configuration)).cwiseAbs().maxCoeff();
        worst_difference = std::max(worst_difference, d);
        ASSERT_LE(d, 1e-7) << where;
        EXPECT_TRUE(r.certificate.kkt || !plain.certificate.kkt)
            << where << ": stationarity " << r.certificate.stationarity << " vs " << plain.certificate.stationarity;
        (second_order ? predicted_iterations : first_order_iterations) += r.iterations;
        if (second_order) prev_answer = r.configuration;
      }
      before_that = before_prev;
      before_prev = prev;
      prev = prev_answer;
    }
  }
  std::cout << "[pcc] predictor: " << plain_iterations << " iterations without it, " << first_order_iterations
            << " first order, " << predicted_iterations << " second order; largest difference of answers "
            << worst_difference << "\n";
  EXPECT_LE(worst_difference, 1e-7);
  EXPECT_LT(first_order_iterations, plain_iterations);
  EXPECT_LT(predicted_iterations, plain_iterations * 0.8);

  // Hints that are no prediction: the answer is the plain one.
  const Configuration prev = random_configuration(g, m, 0.8);
  const TargetPose target = target_of(nearby(g, m, prev, 0.02, 0.002));
  const SolveResult plain = solver.solve(target, prev);
  Configuration nan_hint = prev;
  nan_hint[1].phi = NAN;
  const Configuration far_hint = random_configuration(g, m, 0.8);
  for (const Configuration* hint : std::initializer_list<const Configuration*>{&nan_hint, &far_hint, nullptr}) {
    const SolveResult r = solver.solve(target, prev, hint, hint);
    ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
    EXPECT_EQ(r.iterations, plain.iterations);
    EXPECT_LE((to_bending_vector(r.configuration) - to_bending_vector(plain.configuration)).cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST(Solver, InextensibleSegments) {
  auto g = rng(63);
  int all_fixed = 0, all_fixed_no_worse = 0;
  for (int mask = 1; mask < 8; ++mask) {
    RobotModel m = default_model();
    for (int i = 0; i < 3; ++i)
      if (mask & (1 << i)) m.segments[i].length_min = m.segments[i].length_max = m.segments[i].length_nominal;
    const Solver solver(m);
    for (int c = 0; c < cases() / 20; ++c) {
      Configuration prev = random_configuration(g, m);
      for (int i = 0; i < 3; ++i)
        if (mask & (1 << i)) prev[i].length = m.segments[i].length_nominal;
      const Configuration gen = nearby(g, m, prev, 0.03, 0.003);
      const TargetPose t = target_of(gen);
      const SolveResult r = solver.solve(t, prev);
      ASSERT_EQ(r.status, SolveStatus::kOk) << "mask " << mask << ": " << r.reason;
      ASSERT_TRUE(reaches(r.configuration, t));
      for (int i = 0; i < 3; ++i) {
        if (mask & (1 << i)) {
          ASSERT_EQ(r.configuration[i].length, m.segments[i].length_nominal);
        }
      }
      const bool no_worse = r.cost <= solver.cost(gen, prev) * (1 + 1e-9) + 1e-18;
      if (mask != 7) {
        ASSERT_TRUE(no_worse) << "mask " << mask << " case " << c << ": J " << r.cost << " > generator's "
                              << solver.cost(gen, prev);
      } else {
        // All three lengths fixed: six equations in six bending coordinates,
        // so the solutions are isolated points and there is no J to descend.
        // Newton from q' reaches one of them, usually the generator's.
        all_fixed_no_worse += no_worse;
        ++all_fixed;
      }
    }
  }
  std::cout << "[pcc] all lengths fixed: the answer was the generator's (or closer) in " << all_fixed_no_worse
            << " / " << all_fixed << "\n";
  EXPECT_GE(all_fixed_no_worse, all_fixed * 9 / 10);
}

TEST(Solver, BendingLimitsAreSlidAlongNotStuckOn) {
  // Targets whose generator has a segment at theta_max: the answer must stay
  // within the limit and still be no worse (in J) than the generator, which
  // needs the bending vector to slide along the limit circle.
  auto g = rng(65);
  RobotModel m = default_model();
  for (auto& s : m.segments) s.theta_max = 0.8;
  const Solver solver(m);
  int worse = 0, solved = 0;
  for (int i = 0; i < std::max(50, cases() / 10); ++i) {
    Configuration gen = random_configuration(g, m, 0.9);
    const int k = i % 3;
    gen[k].theta = m.segments[k].theta_max;  // on the limit
    Configuration prev = gen;                 // previous: on the limit too, azimuth turned
    prev[k].phi = wrap_to_pi(gen[k].phi + uniform(g, -0.05, 0.05));
    for (int j = 0; j < 3; ++j)
      if (j != k) prev[j] = nearby(g, m, {gen[j], gen[j], gen[j]}, 0.02, 0.002)[0];
    const TargetPose t = target_of(gen);
    const SolveResult r = solver.solve(t, prev);
    ASSERT_EQ(r.status, SolveStatus::kOk) << i << ": " << r.reason;
    ASSERT_TRUE(reaches(r.configuration, t));
    ASSERT_TRUE(within_limits(m, r.configuration));
    ++solved;
    if (r.cost > solver.cost(gen, prev) * (1 + 1e-9) + 1e-18) ++worse;
  }
  EXPECT_EQ(worse, 0) << "of " << solved;
}

TEST(Solver, ColdStartsFromTheStraightPoseMostlyFindExactSolutions) {
  // Big jumps: from the home pose straight to FK of random configurations with
  // bends up to 0.6 theta_max. This is beyond what tracking asks, and the
  // solver is local: the warm start, a bent restart, a continuation walk and a
  // small grid of closed-form seeds find an exact answer in most cases. The
  // rest must be reported as unreachable with the previous configuration kept,
  // never as a wrong answer. The measured share is printed (README).
  auto g = rng(64);
  const RobotModel m = default_model();
  const Solver solver(m);
  const Configuration home = straight_configuration(m);
  int solved = 0, restarts = 0;
  const int n = std::max(50, cases() / 5);
  for (int i = 0; i < n; ++i) {
    const Configuration gen = random_configuration(g, m, 0.6);
    const TargetPose t = target_of(gen);
    const SolveResult r = solver.solve(t, home);
    if (r.status == SolveStatus::kOk) {
      ASSERT_TRUE(reaches(r.configuration, t));
      ASSERT_TRUE(within_limits(m, r.configuration));
      ++solved;
      restarts += r.seeds_tried > 1;
    } else {
      ASSERT_EQ(r.status, SolveStatus::kNoSolutionInLimits);
      ASSERT_EQ(std::memcmp(&r.configuration, &home, sizeof home), 0);
    }
  }
  std::cout << "[pcc] cold starts solved: " << solved << " / " << n << " (" << restarts << " needed a restart)\n";
  EXPECT_GE(solved, n * 95 / 100);
}

TEST(Solver, UnreachableTargetsHoldThePreviousConfiguration) {
  const RobotModel m = default_model();
  const Solver solver(m);
  const Configuration prev = straight_configuration(m);
  TargetPose far;
  far.p_BT = Vec3(0, 0, 0.5);  // reach is 0.44 m
  SolveResult r = solver.solve(far, prev);
  EXPECT_EQ(r.status, SolveStatus::kOutOfReach);
  EXPECT_NE(std::string(r.reason).find("maximum reach"), std::string::npos) << r.reason;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(r.configuration[i].length, prev[i].length);
  // Within reach but needs more bending than theta_max allows.
  RobotModel stiff = default_model();
  for (auto& s : stiff.segments) s.theta_max = 0.2;
  const Solver stiff_solver(stiff);
  TargetPose bent;
  bent.p_BT = Vec3(0.15, 0, 0.1);
  bent.q_BT = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));
  r = stiff_solver.solve(bent, straight_configuration(stiff));
  EXPECT_EQ(r.status, SolveStatus::kNoSolutionInLimits);
  EXPECT_EQ(r.blocking.kind, LimitRef::Kind::kThetaMax) << r.reason;
  EXPECT_NE(std::string(r.reason).find("no exact solution within the limits"), std::string::npos) << r.reason;
  EXPECT_EQ(r.configuration[0].theta, 0.0);
}

TEST(Solver, InvalidInputIsRejectedWithAReason) {
  const RobotModel m = default_model();
  const Solver solver(m);
  const Configuration prev = straight_configuration(m);
  TargetPose t = target_of(prev);
  auto expect_invalid = [&](const TargetPose& bad, const Configuration& p, const char* what) {
    const SolveResult r = solver.solve(bad, p);
    EXPECT_EQ(r.status, SolveStatus::kInvalid) << what;
    EXPECT_STRNE(r.reason, "") << what;
    for (int i = 0; i < 3; ++i) {  // unchanged, bit for bit (NaN included)
      EXPECT_EQ(std::memcmp(&r.configuration[i], &p[i], sizeof p[i]), 0) << what;
    }
  };
  TargetPose bad = t;
  bad.p_BT.x() = NAN;
  expect_invalid(bad, prev, "nan position");
  bad = t;
  bad.p_BT.y() = INFINITY;
  expect_invalid(bad, prev, "inf position");
  bad = t;
  bad.q_BT.coeffs() *= 1.01;
  expect_invalid(bad, prev, "quaternion norm 1.01");
  bad = t;
  bad.q_BT.coeffs().setZero();
  expect_invalid(bad, prev, "zero quaternion");
  bad = t;
  bad.q_BT.w() = NAN;
  expect_invalid(bad, prev, "nan quaternion");
  Configuration bad_prev = prev;
  bad_prev[1].length = NAN;
  expect_invalid(t, bad_prev, "nan previous");
  // A quaternion within 1e-3 of unit norm is normalised and solved.
  std::mt19937_64 g(1);
  TargetPose slightly = target_of(nearby(g, m, prev, 0.01, 0.001));
  slightly.q_BT.coeffs() *= 1.0005;
  const SolveResult r = solver.solve(slightly, prev);
  EXPECT_EQ(r.status, SolveStatus::kOk) << r.reason;
}


// solver.posture (issue #22): the main job's circle (every segment at 0.6 of
// theta_max / 2, its bending direction turning once a lap, nominal lengths)
// tracked lap after lap from straight. Pure least change wanders along the
// redundant directions onto a limit and rides it; with the posture term each
// lap ends where the first one ended, every answer stays exact, and the
// configuration keeps away from the limits.
struct LapRun {
  std::vector<Configuration> lap_ends;
  double worst_error = 0.0;        // largest FK miss of an answer [m or rad]
  double least_margin = INFINITY;  // closest approach to a length bound [m] or to theta_max [rad]
  int refused = 0;
};

LapRun track_laps(const Solver& solver, int laps, int ticks_per_lap) {
  const RobotModel& m = solver.model();
  auto circle = [&](double t) {
    Configuration q;
    for (int i = 0; i < kNumSegments; ++i) {
      const SegmentLimits& l = m.segments[i];
      q[i] = SegmentParams{0.3 * l.theta_max, wrap_to_pi(2 * M_PI * (t + i / 3.0)), l.length_nominal};
    }
    return q;
  };
  LapRun run;
  Configuration prev = straight_configuration(m);
  for (int lap = 0; lap < laps; ++lap) {
    for (int k = 1; k <= ticks_per_lap; ++k) {
      const TargetPose target = target_of(circle(double(k) / ticks_per_lap));
      const SolveResult r = solver.solve(target, prev);
      if (r.status != SolveStatus::kOk) {
        ++run.refused;
        continue;
      }
      const auto f = forward_kinematics(r.configuration);
      run.worst_error = std::max({run.worst_error, (f[3].p - target.p_BT).norm(),
                                  orientation_distance(f[3].R, target.q_BT.toRotationMatrix())});
      for (int i = 0; i < kNumSegments; ++i) {
        const SegmentLimits& l = m.segments[i];
        run.least_margin = std::min({run.least_margin, r.configuration[i].length - l.length_min,
                                     l.length_max - r.configuration[i].length, l.theta_max - r.configuration[i].theta});
      }
      prev = r.configuration;
    }
    run.lap_ends.push_back(prev);
  }
  return run;
}

double largest_difference(const Configuration& a, const Configuration& b) {
  return (to_bending_vector(a) - to_bending_vector(b)).cwiseAbs().maxCoeff();
}

TEST(Solver, PostureMakesAPeriodicPathRepeatAndOffLeavesLeastChange) {
  const RobotModel m = default_model();
  constexpr int kLaps = 10, kTicksPerLap = 1000;  // a 1 Hz circle at 1 kHz
  SolverOptions with;
  with.posture.weight = 0.02;  // config/default.yaml's
  const LapRun pulled = track_laps(Solver(m, with), kLaps, kTicksPerLap);
  const LapRun pure = track_laps(Solver(m), kLaps, kTicksPerLap);
  double pulled_spread = 0.0, pure_spread = 0.0;
  for (int lap = 1; lap < kLaps; ++lap) {
    pulled_spread = std::max(pulled_spread, largest_difference(pulled.lap_ends[lap], pulled.lap_ends[0]));
    pure_spread = std::max(pure_spread, largest_difference(pure.lap_ends[lap], pure.lap_ends[0]));
  }
  std::cout << "[pcc] posture 0.02: laps 2-10 end within " << pulled_spread << " of lap 1, least margin "
            << pulled.least_margin << "; without: within " << pure_spread << ", least margin " << pure.least_margin
            << "\n";
  EXPECT_EQ(pulled.refused, 0);
  EXPECT_LE(pulled.worst_error, 1e-9);
  EXPECT_LE(pulled_spread, 1e-6);
  // Away from the limits (the generator itself keeps 0.02 m and 2.2 rad).
  EXPECT_GE(pulled.least_margin, 0.01);
  // The pure objective drifts (what the posture is for): within the first
  // lap it wanders onto a limit and rides it from then on.
  EXPECT_EQ(pure.refused, 0);
  EXPECT_LE(pure.least_margin, 1e-9);

  // Off (weight 0, a configuration given or not) is today's solver bit for bit.
  SolverOptions off;
  auto g_posture = rng(91);
  off.posture.configuration = random_configuration(g_posture, m);
  const Solver plain(m), zero(m, off);
  auto g = rng(92);
  for (int i = 0; i < 50; ++i) {
    const Configuration prev = random_configuration(g, m);
    const TargetPose t = target_of(i % 2 ? random_configuration(g, m) : nearby(g, m, prev, 0.02, 0.002));
    const SolveResult a = plain.solve(t, prev), b = zero.solve(t, prev);
    ASSERT_EQ(a.status, b.status) << i;
    for (int k = 0; k < kNumSegments; ++k) {
      EXPECT_EQ(a.configuration[k].theta, b.configuration[k].theta) << i;
      EXPECT_EQ(a.configuration[k].phi, b.configuration[k].phi) << i;
      EXPECT_EQ(a.configuration[k].length, b.configuration[k].length) << i;
    }
  }
}

// With the posture on, an answer minimises J(q; previous) + w J(q; posture):
// from a random in-limit previous configuration, no exact in-limit
// configuration nearby (the solver's answer moved along the solution set by
// the independent local search of AnswersAreLocalMinima...) scores lower.
TEST(Solver, PostureAnswersMinimiseTheChangePlusThePull) {
  const RobotModel m = default_model();
  auto g = rng(93);
  SolverOptions o;
  o.posture.weight = 0.05;
  o.posture.configuration = random_configuration(g, m);
  const Solver solver(m, o);
  const Configuration posture = *o.posture.configuration;
  int checked = 0;
  for (int i = 0; i < std::max(20, cases() / 50); ++i) {
    const Configuration prev = random_configuration(g, m);
    const TargetPose t = target_of(nearby(g, m, prev, 0.05, 0.005));
    const SolveResult r = solver.solve(t, prev);
    ASSERT_EQ(r.status, SolveStatus::kOk) << r.reason;
    ASSERT_TRUE(reaches(r.configuration, t));
    EXPECT_NEAR(r.cost, solver.cost(r.configuration, prev), 1e-12 + 1e-9 * r.cost) << "cost is the change alone";
    const double objective = solver.cost(r.configuration, prev) + o.posture.weight * solver.cost(r.configuration, posture);
    // Neighbours on the solution set: the answer's targets re-solved from
    // perturbed starts by the plain solver land on nearby exact members.
    const Solver plain(m);
    for (int k = 0; k < 8; ++k) {
      const Configuration start = nearby(g, m, r.configuration, 0.02, 0.002);
      const SolveResult n = plain.solve(t, start);
      if (n.status != SolveStatus::kOk || step_size(m, n.configuration, r.configuration) > 0.05) continue;
      const double other = solver.cost(n.configuration, prev) + o.posture.weight * solver.cost(n.configuration, posture);
      EXPECT_GE(other, objective * (1 - 1e-9) - 1e-12) << "case " << i << " neighbour " << k;
      ++checked;
    }
  }
  EXPECT_GT(checked, 20);
}

}  // namespace
}  // namespace pcc::test
