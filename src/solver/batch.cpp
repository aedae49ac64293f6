#include <pcc/batch.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <thread>
#include <vector>

namespace pcc {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Configuration configuration_at(const double* q) {
  Configuration c;
  for (int s = 0; s < kNumSegments; ++s) c[s] = {q[3 * s], q[3 * s + 1], q[3 * s + 2]};
  return c;
}

void store_configuration(const Configuration& c, double* q) {
  for (int s = 0; s < kNumSegments; ++s) {
    q[3 * s] = c[s].theta;
    q[3 * s + 1] = c[s].phi;
    q[3 * s + 2] = c[s].length;
  }
}

TargetPose target_at(const double* p, const double* q) {
  TargetPose t;
  t.p_BT = Vec3(p[0], p[1], p[2]);
  t.q_BT = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  return t;
}

// Runs body(i) for i in [0, n) on `threads` threads (this one among them).
// Work is handed out in small blocks from a shared counter: far jumps take
// 100x a tracking step, so fixed slices would leave a thread idle. Which
// thread solves a pose does not change its answer.
template <typename Body>
void parallel_for(int n, int threads, const Body& body) noexcept {
  threads = std::clamp(threads, 1, std::max(1, n));
  if (threads == 1) {
    for (int i = 0; i < n; ++i) body(i);
    return;
  }
  constexpr int kBlock = 8;
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int start = next.fetch_add(kBlock); start < n; start = next.fetch_add(kBlock))
      for (int i = start, end = std::min(n, start + kBlock); i < end; ++i) body(i);
  };
  // Thread start-up can fail (resource limits): then the work runs on fewer.
  std::vector<std::thread> pool;
  try {
    pool.reserve(static_cast<std::size_t>(threads - 1));
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  } catch (...) {
  }
  worker();
  for (std::thread& t : pool) t.join();
}

void record(const SolveResult& r, int i, const BatchOutput& out) {
  if (out.status) out.status[i] = static_cast<std::uint8_t>(r.status);
  if (out.configuration) store_configuration(r.configuration, out.configuration + 9 * static_cast<std::ptrdiff_t>(i));
  if (out.cost) out.cost[i] = r.status == SolveStatus::kOk ? r.cost : kNaN;
  if (out.solve_ns) out.solve_ns[i] = r.solve_ns;
}

std::uint64_t splitmix64(std::uint64_t* state) {
  std::uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double unit_interval(std::uint64_t* state) { return double(splitmix64(state) >> 11) * 0x1.0p-53; }  // [0, 1)

}  // namespace

void solve_batch(const Solver& solver, const BatchInput& in, const BatchOutput& out, int threads) noexcept {
  if (in.count <= 0) return;
  if (in.start == BatchStart::kChain) {
    Configuration start = configuration_at(in.previous);
    for (int i = 0; i < in.count; ++i) {
      const SolveResult r = solver.solve(target_at(in.position_m + 3 * i, in.orientation_wxyz + 4 * i), start);
      record(r, i, out);
      start = r.configuration;  // the answer, or the held start when refused
    }
    return;
  }
  parallel_for(in.count, threads, [&](int i) {
    const double* prev = in.start == BatchStart::kEach ? in.previous + 9 * static_cast<std::ptrdiff_t>(i) : in.previous;
    record(solver.solve(target_at(in.position_m + 3 * i, in.orientation_wxyz + 4 * i), configuration_at(prev)), i,
           out);
  });
}

void random_orientations(std::uint64_t seed, int count, double* q) noexcept {
  // K. Shoemake, "Uniform random rotations", Graphics Gems III (1992).
  std::uint64_t state = seed;
  for (int k = 0; k < count; ++k) {
    const double u1 = unit_interval(&state), u2 = unit_interval(&state), u3 = unit_interval(&state);
    const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
    double w = b * std::cos(2.0 * M_PI * u3), x = a * std::sin(2.0 * M_PI * u2), y = a * std::cos(2.0 * M_PI * u2),
           z = b * std::sin(2.0 * M_PI * u3);
    if (w < 0.0) w = -w, x = -x, y = -y, z = -z;  // q and -q are one rotation
    q[4 * k] = w, q[4 * k + 1] = x, q[4 * k + 2] = y, q[4 * k + 3] = z;
  }
}

void box_grid(const double lower_m[3], const double upper_m[3], const int counts[3], double* position_m) noexcept {
  auto coordinate = [&](int axis, int i) {
    if (counts[axis] <= 1) return lower_m[axis];
    return lower_m[axis] + (upper_m[axis] - lower_m[axis]) * (double(i) / double(counts[axis] - 1));
  };
  std::ptrdiff_t row = 0;
  for (int i = 0; i < counts[0]; ++i)
    for (int j = 0; j < counts[1]; ++j)
      for (int k = 0; k < counts[2]; ++k, ++row) {
        position_m[3 * row] = coordinate(0, i);
        position_m[3 * row + 1] = coordinate(1, j);
        position_m[3 * row + 2] = coordinate(2, k);
      }
}

void workspace_map(const Solver& solver, int position_count, const double* position_m, int orientation_count,
                   const double* orientation_wxyz, const Configuration& start, int threads, std::int32_t* reached,
                   double* least_cost) {
  if (position_count <= 0) return;
  std::unique_ptr<Solver> unbudgeted;
  if (solver.options().time_budget_ns != 0) {
    SolverOptions o = solver.options();
    o.time_budget_ns = 0;
    unbudgeted = std::make_unique<Solver>(solver.model(), o, solver.actuators());
  }
  const Solver& s = unbudgeted ? *unbudgeted : solver;
  // One task per position (all its orientations): the per-position sums need
  // no sharing between threads, and the order of the sum is fixed.
  parallel_for(position_count, threads, [&](int i) {
    std::int32_t n = 0;
    double best = kNaN;
    for (int k = 0; k < orientation_count; ++k) {
      const SolveResult r = s.solve(target_at(position_m + 3 * i, orientation_wxyz + 4 * k), start);
      if (r.status != SolveStatus::kOk) continue;
      ++n;
      if (!(r.cost >= best)) best = r.cost;  // NaN best: the first one
    }
    if (reached) reached[i] = n;
    if (least_cost) least_cost[i] = best;
  });
}

}  // namespace pcc
