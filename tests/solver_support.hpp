// Helpers for solver tests: the default robot, random configurations within
// limits, and targets from FK.
#pragma once

#include <pcc/config.hpp>
#include <pcc/solver.hpp>

#include "test_support.hpp"

namespace pcc::test {

/// The bundled robot (config/default.yaml), the one the daemon runs by default.
inline RobotModel default_model() {
  static const RobotModel m = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml").robot;
  return m;
}

/// Random configuration inside the limits, theta up to theta_fraction * theta_max.
inline Configuration random_configuration(std::mt19937_64& g, const RobotModel& m, double theta_fraction = 0.6) {
  Configuration q;
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = m.segments[i];
    q[i] = SegmentParams{uniform(g, 0, theta_fraction * l.theta_max), wrap_to_pi(uniform(g, -M_PI, M_PI)),
                         uniform(g, l.length_min, l.length_max)};
  }
  return q;
}

/// q moved by a random step of at most db [rad] in each bending vector and dl [m]
/// in each length, kept inside the limits.
inline Configuration nearby(std::mt19937_64& g, const RobotModel& m, const Configuration& q, double db, double dl) {
  Configuration out;
  for (int i = 0; i < kNumSegments; ++i) {
    const SegmentLimits& l = m.segments[i];
    BendingCoords c = to_bending(q[i]);
    c.b += Vec2(uniform(g, -db, db), uniform(g, -db, db));
    if (c.b.norm() > l.theta_max) c.b *= l.theta_max / c.b.norm();
    c.length = std::clamp(c.length + uniform(g, -dl, dl), l.length_min, l.length_max);
    out[i] = from_bending(c);
  }
  return out;
}

inline TargetPose target_of(const Configuration& q) {
  const auto f = forward_kinematics(q);
  TargetPose t;
  t.p_BT = f[3].p;
  t.q_BT = Eigen::Quaterniond(f[3].R);
  return t;
}

/// Independent acceptance check of an answer: FK of the published parameters.
inline ::testing::AssertionResult reaches(const Configuration& q, const TargetPose& t, double tol = 1e-9) {
  const auto f = forward_kinematics(q);
  const double ep = (f[3].p - t.p_BT).norm();
  const double eR = orientation_distance(f[3].R, t.q_BT.normalized().toRotationMatrix());
  if (ep <= tol && eR <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "FK misses the target by " << ep << " m, " << eR << " rad";
}

/// Largest change of a bending vector [rad] or of a length relative to nominal.
inline double step_size(const RobotModel& m, const Configuration& a, const Configuration& b) {
  double s = 0.0;
  for (int i = 0; i < kNumSegments; ++i) {
    s = std::max(s, (to_bending(a[i]).b - to_bending(b[i]).b).norm());
    s = std::max(s, std::abs(a[i].length - b[i].length) / m.segments[i].length_nominal);
  }
  return s;
}

}  // namespace pcc::test
