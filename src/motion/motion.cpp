#include <pcc/motion.hpp>

#include <pcc/jacobian.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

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

namespace pcc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Rounding allowed beyond a limit by the containment test [rad, m]: the
// points it tests are convex combinations of points within the limits.
constexpr double kLimitSlack = 1e-12;

// x of a configuration and back: jacobian.hpp's conversions.
ConfigurationRate to_x(const Configuration& q) noexcept { return to_bending_vector(q); }
Configuration from_x(const ConfigurationRate& x) noexcept { return from_bending_vector(x); }

/// The largest speed s >= 0 along a line from which the remaining distance
/// D can be covered without passing its end, decelerating by at most `a`
/// (= A dt) per tick: s dt + dt sum_k max(0, s - k a) <= D. That sum is
/// piecewise linear in s; at s = n a it is dt a n (n + 1) / 2.
/// *lands: s dt = D, the next step reaches the end.
double stopping_speed(double D, double a, double dt, bool* lands) noexcept {
  *lands = false;
  if (!(a < kInf)) {
    *lands = true;
    return D / dt;
  }
  const double r = D / (a * dt);
  double n = std::floor((std::sqrt(1.0 + 8.0 * r) - 1.0) * 0.5);
  while (n > 0.0 && a * dt * n * (n + 1.0) * 0.5 > D) n -= 1.0;  // rounding of the square root
  while (a * dt * (n + 1.0) * (n + 2.0) * 0.5 <= D) n += 1.0;
  const double s = n == 0.0 ? D / dt : (D / dt + a * n * (n + 1.0) * 0.5) / (n + 1.0);
  // One step covers it (also on the boundary s = a, n = 1, up to rounding).
  if (s * dt >= D * (1.0 - 1e-12)) {
    *lands = true;
    return D / dt;
  }
  return s;
}

/// Braking along `rate` at the acceleration caps, tick by tick: where it stops.
ConfigurationRate stopping_point(const ConfigurationRate& x, const ConfigurationRate& rate, const MotionLimits& m,
                                 double dt, const ActuatorModel* actuators) noexcept {
  const double s = rate.norm();
  if (s == 0.0) return x;
  const double A = cap_scale(rate / s, m.max_bending_accel, m.max_length_accel, m.max_actuator_accel, actuators);
  if (!(A < kInf)) return x;
  const double a = A * dt;
  const double n = std::floor(s / a);
  return x + rate * (dt * (n - a * n * (n + 1.0) * 0.5 / s));
}

bool inside(const ConfigurationRate& x, const RobotModel& robot, const ActuatorModel* actuators) noexcept {
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = robot.segments[i];
    if (x.segment<2>(3 * i).norm() > l.theta_max + kLimitSlack) return false;
    if (x(3 * i + 2) < l.length_min - kLimitSlack || x(3 * i + 2) > l.length_max + kLimitSlack) return false;
  }
  if (actuators)
    for (int j = 0; j < actuators->count; ++j) {
      const Actuator& a = actuators->actuators[j];
      const double d = actuator_row(a).dot(x) - actuator_straight_length(a, robot);
      if (d < a.displacement_min - kLimitSlack || d > a.displacement_max + kLimitSlack) return false;
    }
  return true;
}

}  // namespace

double cap_scale(const ConfigurationRate& w, double bending, double length, double actuator,
                 const ActuatorModel* actuators) noexcept {
  double s = kInf;
  for (int i = 0; i < kNumSegments; ++i) {
    const double wb = w.segment<2>(3 * i).norm(), wl = std::abs(w(3 * i + 2));
    if (bending > 0.0 && wb > 0.0) s = std::min(s, bending / wb);
    if (length > 0.0 && wl > 0.0) s = std::min(s, length / wl);
  }
  if (actuator > 0.0 && actuators)
    for (int j = 0; j < actuators->count; ++j) {
      const double wa = std::abs(actuator_row(actuators->actuators[j]).dot(w));
      if (wa > 0.0) s = std::min(s, actuator / wa);
    }
  return s;
}

