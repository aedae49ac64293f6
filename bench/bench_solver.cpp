// Google Benchmark: the warm-started minimal-change solve against a generic
// baseline, a warm-started Levenberg-Marquardt IK on the nine configuration
// parameters, on the same tracking targets; then the jump classes (far,
// inextensible, under the daemon's budget, unreachable) whose maximum is the
// solver's worst case.
// Reports per-solve p50 / p99 / max [ns], the share of exact answers, and the
// mean J against the previous configuration.
#include <benchmark/benchmark.h>
#include <pcc/config.hpp>
#include <pcc/jacobian.hpp>
#include <pcc/kinematics.hpp>
#include <pcc/solver.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace pcc;

RobotModel default_model() { return load_config_file(PCC_SOURCE_DIR "/config/default.yaml").robot; }

// The target a configuration reaches: FK of its tip.
TargetPose target_from(const Configuration& q) {
  const auto f = forward_kinematics(q);
  TargetPose t;
  t.p_BT = f[3].p;
  t.q_BT = Eigen::Quaterniond(f[3].R);
  return t;
}

// With PCC_BENCH_CASES_DIR set, a class writes its cases there as JSON lines
// {"position", "orientation", "previous"} (%.17g: the same doubles), so that
// bench/bench_python.py times pcc_ik.Solver.solve_batch on the same solves.
void dump_cases(const char* name, const std::vector<TargetPose>& targets, const std::vector<Configuration>& previous) {
  const char* dir = std::getenv("PCC_BENCH_CASES_DIR");
  if (!dir) return;
  const std::string path = std::string(dir) + "/" + name + ".jsonl";
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const TargetPose& t = targets[i];
    std::fprintf(f, "{\"position\": [%.17g, %.17g, %.17g], \"orientation\": [%.17g, %.17g, %.17g, %.17g]",
                 t.p_BT.x(), t.p_BT.y(), t.p_BT.z(), t.q_BT.w(), t.q_BT.x(), t.q_BT.y(), t.q_BT.z());
    if (i < previous.size()) {
      std::fprintf(f, ", \"previous\": [");
      for (int k = 0; k < 3; ++k)
        std::fprintf(f, "%s[%.17g, %.17g, %.17g]", k ? ", " : "", previous[i][k].theta, previous[i][k].phi,
                     previous[i][k].length);
      std::fprintf(f, "]");
    }
    std::fprintf(f, "}\n");
  }
  std::fclose(f);
}

// p50, p99 and max of per-solve times [ns] (sorts them).
void timing_counters(benchmark::State& state, std::vector<double>& ns) {
  std::sort(ns.begin(), ns.end());
  const auto pct = [&](double p) { return ns[std::min(ns.size() - 1, std::size_t(p * ns.size()))]; };
  state.counters["p50_ns"] = pct(0.50);
  state.counters["p99_ns"] = pct(0.99);
  state.counters["max_ns"] = ns.back();
  double sum = 0.0;
  for (double x : ns) sum += x;
  state.counters["mean_ns"] = sum / double(ns.size());
}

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
    for (int k = 1; k <= n; ++k) st.targets.push_back(target_from(q(double(k) / n)));
    return st;
  }();
  return s;
}

// Generic baselines a user would write, warm-started from the previous
// answer, with the same analytic Jacobian, in bending coordinates (the
// favourable choice: (theta, phi) are singular at the straight pose), until
// 1e-9 m / 1e-9 rad or 200 iterations. Both keep to the limits the same way:
// a variable on its bound that the step pushes outward is frozen for that
// step (its Jacobian column dropped, or theta_max's radial direction
// projected out) and the step solved again, then the result is clamped.
// (Plain clamping stalled on 43 % of the stream at about 4e-9 m, once the
// minimum-norm steps had drifted a length onto its bound: a clamped step is
// no descent.) Each finds *an* exact configuration, not the least-change one.
//  - Damped least squares (Wampler; Nakamura and Hanafusa): the step
//    J^T (J J^T + lambda^2 I)^-1 e with a fixed damping lambda = 0.01, taken
//    every iteration. The textbook form and this benchmark's first baseline
//    (issue #22's "DLS baseline").
//  - Levenberg-Marquardt: the same step with adaptive damping (lambda
//    shrinks x0.3 on an accepted step, grows x10 on a rejected one, Nielsen
//    style, scaled by the diagonal of J J^T), a step taken only when it
//    lowers |e|: the strongest generic baseline, quadratic near a root.
struct BaselineResult {
  Configuration q;
  bool exact;
  int iterations;
};

