// The minimal-change three-segment IK solver: of all exact solutions for a
// target tip pose, the one closest to the previous configuration in
//   J(q) = sum_i w_b |b_i - b'_i|^2 + w_L ((L_i - L'_i) / L_nom,i)^2,
// within the robot's limits (lengths, theta_max, and the actuator limits when
// an ActuatorModel is given). Real-time safe: no allocation, no exceptions,
// bounded work (iteration caps, a fixed sample set, an optional time budget);
// the result carries its own timing and a certificate of what it proved.
//
// Phases (src/solver/solver.cpp, one function each): check_input (validate,
// reach) -> warm_track (active-set SQP from the previous configuration; for
// an all-inextensible robot's far target only after its enumeration, when
// that found nothing within the limits) ->
// family_stage (the exact solution family of the paper's Sec. V, Eqs.
// (43)-(46), sampled and polished) or, when every length is fixed,
// inextensible_stage (all isolated solutions), each ending, when nothing
// within the limits was found, with the corner resorts (a pinned walk, a
// dense pass, every segment on theta_max solved on its own) -> publish
// (certify, the FK check of the published form) or refuse.
#pragma once

#include <pcc/actuators.hpp>
#include <pcc/robot_model.hpp>

#include <cstdint>
#include <memory>

namespace pcc {

namespace detail {
struct Problem;
struct RootProblems;
}

/// A desired tip pose in the base frame.
struct TargetPose {
  Vec3 p_BT = Vec3::Zero();                               // [m]
  Eigen::Quaterniond q_BT = Eigen::Quaterniond::Identity();  // (w, x, y, z); norm within 1e-3 of 1
};

enum class SolveStatus : std::uint8_t {
  kOk = 0,              // configuration reaches the target to 1e-9 m / 1e-9 rad within limits
  kOutOfReach,          // provably outside the workspace (beyond the sum of length_max): previous returned
  kNoSolutionInLimits,  // exact solutions exist but none was found within the limits; `blocking` says which
  kInvalid,             // bad input (non-finite, bad quaternion, bad previous): previous returned
  kBudgetExceeded,      // the time budget was spent before any exact in-limit answer: previous returned
  kSearchStopped,       // the search stopped at max_total_iterations before it was complete and had found no
                        // exact in-limit answer: not a proof that none exists (`reason` says what it saw)
  kInternalError,       // the solver failed on its own (an answer that lost accuracy, a non-finite cost):
                        // previous returned; please report it with the target and previous configuration
};

const char* to_string(SolveStatus status);

/// A limit of the robot: which one binds (an answer on it) or blocks (no
/// solution within the limits because of it).
struct LimitRef {
  enum class Kind : std::uint8_t { kNone, kLengthMin, kLengthMax, kThetaMax, kActuatorMin, kActuatorMax };
  Kind kind = Kind::kNone;
  int index = -1;  // segment (0-based) for length and theta limits, actuator (0-based) for actuator limits
};
const char* to_string(LimitRef::Kind kind);

/// What the solver verified about its answer.
struct Certificate {
  bool kkt = false;                  // feasible, stationary, and every active limit's multiplier signed right
  double stationarity = INFINITY;    // |projected gradient of J| / (|gradient| + 1e-12) at the answer [-]
  double worst_multiplier = 0.0;     // most negative active-limit multiplier (>= -tol when kkt) [J units]
  int active_limits = 0;             // limits the answer sits on
  bool global_stage = false;         // the family search / inextensible enumeration ran
  int candidates = 0;                // exact family members (or inextensible roots) seen by it
  int solutions = 0;                 // all-inextensible robots: distinct exact solutions found (any limits)
  bool minimal = false;              // least J among everything seen, and the search completed within budget
};

struct SolveResult {
  SolveStatus status = SolveStatus::kInvalid;
  Configuration configuration{};   // theta in [0, theta_max], phi in (-pi, pi], length in limits
  double position_error = 0.0;     // |p_FK - p_target| [m]
  double orientation_error = 0.0;  // angle of R_FK^T R_target [rad]
  double cost = 0.0;               // J against the previous configuration
  int iterations = 0;              // iterations over all phases: SQP, and Newton in the family's chart (inextensible)
  int seeds_tried = 0;             // SQP runs (warm start, polishes, roots)
  std::int64_t solve_ns = 0;       // wall time of this solve [ns], CLOCK_MONOTONIC
  LimitRef binding{};              // kOk: a limit the answer sits on (the first), else kNone
  LimitRef blocking{};             // kNoSolutionInLimits: the limit that blocks
  Certificate certificate{};
  // The time budget (SolverOptions::time_budget_ns) ended before the solve
  // did, and the solve had a global stage to run (the only phase the budget
  // stops): its search may have been cut, and an unbudgeted solve of the
  // same input may answer differently. False: the answer is the unbudgeted
  // one, bit for bit (the budget only ever stops work).
  bool budget_cut = false;
  char reason[192] = {0};          // why, when status != kOk (NUL-terminated)
};

/// Every exact solution of an all-inextensible robot, for `pcc-ik solve --all`.
constexpr int kMaxInextensibleSolutions = 32;
struct AllSolutions {
  SolveStatus status = SolveStatus::kInvalid;  // kOk when at least one exact solution (any limits) exists
  int count = 0;
  std::array<Configuration, kMaxInextensibleSolutions> configuration{};
  std::array<double, kMaxInextensibleSolutions> cost{};       // J against the previous configuration
  std::array<bool, kMaxInextensibleSolutions> within_limits{};
  int best = -1;  // least-J solution within limits, or -1
  char reason[192] = {0};
};

/// The robot model, options and actuator limits are kept by value and
/// read-only. solve() is const and keeps no state between calls (its scratch
/// space is on the stack, fixed-size), so one Solver may be shared between
/// threads.
class Solver {
 public:
  Solver(const RobotModel& model, const SolverOptions& options = SolverOptions{},
         const ActuatorModel& actuators = ActuatorModel{});

