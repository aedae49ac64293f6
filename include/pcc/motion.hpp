// Motion safety: rate caps and the slew step (pure functions, no LCM). The
// daemon publishes, every tick, at most one capped step from the last
// published configuration towards the exact minimal-change solution.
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
  bool any_cap() const { return max_bending_rate > 0.0 || max_length_rate > 0.0 || max_actuator_rate > 0.0; }
};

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

}  // namespace pcc