enum class Damping : std::uint8_t { kFixed, kAdaptive };

BaselineResult baseline_solve(const TargetPose& t, const Configuration& prev, const RobotModel& m, Damping damping) {
  BendingVector9 x = to_bending_vector(prev);
  const Mat3 R_goal = t.q_BT.toRotationMatrix();
  Jacobian69 J;
  auto error = [&](const BendingVector9& xs, Jacobian69* Jp) {
    const Frame f = forward_kinematics_bending(xs, Jp);
    Eigen::Matrix<double, 6, 1> e;
    e << t.p_BT - f.p, rotation_vector(R_goal * f.R.transpose());
    return e;
  };
  auto clamp = [&](BendingVector9* xs) {
    for (int i = 0; i < 3; ++i) {
      const SegmentLimits& l = m.segments[i];
      (*xs)(3 * i + 2) = std::clamp((*xs)(3 * i + 2), l.length_min, l.length_max);
      const double th = xs->segment<2>(3 * i).norm();
      if (th > l.theta_max) xs->segment<2>(3 * i) *= l.theta_max / th;
    }
  };
  constexpr double kDlsDamping = 1e-2;  // lambda of the fixed-damping DLS
  Eigen::Matrix<double, 6, 1> e = error(x, &J);
  double lambda = 1e-6;  // Levenberg-Marquardt's, relative to diag(J J^T)
  int it = 0;
  bool exact = false;
  for (; it < 200; ++it) {
    if (e.head<3>().norm() <= 1e-9 && e.tail<3>().norm() <= 1e-9) {
      exact = true;
      break;
    }
    Jacobian69 Jf = J;
    BendingVector9 x_try;
    for (int round = 0; round < 4; ++round) {
      Eigen::Matrix<double, 6, 6> A = Jf * Jf.transpose();
      if (damping == Damping::kFixed)
        A.diagonal().array() += kDlsDamping * kDlsDamping;
      else
        A.diagonal().array() += lambda * (1.0 + A.diagonal().array());
      const BendingVector9 dx = Jf.transpose() * A.ldlt().solve(e);
      x_try = x + dx;
      bool frozen = false;
      for (int i = 0; i < 3; ++i) {
        const SegmentLimits& l = m.segments[i];
        const double L = x(3 * i + 2);
        if ((L >= l.length_max && dx(3 * i + 2) > 0) || (L <= l.length_min && dx(3 * i + 2) < 0)) {
          if (Jf.col(3 * i + 2).squaredNorm() > 0) Jf.col(3 * i + 2).setZero(), frozen = true;
        }
        const Eigen::Vector2d b = x.segment<2>(3 * i);
        if (b.norm() >= l.theta_max * (1 - 1e-12) && b.dot(dx.segment<2>(3 * i)) > 0) {
          const Eigen::Vector2d r = b.normalized();
          const Eigen::Matrix<double, 6, 1> radial = Jf.middleCols<2>(3 * i) * r;
          if (radial.squaredNorm() > 0) Jf.middleCols<2>(3 * i) -= radial * r.transpose(), frozen = true;
        }
      }
      if (!frozen) break;
    }
    clamp(&x_try);
    Jacobian69 J_try;
    const Eigen::Matrix<double, 6, 1> e_try = error(x_try, &J_try);
    if (damping == Damping::kFixed) {  // every step taken
      x = x_try, e = e_try, J = J_try;
    } else if (e_try.squaredNorm() < e.squaredNorm()) {
      x = x_try, e = e_try, J = J_try;
      lambda = std::max(1e-12, lambda * 0.3);
    } else {
      lambda *= 10.0;
    }
  }
  return BaselineResult{from_bending_vector(x), exact, it};
}

void report(benchmark::State& state, std::vector<double>& ns, int exact, double cost_sum, long iterations) {
  timing_counters(state, ns);
  state.counters["exact_share"] = double(exact) / ns.size();
  state.counters["mean_J"] = cost_sum / ns.size();
  state.counters["mean_iter"] = double(iterations) / ns.size();
}

// Runs the tracking stream through solve(target, previous) -> {configuration,
// exact, iterations}, timing each call.
// solve(target, previous, before_previous, before_that) for solvers that predict.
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
    Configuration prev = s.start, prev2 = s.start, prev3 = s.start;
    for (const TargetPose& t : s.targets) {
      const auto t0 = std::chrono::steady_clock::now();
      const BaselineResult r = solve(t, prev, prev2, prev3);
      const auto t1 = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(r);
      ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
      exact += r.exact;
      cost_sum += solver.cost(r.q, prev);
      iterations += r.iterations;
      prev3 = prev2;
      prev2 = prev;
      prev = r.q;
    }
  }
  state.SetItemsProcessed(state.iterations() * s.targets.size());
  report(state, ns, exact, cost_sum, iterations);
}

