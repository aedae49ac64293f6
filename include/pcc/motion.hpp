// Motion safety: rate and acceleration caps, the slew step and the
// acceleration-limited motion step (pure functions, no LCM). The daemon
// publishes, every tick, one capped step from the last published
// configuration towards the exact minimal-change solution. docs/actuators.md
// ("Motion") describes the profile and what a driver receives.
#pragma once

#include <pcc/actuators.hpp>
#include <pcc/robot_model.hpp>

namespace pcc {

/// daemon.motion; 0 switches a cap off.
struct MotionLimits {
  double max_bending_rate = 0.0;   // [rad/s] on |b_i(t+dt) - b_i(t)| per segment (b = theta (cos phi, sin phi))
  double max_length_rate = 0.0;    // [m/s] on |L_i(t+dt) - L_i(t)| per segment
  double max_goal_distance = 0.0;  // [J units] a target whose solution is farther is refused, not slewed to
  double max_actuator_rate = 0.0;  // [m/s] on every actuator's length, when actuators are configured
  double max_bending_accel = 0.0;  // [rad/s^2] on |d/dt of b_i's rate| per segment
  double max_length_accel = 0.0;   // [m/s^2] per segment
  double max_actuator_accel = 0.0; // [m/s^2] on every actuator's length, when actuators are configured
  bool any_rate_cap() const { return max_bending_rate > 0.0 || max_length_rate > 0.0 || max_actuator_rate > 0.0; }
  bool any_accel_cap() const { return max_bending_accel > 0.0 || max_length_accel > 0.0 || max_actuator_accel > 0.0; }
  bool any_cap() const { return any_rate_cap() || any_accel_cap(); }
};

/// A configuration's rate in the solver's coordinates x = (b_1, L_1, b_2, L_2,
/// b_3, L_3): [rad/s, rad/s, m/s] per segment (b is smooth through theta = 0,
/// phi's rate is not).
using ConfigurationRate = Eigen::Matrix<double, 9, 1>;

struct SlewStep {
  Configuration q{};      // the configuration to publish this tick
  bool arrived = false;   // q is the goal itself
  double fraction = 1.0;  // of the remaining way taken, in (0, 1]
};

/// One tick's step from `from` towards `goal`: the straight line in the
/// solver's coordinates (b_i, L_i), scaled by the largest fraction s in (0, 1]
/// that keeps every segment's |s db_i| <= max_bending_rate dt and
/// |s dL_i| <= max_length_rate dt. The limits are convex in (b, L) (a disc
/// |b| <= theta_max, an interval of L), so every point of the line between two
/// configurations within limits is within them too. At s = 1 the goal itself
/// is returned (arrived, bit for bit). Real-time safe.
/// With `actuators` (may be null), max_actuator_rate caps every actuator's
/// length change too: lengths are linear in (b, L), so along the line each
/// changes by s times its whole change.
SlewStep slew_step(const Configuration& from, const Configuration& goal, const MotionLimits& limits, double dt_s,
                   const ActuatorModel* actuators = nullptr) noexcept;

/// The largest per-segment change between two configurations: bending vector
/// [rad] and length [m].
struct ConfigurationChange {
  double bending = 0.0;
  double length = 0.0;
};
ConfigurationChange largest_change(const Configuration& a, const Configuration& b) noexcept;

/// The largest s >= 0 such that s * w keeps every cap of one kind: per
/// segment |(s w)_b_i| <= bending, |(s w)_L_i| <= length, and every actuator
/// |row_j . (s w)| <= actuator (a cap of 0 is off). +infinity when no cap
/// binds w. With the rate caps it is the fastest speed along w, with the
/// acceleration caps the largest acceleration. Real-time safe.
double cap_scale(const ConfigurationRate& w, double bending, double length, double actuator,
                 const ActuatorModel* actuators) noexcept;

/// The state of an acceleration-limited motion: where the published
/// configuration is and how fast it moves.
struct MotionState {
  Configuration q{};
  ConfigurationRate rate = ConfigurationRate::Zero();  // [rad/s, m/s] in x
};

struct MotionStep {
  MotionState state;     // to publish this tick
  bool at_goal = false;  // the configuration is the goal, bit for bit (the rate may not be 0 yet)
  bool arrived = false;  // at the goal and at rest
  bool braking = false;  // the steering candidate would have left the limits: braked along the rate instead
};

/// One tick of the acceleration-limited motion towards `goal` (at rest),
/// dt_s after the last tick. With D = |goal - x| and u = (goal - x)/D, the
/// wanted rate is u * v(D): the largest speed from which, decelerating at
/// the caps' acceleration A(u) along u tick by tick, the arm stops at the
/// goal without passing it, no faster than the rate caps V(u) allow. The
/// rate moves towards it by at most the acceleration caps times dt (the
/// change is scaled as a whole). On the straight line from rest, and
/// whenever the rate already points at the goal, that is the discrete
/// time-optimal (trapezoidal) profile of the line, and the last step lands on
/// the goal exactly.
/// Staying inside the limits: they are convex in x (a disc |b_i| <=
/// theta_max_i, an interval of L_i, a slab per actuator), and the step keeps
/// the invariant that the stopping point (where braking along the present
/// rate at the caps would stop) lies inside them. A step along u keeps it
/// (its stopping point lies between x and the goal); when the goal changes
/// while moving, a step that would break it is replaced by braking along
/// the present rate, which keeps the stopping point where it was. Every
/// new rate is a blend of the present rate and a rate within the rate caps,
/// so the rate caps hold too. `robot` and `actuators` (may be null) give the
/// limits. Real-time safe.
MotionStep motion_step(const MotionState& from, const Configuration& goal, const MotionLimits& limits, double dt_s,
                       const RobotModel& robot, const ActuatorModel* actuators = nullptr) noexcept;

/// The same towards a goal that moves: a stream of targets whose goals
/// advance at goal_rate (estimated by the caller from the last two goals).
/// The plan is made in the frame that moves with the goal, so a stream
/// within the caps is followed exactly, the configuration landing on each
/// goal (at_goal) with the goal's rate; the caps and the limits hold as
/// above. goal_ahead_s > 0 aims at goal + goal_ahead_s * goal_rate (a tick
/// between two targets of a stream: the goal extrapolated, at_goal then
/// refers to that point). With goal_rate = 0 the goal is at rest, and the arm
/// decelerates within the caps and returns to it.
MotionStep motion_step(const MotionState& from, const Configuration& goal, const ConfigurationRate& goal_rate,
                       double goal_ahead_s, const MotionLimits& limits, double dt_s, const RobotModel& robot,
                       const ActuatorModel* actuators = nullptr) noexcept;

/// (x(to) - x(from)) / dt: the rate of a tick's step, what the daemon
/// publishes as the velocity feed-forward. Real-time safe.
ConfigurationRate configuration_rate(const Configuration& from, const Configuration& to, double dt_s) noexcept;

}  // namespace pcc
