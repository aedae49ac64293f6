// The robot model (read-only after start-up) and solver parameters. Loaded from
// YAML by pcc/config.hpp; plain structs so that tests and tools can build them
// directly.
#pragma once

#include <pcc/types.hpp>

#include <array>
#include <cstdint>
#include <optional>

namespace pcc {

constexpr int kNumSegments = 3;

using Configuration = std::array<SegmentParams, kNumSegments>;

/// Limits of one segment, SI units. length_min == length_max means an
/// inextensible segment.
struct SegmentLimits {
  double length_min = 0.08;      // [m] > 0
  double length_max = 0.16;      // [m] >= length_min
  double length_nominal = 0.12;  // [m] in [length_min, length_max]; scales length changes in the cost
  double theta_max = M_PI;       // [rad] in (0, 2 pi)
};

struct RobotModel {
  std::array<SegmentLimits, kNumSegments> segments{};  // base to tip
  Configuration initial{};                              // robot.initial: straight at nominal lengths by default
};

/// Cost weights of J = sum_i w_bending |b_i - b'_i|^2 + w_length ((L_i - L'_i) / L_nominal,i)^2.
struct SolverWeights {
  double bending = 1.0;  // [1/rad^2] > 0
  double length = 1.0;   // [-] > 0
};

/// Sanity bounds on a robot description (checked by the YAML loader): no
/// continuum robot leaves them; values outside are wrong units or nonsense.
struct RobotLimits {
  static constexpr double kMinLength_m = 1e-4;      // 0.1 mm
  static constexpr double kMaxLength_m = 100.0;
  static constexpr double kMinThetaMax_rad = 1e-3;
  static constexpr double kMinWeight = 1e-6;        // solver.weights
  static constexpr double kMaxWeight = 1e6;
  static constexpr int kMaxTotalIterations = 1000000;  // solver.max_total_iterations: about 10 s of search
};

/// solver.posture: a pull toward a preferred configuration, the standard
/// remedy for redundant IK. The solver then minimises
///   J(q; previous) + weight * J(q; configuration)
/// with the same metric, so a periodic target path gives a periodic
/// configuration path instead of wandering along the redundant directions.
/// The price: each answer is no longer the least change from the previous
/// one, but pulled toward `configuration` by about weight / (1 + weight) of
/// the way along the solution set each solve (docs/design.md).
struct SolverPosture {
  double weight = 0.0;                         // [-] in [0, 1]; 0: off, pure least change
  std::optional<Configuration> configuration;  // default: straight at nominal lengths
};

struct SolverOptions {
  SolverWeights weights{};
  SolverPosture posture{};
  int max_iterations = 30;              // per seed (restarts get twice this)
  int max_total_iterations = 4000;      // over all phases of one solve (solve_all excepted): bounds the work;
                                        // in-limit corner targets need up to ~2 100, proving a refusal up to
                                        // ~3 200, ~3 400 (median) on all-inextensible robots (docs/benchmarks.md)
  double tolerance_position = 1e-12;    // [m] convergence target (the acceptance bar is 1e-9)
  double tolerance_orientation = 1e-12; // [rad]
  std::int64_t time_budget_ns = 0;      // wall time a solve may take [ns], checked every iteration; 0: no limit
  int family_samples = 32;              // exact family members the global stage's first pass evaluates (about
                                        // 1.2 us each); the inextensible enumeration seeds from twice as many
};

/// The straight configuration at nominal lengths.
Configuration straight_configuration(const RobotModel& model);

/// Whether q is within the model's limits (with a small slack for rounding).
bool within_limits(const RobotModel& model, const Configuration& q, double slack = 1e-12);

/// The first segment (0-based) whose theta is outside [0, theta_max + slack]
/// or whose length is outside [length_min - slack, length_max + slack] (NaN is
/// outside), or -1: for messages that name the segment.
int first_segment_beyond_limits(const RobotModel& model, const Configuration& q, double slack = 1e-12);

}  // namespace pcc
