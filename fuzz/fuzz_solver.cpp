// The solver on arbitrary doubles (target, quaternion, previous configuration,
// robot variant). Properties: an OK answer reproduces the target by FK to
// 1e-9 m / 1e-9 rad within the limits with a finite J; any other answer
// returns `previous` unchanged; the work is bounded (iterations and time).
#include <fuzzer/FuzzedDataProvider.h>
#include <pcc/kinematics.hpp>
#include <pcc/solver.hpp>

#include <cmath>
#include <cstring>

#include "fuzz_support.hpp"

using namespace pcc;

namespace {

RobotModel robot_variant(std::uint8_t which) {
  RobotModel m = fuzz::bundled_config().robot;
  for (int i = 0; i < kNumSegments; ++i) {
    SegmentLimits& l = m.segments[i];
    const bool fixed = which == 1 || (which == 2 && i == 1);  // all inextensible, or the middle one
    if (fixed) l.length_min = l.length_max = l.length_nominal;
  }
  return m;
}

double any_double(FuzzedDataProvider& in, bool raw, double lo, double hi) {
  return raw ? in.ConsumeFloatingPoint<double>() : in.ConsumeFloatingPointInRange<double>(lo, hi);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  const std::uint8_t which = in.ConsumeIntegralInRange<std::uint8_t>(0, 2);
  const bool raw = in.ConsumeBool();  // raw doubles (NaN, inf, 1e308) or values in a sensible range
  const RobotModel model = robot_variant(which);
  SolverOptions options = fuzz::bundled_config().solver;
  options.time_budget_ns = 5000000;  // 5 ms: the bound is what is checked, and short runs fuzz more
  const Solver solver(model, options);

  Configuration previous;
  for (auto& s : previous) {
    s.theta = any_double(in, raw, 0.0, 3.2);
    s.phi = any_double(in, raw, -4.0, 4.0);
    s.length = any_double(in, raw, 0.01, 0.3);
  }
  TargetPose target;
  if (in.ConsumeBool()) {  // FK of a configuration: a target that may well be reachable
    Configuration q;
    for (auto& s : q) {
      s.theta = in.ConsumeFloatingPointInRange<double>(0.0, 3.0);
      s.phi = in.ConsumeFloatingPointInRange<double>(-3.2, 3.2);
      s.length = in.ConsumeFloatingPointInRange<double>(0.05, 0.17);
    }
    const Frame tip = forward_kinematics(q).back();
    target.p_BT = tip.p;
    target.q_BT = Eigen::Quaterniond(tip.R);
  } else {
    target.p_BT = Vec3(any_double(in, raw, -0.4, 0.4), any_double(in, raw, -0.4, 0.4), any_double(in, raw, -0.4, 0.4));
    target.q_BT = Eigen::Quaterniond(any_double(in, raw, -1, 1), any_double(in, raw, -1, 1), any_double(in, raw, -1, 1),
                                     any_double(in, raw, -1, 1));
  }

  const SolveResult r = solver.solve(target, previous);
  PCC_FUZZ_CHECK(r.iterations <= options.max_total_iterations, "%d iterations", r.iterations);
  PCC_FUZZ_CHECK(r.solve_ns <= options.time_budget_ns + 500000000LL, "%lld ns", static_cast<long long>(r.solve_ns));
  if (r.status == SolveStatus::kOk) {
    const Frame tip = forward_kinematics(r.configuration).back();
    const Mat3 R_goal = target.q_BT.normalized().toRotationMatrix();
    const double ep = (tip.p - target.p_BT).norm();
    const double eo = Eigen::AngleAxisd(tip.R.transpose() * R_goal).angle();
    PCC_FUZZ_CHECK(ep <= 1e-9 && eo <= 1e-9, "FK misses the target by %.3g m, %.3g rad", ep, eo);
    PCC_FUZZ_CHECK(within_limits(model, r.configuration), "answer outside the limits");
    PCC_FUZZ_CHECK(std::isfinite(r.cost) && r.cost >= 0.0, "J = %g", r.cost);
    for (const auto& s : r.configuration)
      PCC_FUZZ_CHECK(s.phi > -M_PI - 1e-15 && s.phi <= M_PI + 1e-15, "phi %.17g", s.phi);
  } else {
    PCC_FUZZ_CHECK(std::memcmp(&r.configuration, &previous, sizeof previous) == 0,
                   "status %s changed the previous configuration", to_string(r.status));
    PCC_FUZZ_CHECK(r.reason[0] != '\0', "status %s without a reason", to_string(r.status));
  }
  return 0;
}