void BM_MinimalChangeSolve(benchmark::State& state) {
  const Solver solver(default_model());
  dump_cases("tracking", stream().targets, {stream().start});  // each from the answer before: a chain
  run_stream(state, [&](const TargetPose& t, const Configuration& prev, const Configuration&, const Configuration&) {
    const SolveResult r = solver.solve(t, prev);
    return BaselineResult{r.configuration, r.status == SolveStatus::kOk, r.iterations};
  });
}
BENCHMARK(BM_MinimalChangeSolve)->Unit(benchmark::kMillisecond);

// The same with the second-order predictor from the three previous answers
// (what the daemon passes on a stream of fresh targets).
void BM_MinimalChangeSolvePredicted(benchmark::State& state) {
  const Solver solver(default_model());
  run_stream(state, [&](const TargetPose& t, const Configuration& prev, const Configuration& prev2,
                        const Configuration& prev3) {
    const SolveResult r = solver.solve(t, prev, &prev2, &prev3);
    return BaselineResult{r.configuration, r.status == SolveStatus::kOk, r.iterations};
  });
}
BENCHMARK(BM_MinimalChangeSolvePredicted)->Unit(benchmark::kMillisecond);

void BM_DampedLeastSquaresBaseline(benchmark::State& state) {
  const RobotModel m = default_model();
  run_stream(state, [&](const TargetPose& t, const Configuration& prev, const Configuration&, const Configuration&) {
    return baseline_solve(t, prev, m, Damping::kFixed);
  });
}
BENCHMARK(BM_DampedLeastSquaresBaseline)->Unit(benchmark::kMillisecond);

void BM_LevenbergMarquardtBaseline(benchmark::State& state) {
  const RobotModel m = default_model();
  run_stream(state, [&](const TargetPose& t, const Configuration& prev, const Configuration&, const Configuration&) {
    return baseline_solve(t, prev, m, Damping::kAdaptive);
  });
}
BENCHMARK(BM_LevenbergMarquardtBaseline)->Unit(benchmark::kMillisecond);

}  // namespace

namespace {

// Jump classes: each is a fixed, seeded set of solves (previous, target),
// timed one by one; the counters give p50 / p99 / max [ns], the share of
// exact answers and of KKT-certified ones, and the mean J against the
// generator's J (<= 1: no costlier than the configuration the target came from).
struct Job {
  TargetPose target;
  Configuration previous, generator;
};

Configuration random_config(std::mt19937_64& g, const RobotModel& m, double fraction) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Configuration q;
  for (int i = 0; i < 3; ++i) {
    const SegmentLimits& l = m.segments[i];
    q[i] = SegmentParams{u(g) * fraction * l.theta_max, wrap_to_pi(-M_PI + 2 * M_PI * u(g)),
                         l.length_min + (l.length_max - l.length_min) * u(g)};
  }
  return q;
}

std::vector<Job> jump_jobs(const RobotModel& m, std::uint64_t seed, int n) {
  std::mt19937_64 g(seed);
  std::vector<Job> jobs;
  for (int i = 0; i < n; ++i) {
    Job j;
    j.generator = random_config(g, m, 0.9);
    j.previous = random_config(g, m, 0.9);
    j.target = target_from(j.generator);
    jobs.push_back(j);
  }
  return jobs;
}

