// The solve path allocates nothing: counted over many solves of every kind
// (tracking, far jumps through the global stage, unreachable, invalid, the
// inextensible enumeration, actuator limits, planar targets, a budget).
#include "alloc_counter.hpp"
#include "solver_support.hpp"

#include <pcc/batch.hpp>

namespace pcc::test {
namespace {

const Solver& solver_of(const RobotModel& m) {
  static const Solver s(m);  // constructed (and allocated) before the counted window
  return s;
}

TEST(SolverAllocation, NoHeapAllocationDuringSolves) {
  auto g = rng(70);
  const RobotModel m = default_model();
  const Solver solver(m);
  // Prepare all inputs first: the vectors here allocate, the solves must not.
  std::vector<std::pair<TargetPose, Configuration>> jobs;
  const Configuration home = straight_configuration(m);
  for (int i = 0; i < std::max(50, cases() / 4); ++i) {
    const Configuration prev = random_configuration(g, m);
    jobs.emplace_back(target_of(nearby(g, m, prev, 0.02, 0.002)), prev);  // tracking
    jobs.emplace_back(target_of(random_configuration(g, m, 0.6)), home);  // cold start, restarts
  }
  TargetPose far;
  far.p_BT = Vec3(0, 0, 1.0);
  jobs.emplace_back(far, home);  // unreachable (reach)
  TargetPose bad;
  bad.p_BT = Vec3(NAN, 0, 0);
  jobs.emplace_back(bad, home);  // invalid
  TargetPose bad_q;
  bad_q.q_BT.coeffs() << 0.0, 0.0, 0.0, 2.0;
  jobs.emplace_back(bad_q, home);  // invalid quaternion
  RobotModel stiff = m;
  for (auto& s : stiff.segments) s.theta_max = 0.2;
  const Solver stiff_solver(stiff);
  SolverOptions uncapped;  // every last resort runs to its end (the shipped cap stops the walks)
  uncapped.max_total_iterations = 1 << 20;
  const Solver stiff_uncapped(stiff, uncapped);
  TargetPose bent;
  bent.p_BT = Vec3(0.15, 0, 0.1);
  bent.q_BT = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));

  int ok = 0, not_ok = 0;
  const long before = allocations();
  for (const auto& [t, prev] : jobs) {
    const SolveResult r = solver.solve(t, prev);
    (r.status == SolveStatus::kOk ? ok : not_ok)++;
    const SolveResult rp = solver.solve(t, prev, &prev, &prev);  // the predicted start (here: no motion before)
    (rp.status == SolveStatus::kOk ? ok : not_ok)++;
  }
  const SolveResult r = stiff_solver.solve(bent, straight_configuration(stiff));  // unreachable after all seeds
  const SolveResult r_uncapped = stiff_uncapped.solve(bent, straight_configuration(stiff));
  const long after = allocations();
  EXPECT_EQ(r_uncapped.status, SolveStatus::kNoSolutionInLimits);
  EXPECT_EQ(after - before, 0) << "heap allocations during " << jobs.size() + 1 << " solves";
  EXPECT_EQ(r.status, SolveStatus::kNoSolutionInLimits);
  EXPECT_GT(ok, 0);
  EXPECT_GE(not_ok, 3);
  // The counter itself works.
  const long c0 = allocations();
  auto* p = new std::vector<int>(10);
  delete p;
  EXPECT_GE(allocations() - c0, 2);
}

