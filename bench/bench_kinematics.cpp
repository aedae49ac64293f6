// Google Benchmark: FK, the tip sphere, and one full three-segment IK
// evaluation (sphere point + circle position -> configuration).
#include <benchmark/benchmark.h>
#include <pcc/kinematics.hpp>

#include <random>
#include <vector>

namespace {

using namespace pcc;

std::vector<std::array<SegmentParams, 3>> configurations(int n) {
  std::mt19937_64 g(42);
  std::uniform_real_distribution<double> th(0.0, 2.0), ph(-M_PI, M_PI), len(0.08, 0.16);
  std::vector<std::array<SegmentParams, 3>> out(n);
  for (auto& q : out)
    for (auto& s : q) s = SegmentParams{th(g), ph(g), len(g)};
  return out;
}

void BM_ForwardKinematics3(benchmark::State& state) {
  const auto qs = configurations(1024);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto tips = forward_kinematics(qs[i++ & 1023]);
    benchmark::DoNotOptimize(tips);
  }
}
BENCHMARK(BM_ForwardKinematics3);

void BM_TipSphere(benchmark::State& state) {
  const auto qs = configurations(1024);
  std::vector<Frame> ends;
  for (const auto& q : qs) ends.push_back(forward_kinematics(q)[3]);
  const Frame base;
  std::size_t i = 0;
  for (auto _ : state) {
    const TipSphere s = tip_sphere(base, ends[i++ & 1023]);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_TipSphere);

void BM_ThreeSegmentIkFromSpherePoint(benchmark::State& state) {
  // Tip 1 on the sphere (the generating tip, so every call is a valid
  // configuration) and tip 2 at tau = 0.5 of its tip circle.
  const auto qs = configurations(1024);
  std::vector<std::array<Frame, 4>> fs;
  for (const auto& q : qs) fs.push_back(forward_kinematics(q));
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& f = fs[i++ & 1023];
    const ThreeSegmentSolution s = three_segment_from_sphere_point(f[0], f[3], f[1].p, 0.5);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ThreeSegmentIkFromSpherePoint);

void BM_ThreeSegmentIkFromThetaPhiTau(benchmark::State& state) {
  const auto qs = configurations(1024);
  std::vector<std::array<Frame, 4>> fs;
  for (const auto& q : qs) fs.push_back(forward_kinematics(q));
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & 1023;
    const ThreeSegmentSolution s = three_segment_from_theta_phi_tau(fs[k][0], fs[k][3], qs[k][0].theta, qs[k][0].phi, 0.5);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ThreeSegmentIkFromThetaPhiTau);

}  // namespace

BENCHMARK_MAIN();
