// Study: false refusals (issue #22, item 1). Targets are the FK of a random
// configuration within every limit: theta and each length uniform in their
// ranges, snapped to 0 / theta_max and to a length bound in 10 % of draws
// each (the limits' edges and corners), phi uniform; skipped when an actuator
// limit rejects the generator. Each is solved without a budget (no time
// budget, no iteration cap) from straight (even draws) or from another random
// in-limit configuration (odd), with the config's other solver options. Every refusal is a false one: the generator is
// an exact solution within the limits. Prints the count per config and the
// inputs of the first --print refusals (5; %.17g: the same doubles) and
// exits 0: a measurement. With --fail-on-refusal it exits 1 on any refusal:
// the property test, for the configs where it holds (ctest false_refusals_*).
// --shipped-cap keeps the config's solver.max_total_iterations (4000 unless
// set): what `pcc-ik solve` answers, where a search cut by the cap ends
// search_stopped (honest, but not an answer).
//
//   study_false_refusals [--count N] [--seed S] [--print N] [--fail-on-refusal] [--shipped-cap] config.yaml...
#include <pcc/config.hpp>
#include <pcc/kinematics.hpp>
#include <pcc/solver.hpp>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace pcc;

Configuration random_in_limits(std::mt19937_64& g, const RobotModel& m) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Configuration q;
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = m.segments[i];
    double theta = u(g) * l.theta_max, length = l.length_min + (l.length_max - l.length_min) * u(g);
    const double a = u(g), b = u(g);
    if (a < 0.1) theta = 0.0;
    else if (a < 0.2) theta = l.theta_max;
    if (b < 0.1) length = l.length_min;
    else if (b < 0.2) length = l.length_max;
    q[i] = SegmentParams{theta, -M_PI + 2.0 * M_PI * u(g), length};
  }
  return q;
}

bool actuators_allow(const Config& c, const Configuration& q) {
  if (c.actuators.count == 0) return true;
  ActuatorValues v;
  actuator_forward(c.actuators, c.robot, q, &v);
  return first_actuator_beyond_limits(c.actuators, v) < 0;
}

void print_configuration(const char* name, const Configuration& q) {
  std::printf("    %s:", name);
  for (const SegmentParams& s : q) std::printf(" {%.17g, %.17g, %.17g}", s.theta, s.phi, s.length);
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  long count = 20000;
  long print = 5;  // refusals whose inputs are printed
  unsigned long long seed = 20261217;
  std::vector<std::string> configs;
  bool gate = false, shipped_cap = false;
  long refused_total = 0;
  for (int k = 1; k < argc; ++k) {
    if (!std::strcmp(argv[k], "--fail-on-refusal")) gate = true;
    else if (!std::strcmp(argv[k], "--shipped-cap")) shipped_cap = true;
    else if (!std::strcmp(argv[k], "--count") && k + 1 < argc) count = std::atol(argv[++k]);
    else if (!std::strcmp(argv[k], "--seed") && k + 1 < argc) seed = std::strtoull(argv[++k], nullptr, 10);
    else if (!std::strcmp(argv[k], "--print") && k + 1 < argc) print = std::atol(argv[++k]);
    else configs.push_back(argv[k]);
  }
  if (configs.empty() || count <= 0) {
    std::fprintf(stderr, "usage: study_false_refusals [--count N] [--seed S] [--print N] [--fail-on-refusal] [--shipped-cap] config.yaml...\n");
    return 2;
  }
  for (const std::string& path : configs) {
    Config c;
    try {
      c = load_config_file(path);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "study_false_refusals: %s\n", e.what());
      return 2;
    }
    SolverOptions o = c.solver;
    o.time_budget_ns = 0;  // without a budget: neither time nor (unless --shipped-cap) the iteration cap stops the search
    if (!shipped_cap) o.max_total_iterations = 1 << 20;
    const Solver solver(c.robot, o, c.actuators);
    std::mt19937_64 g(seed);
    long tried = 0, refused = 0, skipped = 0;
    for (long k = 0; k < count; ++k) {
      const Configuration gen = random_in_limits(g, c.robot);
      Configuration prev = k % 2 ? random_in_limits(g, c.robot) : c.robot.initial;
      if (!actuators_allow(c, gen)) {
        ++skipped;
        continue;
      }
      if (!actuators_allow(c, prev)) prev = c.robot.initial;
      const auto tips = forward_kinematics(gen);
      TargetPose t;
      t.p_BT = tips[kNumSegments].p;
      t.q_BT = Eigen::Quaterniond(tips[kNumSegments].R);
      const SolveResult r = solver.solve(t, prev);
      ++tried;
      if (r.status == SolveStatus::kOk) continue;
      if (++refused <= print) {
        std::printf("  refused #%ld (%s): %s\n", k, to_string(r.status), r.reason);
        print_configuration("generator", gen);
        print_configuration("previous", prev);
      }
    }
    std::printf("%s: %ld false refusals of %ld targets (%ld generators beyond an actuator limit skipped), seed %llu%s\n",
                path.c_str(), refused, tried, skipped, seed, shipped_cap ? ", the shipped iteration cap" : "");
    refused_total += refused;
  }
  return gate && refused_total > 0 ? 1 : 0;
}