// unbudgeted: the same solver without a time budget, for a budgeted class.
// Its answers (99.5-100 % certified minimal) are the reference of
// least_change_share: the share of answers no costlier than it (1e-4
// relative), which a search cut by the budget may still reach.
void run_jobs(benchmark::State& state, const Solver& solver, const std::vector<Job>& jobs,
              const Solver* unbudgeted = nullptr) {
  std::vector<double> reference(jobs.size(), INFINITY);
  if (unbudgeted)
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      const SolveResult r = unbudgeted->solve(jobs[i].target, jobs[i].previous);
      if (r.status == SolveStatus::kOk) reference[i] = r.cost;
    }
  std::vector<double> ns;
  int exact = 0, kkt = 0, minimal = 0, n = 0, least_change = 0;
  double ratio = 0.0;
  // Each job is solved kRepeats times: ns keeps the first run's time,
  // max_of_min is the largest over jobs of the fastest repeat. The repeats
  // are whole passes over the jobs, not back to back: a host stall (an
  // interrupt, a VM's neighbours; a burst of a millisecond or more) then
  // hits one repeat of a job, not all three, so a max_ns above the budget
  // with max_of_min_ns within it is the host, not the solver; both are
  // reported.
  constexpr int kRepeats = 3;
  std::vector<std::int64_t> fastest(jobs.size(), std::numeric_limits<std::int64_t>::max());
  for (auto _ : state) {
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      const Job& j = jobs[i];
      const SolveResult r = solver.solve(j.target, j.previous);
      least_change += r.status == SolveStatus::kOk && r.cost <= reference[i] * (1 + 1e-4) + 1e-12;
      benchmark::DoNotOptimize(r);
      ns.push_back(static_cast<double>(r.solve_ns));
      fastest[i] = std::min(fastest[i], r.solve_ns);
      ++n;
      exact += r.status == SolveStatus::kOk;
      kkt += r.certificate.kkt;
      minimal += r.certificate.minimal;
      if (r.status == SolveStatus::kOk) ratio += r.cost / std::max(1e-12, solver.cost(j.generator, j.previous));
    }
    for (int k = 1; k < kRepeats; ++k)
      for (std::size_t i = 0; i < jobs.size(); ++i) {
        const SolveResult again = solver.solve(jobs[i].target, jobs[i].previous);
        benchmark::DoNotOptimize(again);
        fastest[i] = std::min(fastest[i], again.solve_ns);
      }
  }
  const double max_of_min = static_cast<double>(*std::max_element(fastest.begin(), fastest.end()));
  timing_counters(state, ns);
  state.counters["max_of_min3_ns"] = max_of_min;
  state.counters["exact_share"] = double(exact) / n;
  state.counters["kkt_share"] = double(kkt) / n;
  state.counters["minimal_share"] = double(minimal) / n;  // certified minimal: KKT, and the search completed
  if (unbudgeted) state.counters["least_change_share"] = double(least_change) / n;
  state.counters["J_over_generator"] = exact ? ratio / exact : 0.0;
}

// Far jumps: extensible (the family search) or all three lengths fixed (the
// inextensible enumeration), without a budget or under one [ns]: 500 us is
// the daemon's bundled budget (half a 1 kHz period), 250 us a quarter; the
// anytime search returns its best exact in-limit answer by then.
void BM_FarJump(benchmark::State& state, bool inextensible, std::int64_t budget_ns) {
  RobotModel m = default_model();
  if (inextensible)
    for (auto& s : m.segments) s.length_min = s.length_max = s.length_nominal;
  const std::vector<Job> jobs = jump_jobs(m, inextensible ? 1202 : 1201, 200);
  if (budget_ns == 0) {
    std::vector<TargetPose> targets;
    std::vector<Configuration> previous;
    for (const Job& j : jobs) targets.push_back(j.target), previous.push_back(j.previous);
    dump_cases(inextensible ? "far_inextensible" : "far_extensible", targets, previous);
  }
  SolverOptions o;
  o.time_budget_ns = budget_ns;
  const Solver unbudgeted(m);
  run_jobs(state, Solver(m, o), jobs, budget_ns > 0 ? &unbudgeted : nullptr);
}
BENCHMARK_CAPTURE(BM_FarJump, Extensible, false, 0)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_FarJump, Inextensible, true, 0)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_FarJump, ExtensibleBudget500us, false, 500000)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_FarJump, ExtensibleBudget250us, false, 250000)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_FarJump, InextensibleBudget500us, true, 500000)->Unit(benchmark::kMillisecond)->Iterations(1);

// Unreachable within the limits: a target inside the reach that no
// configuration within theta_max = 0.2 reaches; every phase runs to its end.
void BM_WorstCaseUnreachable(benchmark::State& state) {
  pcc::RobotModel m = default_model();
  for (auto& s : m.segments) s.theta_max = 0.2;
  const pcc::Solver solver(m);
  pcc::TargetPose t;
  t.p_BT = pcc::Vec3(0.15, 0, 0.1);
  t.q_BT = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, pcc::Vec3::UnitY()));
  const pcc::Configuration prev = pcc::straight_configuration(m);
  int iterations = 0;
  std::int64_t worst = 0;
  for (auto _ : state) {
    const pcc::SolveResult r = solver.solve(t, prev);
    benchmark::DoNotOptimize(r);
    iterations = r.iterations;
    worst = std::max(worst, r.solve_ns);
  }
  state.counters["iterations"] = iterations;
  state.counters["max_ns"] = static_cast<double>(worst);
}
BENCHMARK(BM_WorstCaseUnreachable)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