// The phases the default robot does not reach: all-inextensible robots (root
// enumeration, and solve_all), actuator limits as rows of the active set,
// planar targets (the degenerate-plane chart of the family search), and
// anytime searches cut by their budget (extensible, and inextensible), and a
// search whose iteration budget is spent before any polish (it answers with
// an unpolished family member).
TEST(SolverAllocation, NoHeapAllocationInTheOtherPhases) {
  auto g = rng(71);
  const RobotModel m = default_model();
  RobotModel stiff_lengths = m;
  for (auto& s : stiff_lengths.segments) s.length_min = s.length_max = s.length_nominal;
  const Solver inextensible(stiff_lengths);
  const Config tendon = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
  ActuatorModel tight = tendon.actuators;
  for (int j = 0; j < tight.count; ++j) tight.actuators[j].displacement_min = -0.004, tight.actuators[j].displacement_max = 0.004;
  const Solver with_actuators(tendon.robot, tendon.solver, tight);
  SolverOptions budgeted;
  budgeted.time_budget_ns = 20000;  // 20 us: cut inside the global stage
  const Solver anytime(m, budgeted);
  SolverOptions inextensible_budget;
  // 40 us: cut inside the enumeration (a root may be taken unpolished); the
  // fastest inextensible far jumps take about 50 us (200 us cut few since).
  inextensible_budget.time_budget_ns = 40000;
  const Solver inextensible_anytime(stiff_lengths, inextensible_budget);
  SolverOptions two_iterations;
  two_iterations.max_iterations = two_iterations.max_total_iterations = 2;
  const Solver unpolished(m, two_iterations);
  struct Job {
    const Solver* solver;
    TargetPose target;
    Configuration previous;
  };
  std::vector<Job> jobs;
  for (int i = 0; i < 10; ++i) {
    jobs.push_back({&inextensible, target_of(random_configuration(g, stiff_lengths, 0.8)),
                    random_configuration(g, stiff_lengths, 0.8)});
    jobs.push_back({&with_actuators, target_of(nearby(g, tendon.robot, tendon.robot.initial, 0.4, 0.005)),
                    tendon.robot.initial});
    Configuration planar = random_configuration(g, m, 0.6);
    for (int k = 0; k < 3; ++k) planar[k].phi = k == 1 ? M_PI : 0.0;  // every bend in the x-z plane
    jobs.push_back({&solver_of(m), target_of(planar), random_configuration(g, m, 0.6)});
    jobs.push_back({&anytime, target_of(random_configuration(g, m, 0.9)), random_configuration(g, m, 0.9)});
    jobs.push_back({&inextensible_anytime, target_of(random_configuration(g, stiff_lengths, 0.9)),
                    random_configuration(g, stiff_lengths, 0.9)});
    jobs.push_back({&unpolished, target_of(random_configuration(g, m, 0.9)), random_configuration(g, m, 0.9)});
  }
  // A corner sliver (SolverGlobal.CornerSliversWithinTheLimitsAreFound's
  // first case): the family search finds nothing within the limits and the
  // walk-in clamped onto them (Run::kFromLimits) answers.
  Configuration sliver = straight_configuration(m);
  sliver[0] = {3.14159, 0.5080855216114446, 0.09609398064984473};
  sliver[1] = {3.0832983245066305, 2.283555128226455, 0.11047385260657518};
  sliver[2] = {3.14159, -2.43562127123974, 0.07490829510843526};
  jobs.push_back({&solver_of(m), target_of(sliver), straight_configuration(m)});
  // The last fallbacks: an unreachable target of the default robot (theta_max
  // near pi, so the loop seeds run too), and on bench/robots/half_turns.yaml
  // two half-turns on theta_max closing a loop, answered within the shipped
  // cap by the fallbacks that run before the dense pass
  // (SolverGlobal.InextensibleLoopOnTwoThetaMaxIsFoundByItsPositionMiss).
  TargetPose unreachable;
  unreachable.p_BT = Vec3(0.40, 0.0, 0.05);
  unreachable.q_BT = Eigen::Quaterniond(0.0, 0.0, 1.0, 0.0);
  const Config half_turns = load_config_file(std::string(PCC_SOURCE_DIR) + "/bench/robots/half_turns.yaml");
  const Solver loops(half_turns.robot, half_turns.solver, half_turns.actuators);
  const TargetPose loop_target = target_of(kHalfTurnsLoopOnThetaMax.generator);
  int ok = 0, seen_global = 0;
  const long before = allocations();
  for (const Job& j : jobs) {
    const SolveResult r = j.solver->solve(j.target, j.previous);
    ok += r.status == SolveStatus::kOk;
    seen_global += r.certificate.global_stage;
  }
  const AllSolutions all = inextensible.solve_all(jobs[0].target, jobs[0].previous);
  const SolveResult refused = solver_of(m).solve(unreachable, straight_configuration(m));
  const SolveResult looped = loops.solve(loop_target, kHalfTurnsLoopOnThetaMax.previous);
  const long after = allocations();
  EXPECT_EQ(after - before, 0) << "heap allocations during " << jobs.size() + 2 << " solves and one solve_all";
  EXPECT_EQ(refused.status, SolveStatus::kNoSolutionInLimits) << refused.reason;
  EXPECT_EQ(looped.status, SolveStatus::kOk) << looped.reason;
  EXPECT_GT(ok, 0);
  EXPECT_GT(seen_global, static_cast<int>(jobs.size()) / 2) << "the global stage was meant to run";
  EXPECT_GT(all.count, 0);
}

// solve_batch and workspace_map (the Python bindings' batch calls): on one
// thread nothing is allocated at all; on two, the calling thread (which
// solves its share of the poses) allocates only to start the other thread,
// the same for 40 poses as for 160. (The counter is per thread; the worker
// runs the same solve as the calling thread.)
TEST(SolverAllocation, BatchesAllocateNothingPerPose) {
  auto g = rng(71);
  const RobotModel m = default_model();
  const Solver solver(m);
  const int n = 160;
  std::vector<double> p(3 * n), q(4 * n), prev(9 * n), cfg(9 * n), cost(n), least(n);
  std::vector<std::uint8_t> status(n);
  std::vector<std::int64_t> ns(n);
  std::vector<std::int32_t> reached(n);
  for (int i = 0; i < n; ++i) {
    const Configuration c = random_configuration(g, m, 0.6);
    const TargetPose t = target_of(i % 2 ? c : random_configuration(g, m, 0.6));
    for (int k = 0; k < 3; ++k) p[3 * i + k] = t.p_BT[k];
    q[4 * i] = t.q_BT.w(), q[4 * i + 1] = t.q_BT.x(), q[4 * i + 2] = t.q_BT.y(), q[4 * i + 3] = t.q_BT.z();
    for (int s = 0; s < 3; ++s) prev[9 * i + 3 * s] = c[s].theta, prev[9 * i + 3 * s + 1] = c[s].phi,
                                prev[9 * i + 3 * s + 2] = c[s].length;
  }
  const BatchOutput out{status.data(), cfg.data(), cost.data(), ns.data()};
  auto counted = [&](int count, BatchStart start, int threads) {
    const long before = allocations();
    solve_batch(solver, BatchInput{count, p.data(), q.data(), prev.data(), start}, out, threads);
    return allocations() - before;
  };
  EXPECT_EQ(counted(n, BatchStart::kEach, 1), 0);
  EXPECT_EQ(counted(n, BatchStart::kChain, 1), 0);
  EXPECT_EQ(counted(n, BatchStart::kShared, 1), 0);
  EXPECT_EQ(counted(40, BatchStart::kEach, 2), counted(n, BatchStart::kEach, 2));
  const long before = allocations();
  workspace_map(solver, n / 4, p.data(), 4, q.data(), m.initial, 1, reached.data(), least.data());
  EXPECT_EQ(allocations() - before, 0);
  int ok = 0;
  for (int i = 0; i < n; ++i) ok += status[i] == static_cast<std::uint8_t>(SolveStatus::kOk);
  EXPECT_GT(ok, n / 2);
}

}  // namespace
}  // namespace pcc::test