ConfigurationRate configuration_rate(const Configuration& from, const Configuration& to, double dt_s) noexcept {
  return (to_x(to) - to_x(from)) / dt_s;
}

MotionStep motion_step(const MotionState& from, const Configuration& goal, const ConfigurationRate& goal_rate,
                       double goal_ahead_s, const MotionLimits& m, double dt, const RobotModel& robot,
                       const ActuatorModel* actuators) noexcept {
  MotionStep out;
  const ConfigurationRate x = to_x(from.q), g = to_x(goal) + goal_ahead_s * goal_rate;
  const ConfigurationRate& v = from.rate;
  const ConfigurationRate& w = goal_rate;
  // In the frame that moves with the goal (at w; at rest w = 0): the
  // position relative to where the goal was a tick ago, and the rate.
  const ConfigurationRate p = x - g + dt * w;
  const double D = p.norm();
  const bool exact_goal = goal_ahead_s == 0.0;  // else g is not `goal` itself
  if (D == 0.0 && v.isZero(0.0) && w.isZero(0.0)) {
    out.state.q = exact_goal ? goal : from_x(g);
    out.at_goal = out.arrived = true;
    return out;
  }
  // The wanted rate: towards the goal at the speed that can still stop there
  // (relative to the goal), within the rate caps.
  ConfigurationRate wanted = w;
  bool lands = true;  // D = 0: moving on at w lands on the goal
  if (D > 0.0) {
    const ConfigurationRate u = -p / D;
    const double V = cap_scale(u, m.max_bending_rate, m.max_length_rate, m.max_actuator_rate, actuators);
    const double A = cap_scale(u, m.max_bending_accel, m.max_length_accel, m.max_actuator_accel, actuators);
    double speed = stopping_speed(D, A * dt, dt, &lands);
    if (speed > V) speed = V, lands = false;
    wanted += lands ? ConfigurationRate(-p / dt) : ConfigurationRate(u * speed);
  }
  if (const double sv = cap_scale(wanted, m.max_bending_rate, m.max_length_rate, m.max_actuator_rate, actuators); sv < 1.0)
    wanted *= sv, lands = false;
  // Towards it by at most the acceleration caps (the change scaled as a whole).
  const ConfigurationRate change = wanted - v;
  double mu = 1.0;
  if (!change.isZero(0.0))
    mu = std::min(1.0, dt * cap_scale(change, m.max_bending_accel, m.max_length_accel, m.max_actuator_accel, actuators));
  ConfigurationRate rate = mu == 1.0 ? wanted : ConfigurationRate(v + mu * change);
  // The last step lands on the goal. The greedy profile makes that step's
  // change of rate exactly the cap in exact arithmetic; rounding may scale
  // it by 1 - 1e-16..: the rate then stays within the cap and the position
  // is the goal (off by dt (1 - mu) |change|, below 1e-14).
  lands = lands && mu >= 1.0 - 1e-9;
  ConfigurationRate next = lands ? g : ConfigurationRate(x + dt * rate);
  const double s = v.norm();
  if (s > 0.0 &&
      (!inside(next, robot, actuators) || !inside(stopping_point(next, rate, m, dt, actuators), robot, actuators))) {
    // Brake along the present rate: the stopping point stays where it was.
    // (From rest the step is along u towards the goal, within the limits.)
    const double A = cap_scale(v / s, m.max_bending_accel, m.max_length_accel, m.max_actuator_accel, actuators);
    rate = v * (std::max(0.0, s - A * dt) / s);
    next = x + dt * rate;
    out.braking = true;
    lands = false;
  }
  out.state.q = lands && exact_goal ? goal : from_x(next);
  out.state.rate = rate;
  out.at_goal = lands;
  out.arrived = lands && rate.isZero(0.0);
  return out;
}

MotionStep motion_step(const MotionState& from, const Configuration& goal, const MotionLimits& m, double dt,
                       const RobotModel& robot, const ActuatorModel* actuators) noexcept {
  return motion_step(from, goal, ConfigurationRate::Zero(), 0.0, m, dt, robot, actuators);
}

}  // namespace pcc
