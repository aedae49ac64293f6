// Many solves at once, on threads of their own: the Python bindings'
// solve_batch, workspace maps and `pcc-ik workspace`. Offline use: it starts
// threads (which allocate once per call), but nothing is allocated per pose
// and the answers do not depend on the thread count (each pose's answer is
// written to its own slot, and a solve keeps no state between calls).
#pragma once

#include <pcc/solver.hpp>

#include <cstdint>

namespace pcc {

/// Where each pose of a batch starts its solve.
enum class BatchStart : std::uint8_t {
  kShared,  // every pose from previous[0]
  kEach,    // pose i from previous[i]
  kChain,   // a trajectory: pose 0 from previous[0], pose i from the answer to pose i - 1
            // (the held configuration when pose i - 1 was refused, as the CLI does); one thread
};

/// Plain arrays, row-major, SI units. `position_m`: count x 3; `orientation_wxyz`:
/// count x 4 (unit quaternions); `previous`: 1 or count x 9 as (theta, phi, L)
/// per segment, base to tip.
struct BatchInput {
  int count = 0;
  const double* position_m = nullptr;
  const double* orientation_wxyz = nullptr;
  const double* previous = nullptr;
  BatchStart start = BatchStart::kShared;
};

/// Outputs, one slot per pose: status (SolveStatus as its integer code),
/// configuration (count x 9), cost (J against the pose's start; NaN when not
/// kOk), solve_ns. Any pointer may be null when not wanted.
struct BatchOutput {
  std::uint8_t* status = nullptr;
  double* configuration = nullptr;
  double* cost = nullptr;
  std::int64_t* solve_ns = nullptr;
};

/// Solves every pose with `solver.solve(target, start)` (no predictor: the
/// answers equal single solves). threads < 1 means 1; kChain runs on one.
void solve_batch(const Solver& solver, const BatchInput& in, const BatchOutput& out, int threads) noexcept;

/// `count` orientations uniform on SO(3) (Shoemake's method on a splitmix64
/// stream of `seed`), as unit quaternions (w, x, y, z) with w >= 0: the same
/// numbers on every machine and for every chunking of a workspace map.
void random_orientations(std::uint64_t seed, int count, double* orientation_wxyz) noexcept;

/// The points of a box grid, counts[0] x counts[1] x counts[2], x slowest:
/// point (i, j, k) is row (i * counts[1] + j) * counts[2] + k of `position_m`,
/// coordinate lower + (upper - lower) * (i / (n - 1)) (lower alone when n = 1).
void box_grid(const double lower_m[3], const double upper_m[3], const int counts[3], double* position_m) noexcept;

/// A workspace map: for each of `position_count` positions, how many of the
/// `orientation_count` orientations the robot reaches exactly within every
/// limit (status kOk, solved from `start`), and the least J from `start` among
/// them (NaN when none). Outputs have position_count slots. The solver's time
/// budget is not applied (a copy without it is made when it has one): a map
/// must not depend on how busy the machine is.
void workspace_map(const Solver& solver, int position_count, const double* position_m, int orientation_count,
                   const double* orientation_wxyz, const Configuration& start, int threads, std::int32_t* reached,
                   double* least_cost);

}  // namespace pcc
