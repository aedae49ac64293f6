#include <pcc/motion.hpp>

#include <algorithm>
#include <cmath>

namespace pcc {

ConfigurationChange largest_change(const Configuration& a, const Configuration& b) noexcept {
  ConfigurationChange c;
  for (int i = 0; i < kNumSegments; ++i) {
    c.bending = std::max(c.bending, (to_bending(a[i]).b - to_bending(b[i]).b).norm());
    c.length = std::max(c.length, std::abs(a[i].length - b[i].length));
  }
  return c;
}

SlewStep slew_step(const Configuration& from, const Configuration& goal, const MotionLimits& limits, double dt_s,
                   const ActuatorModel* actuators) noexcept {
  SlewStep out;
  const ConfigurationChange d = largest_change(from, goal);
  double s = 1.0;
  if (limits.max_bending_rate > 0.0 && d.bending > 0.0) s = std::min(s, limits.max_bending_rate * dt_s / d.bending);
  if (limits.max_length_rate > 0.0 && d.length > 0.0) s = std::min(s, limits.max_length_rate * dt_s / d.length);
  if (limits.max_actuator_rate > 0.0 && actuators) {
    for (int j = 0; j < actuators->count; ++j) {
      const double dl = std::abs(actuator_length(actuators->actuators[j], goal) - actuator_length(actuators->actuators[j], from));
      if (dl > 0.0) s = std::min(s, limits.max_actuator_rate * dt_s / dl);
    }
  }
  out.fraction = s;
  if (s >= 1.0) {
    out.q = goal;
    out.arrived = true;
    return out;
  }
  for (int i = 0; i < kNumSegments; ++i) {
    const BendingCoords a = to_bending(from[i]), b = to_bending(goal[i]);
    BendingCoords m;
    m.b = a.b + s * (b.b - a.b);
    m.length = a.length + s * (b.length - a.length);
    out.q[i] = from_bending(m);
  }
  return out;
}

}  // namespace pcc