  /// Solve for the target starting from `previous`. Never throws, never
  /// allocates.
  SolveResult solve(const TargetPose& target, const Configuration& previous) const noexcept;
  /// The same on a stream, given the configuration before `previous` (the
  /// answer two solves ago) and optionally the one before that: the warm
  /// iteration starts from the predictor 2 x[k-1] - x[k-2] (first order) or
  /// 3 x[k-1] - 3 x[k-2] + x[k-3] (second order) in bending coordinates
  /// (b, L), which are smooth through the straight pose where (theta, phi)
  /// are not. J is still measured from `previous`, so the answer is the same
  /// least-change solution; the prediction only saves iterations. A hint is
  /// ignored when null, non-finite, or when its step was a jump (J above
  /// 1e-2); if the iteration from the prediction fails, `previous` is the
  /// start.
  SolveResult solve(const TargetPose& target, const Configuration& previous,
                    const Configuration* before_previous, const Configuration* before_that = nullptr) const noexcept;
  /// Robots whose three lengths are all fixed: the isolated exact solutions
  /// (deduplicated) that a denser seed set than solve()'s reaches: every one
  /// within the limits that an independent Newton search finds (the tests);
  /// beyond them (bends up to 2 pi) nearly all, and one with a segment curled
  /// near 2 pi can be missed. Offline use (no time budget). status kInvalid
  /// for other robots or bad input.
  AllSolutions solve_all(const TargetPose& target, const Configuration& previous) const noexcept;

  /// J(q) against q_prev.
  double cost(const Configuration& q, const Configuration& q_prev) const noexcept;

  const RobotModel& model() const { return model_; }
  const SolverOptions& options() const { return options_; }
  const ActuatorModel& actuators() const { return actuators_; }

 private:
  RobotModel model_;
  SolverOptions options_;
  ActuatorModel actuators_;
  std::shared_ptr<const detail::Problem> problem_;  // derived once at construction, immutable
  std::shared_ptr<const detail::RootProblems> root_problems_;  // all-inextensible robots' enumeration; else null
};

}  // namespace pcc
