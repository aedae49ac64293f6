// The solve path allocates nothing: counted over many solves of every kind
// (tracking, restarts, unreachable, invalid).
#include "alloc_counter.hpp"
#include "solver_support.hpp"

namespace pcc::test {
namespace {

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
  TargetPose bent;
  bent.p_BT = Vec3(0.15, 0, 0.1);
  bent.q_BT = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY()));

  int ok = 0, not_ok = 0;
  const long before = allocations();
  for (const auto& [t, prev] : jobs) {
    const SolveResult r = solver.solve(t, prev);
    (r.status == SolveStatus::kOk ? ok : not_ok)++;
  }
  const SolveResult r = stiff_solver.solve(bent, straight_configuration(stiff));  // unreachable after all seeds
  const long after = allocations();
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

}  // namespace
}  // namespace pcc::test
