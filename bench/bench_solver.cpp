// Google Benchmark: the warm-started minimal-change solve against a generic
// baseline, a warm-started damped-least-squares IK on the nine configuration
// parameters (Jones and Walker style), on the same tracking targets.
// Reports per-solve p50 / p99 / max [ns], the share of exact answers, and the
// mean J against the previous configuration.
#include <benchmark/benchmark.h>
#include <pcc/config.hpp>
#include <pcc/jacobian.hpp>
#include <pcc/kinematics.hpp>
#include <pcc/solver.hpp>

#include <algorithm>
#include <chrono>
#include <vector>

namespace {

using namespace pcc;

RobotModel default_model() { return load_config_file(PCC_SOURCE_DIR "/config/default.yaml").robot; }

// A 1 kHz tracking stream: 4 s of a smooth configuration-space path (one full
// cycle), FK gives the targets.
struct Stream {
  Configuration start;
  std::vector<TargetPose> targets;
};

const Stream& stream() {
  static const Stream s = [] {
    Stream st;
    const int n = 4000;
    auto q = [](double t) {
      const double w = 2 * M_PI;
      return Configuration{{{0.8 + 0.4 * std::sin(w * t), wrap_to_pi(0.3 + w * t), 0.12 + 0.02 * std::sin(w * t)},
                            {0.6 + 0.3 * std::cos(w * t), wrap_to_pi(-1.0 + 0.5 * std::sin(w * t)), 0.13},
                            {0.5 + 0.3 * std::cos(w * t), wrap_to_pi(2.0 - w * t), 0.09 + 0.01 * std::cos(w * t)}}};
    };
    st.start = q(0.0);
    for (int k = 1; k <= n; ++k) {
      const auto f = forward_kinematics(q(double(k) / n));
      TargetPose t;
      t.p_BT = f[3].p;
      t.q_BT = Eigen::Quaterniond(f[3].R);
      st.targets.push_back(t);
    }
    return st;
  }();
  return s;
}

// Damped least squares (Jones & Walker style): q <- q + J^T (J J^T + lambda^2 I)^-1 e,
// on the nine parameters, warm-started, until 1e-9 m / 1e-9 rad or 200 iterations.
// It works in bending coordinates with the same analytic Jacobian, which is the
// favourable choice for it ((theta, phi) are singular at the straight pose).
// One answer of either solver.
struct DlsResult {
  Configuration q;
  bool exact;
  int iterations;
};

DlsResult dls_solve(const TargetPose& t, const Configuration& prev, const RobotModel& m) {
  const double lambda = 1e-2;
  BendingVector9 x = to_bending_vector(prev);
  const Mat3 R_goal = t.q_BT.toRotationMatrix();
  Jacobian69 J;
  int it = 0;
  bool exact = false;
  for (; it < 200; ++it) {
    const Frame f = forward_kinematics_bending(x, &J);
    Eigen::Matrix<double, 6, 1> e;
    e << t.p_BT - f.p, rotation_vector(R_goal * f.R.transpose());
    if (e.head<3>().norm() <= 1e-9 && e.tail<3>().norm() <= 1e-9) {
      exact = true;
      break;
    }
    Eigen::Matrix<double, 6, 6> A = J * J.transpose();
    A.diagonal().array() += lambda * lambda;
    x += J.transpose() * A.ldlt().solve(e);
    for (int i = 0; i < 3; ++i) {  // clamp into the limits
      const SegmentLimits& l = m.segments[i];
      x(3 * i + 2) = std::clamp(x(3 * i + 2), l.length_min, l.length_max);
      const double th = x.segment<2>(3 * i).norm();
      if (th > l.theta_max) x.segment<2>(3 * i) *= l.theta_max / th;
    }
  }
  DlsResult r;
  r.q = from_bending_vector(x);
  r.exact = exact;
  r.iterations = it;
  return r;
}

void report(benchmark::State& state, std::vector<double>& ns, int exact, double cost_sum, long iterations) {
  std::sort(ns.begin(), ns.end());
  const auto pct = [&](double p) { return ns[std::min(ns.size() - 1, std::size_t(p * ns.size()))]; };
  state.counters["p50_ns"] = pct(0.50);
  state.counters["p99_ns"] = pct(0.99);
  state.counters["max_ns"] = ns.back();
  state.counters["exact_share"] = double(exact) / ns.size();
  state.counters["mean_J"] = cost_sum / ns.size();
  state.counters["mean_iter"] = double(iterations) / ns.size();
}

// Runs the tracking stream through solve(target, previous) -> {configuration,
// exact, iterations}, timing each call.
template <typename SolveFn>
void run_stream(benchmark::State& state, SolveFn solve) {
  const Solver solver(default_model());  // for J only
  const Stream& s = stream();
  std::vector<double> ns;
  ns.reserve(s.targets.size() * 8);
  int exact = 0;
  double cost_sum = 0.0;
  long iterations = 0;
  for (auto _ : state) {
    Configuration prev = s.start;
    for (const TargetPose& t : s.targets) {
      const auto t0 = std::chrono::steady_clock::now();
      const DlsResult r = solve(t, prev);
      const auto t1 = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(r);
      ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
      exact += r.exact;
      cost_sum += solver.cost(r.q, prev);
      iterations += r.iterations;
      prev = r.q;
    }
  }
  state.SetItemsProcessed(state.iterations() * s.targets.size());
  report(state, ns, exact, cost_sum, iterations);
}

void BM_MinimalChangeSolve(benchmark::State& state) {
  const Solver solver(default_model());
  run_stream(state, [&](const TargetPose& t, const Configuration& prev) {
    const SolveResult r = solver.solve(t, prev);
    return DlsResult{r.configuration, r.status == SolveStatus::kOk, r.iterations};
  });
}
BENCHMARK(BM_MinimalChangeSolve)->Unit(benchmark::kMillisecond);

void BM_DampedLeastSquaresBaseline(benchmark::State& state) {
  const RobotModel m = default_model();
  run_stream(state, [&](const TargetPose& t, const Configuration& prev) { return dls_solve(t, prev, m); });
}
BENCHMARK(BM_DampedLeastSquaresBaseline)->Unit(benchmark::kMillisecond);

}  // namespace

namespace {

// Worst case: a target inside the reach that no configuration within the
// limits reaches, so every seed (warm start, bent restarts, continuation walk,
// closed-form grid) runs to its iteration cap. Bounds the solve time.
void BM_WorstCaseUnreachable(benchmark::State& state) {
  pcc::RobotModel m = default_model();
  for (auto& s : m.segments) s.theta_max = 0.2;
  const pcc::Solver solver(m);
  pcc::TargetPose t;
  t.p_BT = pcc::Vec3(0.15, 0, 0.1);
  t.q_BT = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, pcc::Vec3::UnitY()));
  const pcc::Configuration prev = pcc::straight_configuration(m);
  int iterations = 0;
  for (auto _ : state) {
    const pcc::SolveResult r = solver.solve(t, prev);
    benchmark::DoNotOptimize(r);
    iterations = r.iterations;
  }
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_WorstCaseUnreachable)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
