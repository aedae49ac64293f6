// The minimal-change three-segment IK solver: of all exact solutions for a
// target tip pose, the one closest to the previous configuration in
//   J(q) = sum_i w_b |b_i - b'_i|^2 + w_L ((L_i - L'_i) / L_nom,i)^2,
// within the robot's limits. Real-time safe: no allocation, no exceptions,
// bounded work (iteration cap, fixed seeds); the result carries its own timing.
#pragma once

#include <pcc/robot_model.hpp>

#include <cstdint>

namespace pcc {

/// A desired tip pose in the base frame.
struct TargetPose {
  Vec3 p_BT = Vec3::Zero();                               // [m]
  Eigen::Quaterniond q_BT = Eigen::Quaterniond::Identity();  // (w, x, y, z); norm within 1e-3 of 1
};

enum class SolveStatus : std::uint8_t {
  kOk = 0,       // configuration reaches the target to 1e-9 m / 1e-9 rad within limits
  kUnreachable,  // no solution within limits was found: previous configuration returned
  kInvalid,      // bad input (non-finite, bad quaternion, bad previous): previous returned
  kBudgetExceeded,  // SolverOptions::time_budget_ns spent before an exact answer: previous returned
};

const char* to_string(SolveStatus status);

struct SolveResult {
  SolveStatus status = SolveStatus::kInvalid;
  Configuration configuration{};   // theta in [0, theta_max], phi in (-pi, pi], length in limits
  double position_error = 0.0;     // |p_FK - p_target| [m]
  double orientation_error = 0.0;  // angle of R_FK^T R_target [rad]
  double cost = 0.0;               // J against the previous configuration
  int iterations = 0;              // Newton iterations over all seeds
  int seeds_tried = 0;
  std::int64_t solve_ns = 0;       // wall time of this solve [ns], CLOCK_MONOTONIC
  char reason[192] = {0};          // why, when status != kOk (NUL-terminated)
};

/// The robot model and options are kept by value and read-only; solve() is
/// const and keeps no state (its scratch space is on the stack, fixed-size),
/// so one Solver can be shared between threads.
class Solver {
 public:
  Solver(const RobotModel& model, const SolverOptions& options = SolverOptions{});

  /// Solve for the target starting from `previous`. Never throws, never
  /// allocates.
  SolveResult solve(const TargetPose& target, const Configuration& previous) const noexcept;

  /// J(q) against q_prev.
  double cost(const Configuration& q, const Configuration& q_prev) const noexcept;

  const RobotModel& model() const { return model_; }
  const SolverOptions& options() const { return options_; }

 private:
  RobotModel model_;
  SolverOptions options_;
};

}  // namespace pcc
