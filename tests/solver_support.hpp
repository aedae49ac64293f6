// Helpers for solver tests: the default robot, random configurations within
// limits, and targets from FK.
#pragma once

#include <cstdio>
#include <string>

#include <pcc/config.hpp>
#include <pcc/solver.hpp>
#include <pcc/three_segment.hpp>
#include <pcc/two_segment.hpp>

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

/// q as a C++ initialiser with every digit, "{{{theta, phi, length}, ...}}",
/// so that a failing random case can be pasted into a test.
inline std::string literal(const Configuration& q) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "{{{%.17g, %.17g, %.17g}, {%.17g, %.17g, %.17g}, {%.17g, %.17g, %.17g}}}", q[0].theta,
                q[0].phi, q[0].length, q[1].theta, q[1].phi, q[1].length, q[2].theta, q[2].phi, q[2].length);
  return buf;
}

inline TargetPose target_of(const Configuration& q) {
  const auto f = forward_kinematics(q);
  TargetPose t;
  t.p_BT = f[3].p;
  t.q_BT = Eigen::Quaterniond(f[3].R);
  return t;
}

/// A target as the FK of `generator`, solved from `previous`.
struct GeneratedCase {
  Configuration generator, previous;
};

/// bench/robots/half_turns.yaml, seed 80 of the false-refusal study (target
/// 17365): segments 2 and 3 exactly on theta_max closing a loop, from a far
/// previous configuration; answered by the fallbacks within the shipped cap.
inline const GeneratedCase kHalfTurnsLoopOnThetaMax = {
    {{{2.4486821620002068, -0.44362827999935739, 0.1},
      {3.1415899999999999, 1.5049534465080727, 0.1},
      {3.1415899999999999, 1.4926500042108701, 0.1}}},
    {{{2.8816255680469967, 0.017448571191334583, 0.1},
      {1.4230377954642563, -0.59641566239875043, 0.1},
      {1.9494121047882769, -2.4526467900858719, 0.1}}}};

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

/// An independent, slow global search for the least J over the exact family
/// (the test's reference, not the solver's code path): a fine grid of
/// (theta_1, phi_1, u) through the public closed form of Eqs. (43)-(46), with
/// tip 2 placed by u either as the chord-scaled tau around the arc between
/// frame 1 and the goal or as the angle along the whole tip circle (Eq. (42),
/// tip_circle_point), then a pattern search from the best grid members on
/// the same exact family. Every point it scores is exact by construction
/// (checked) and within the limits. Returns INFINITY when it finds no such
/// point.
inline double fine_family_search(const Solver& solver, const TargetPose& t, const Configuration& prev,
                                 int n_theta = 24, int n_phi = 48, int n_tau = 24, Configuration* best_q = nullptr) {
  const RobotModel& m = solver.model();
  const Frame goal{t.q_BT.normalized().toRotationMatrix(), t.p_BT};
  auto J_of = [&](double th, double ph, double u, bool circle, Configuration* q) -> double {
    if (th < 0.0 || th > m.segments[0].theta_max) return INFINITY;
    ThreeSegmentSolution cf;
    if (circle) {
      Frame f1;
      if (three_segment_first_frame(Frame{}, goal, th, ph, &f1) != GeometryStatus::kOk) return INFINITY;
      const TipCircle c = tip_circle(f1, goal);
      if (c.status != GeometryStatus::kOk) return INFINITY;
      cf = three_segment_from_tips(Frame{}, goal, f1.p, tip_circle_point(c, f1.p, u));
    } else {
      cf = three_segment_from_theta_phi_tau(Frame{}, goal, th, ph, u);
    }
    if (cf.status != GeometryStatus::kOk || !(cf.position_residual <= 1e-9) || !(cf.orientation_residual <= 1e-9))
      return INFINITY;
    Configuration c{cf.segments[0], cf.segments[1], cf.segments[2]};
    if (!within_limits(m, c, 0.0)) return INFINITY;
    ActuatorValues v;
    actuator_forward(solver.actuators(), m, c, &v);
    for (int j = 0; j < v.count; ++j)
      if (v.displacement[j] < solver.actuators().actuators[j].displacement_min ||
          v.displacement[j] > solver.actuators().actuators[j].displacement_max)
        return INFINITY;
    if (q) *q = c;
    return solver.cost(c, prev);
  };
  struct P { double J, th, ph, u; bool circle; };
  std::vector<P> grid;
  for (int a = 0; a < n_theta; ++a)
    for (int b = 0; b < n_phi; ++b)
      for (int c = 0; c < 2 * n_tau; ++c) {
        const bool circle = c >= n_tau;
        const double th = (a + 0.5) / n_theta * m.segments[0].theta_max, ph = -M_PI + 2 * M_PI * b / n_phi,
                     u = circle ? 2 * M_PI * (c - n_tau + 0.5) / n_tau : -0.25 + 1.5 * (c + 0.5) / n_tau;
        const double J = J_of(th, ph, u, circle, nullptr);
        if (std::isfinite(J)) grid.push_back({J, th, ph, u, circle});
      }
  std::sort(grid.begin(), grid.end(), [](const P& x, const P& y) { return x.J < y.J; });
  double best = INFINITY;
  for (std::size_t k = 0; k < std::min<std::size_t>(grid.size(), 6); ++k) {
    P p = grid[k];
    double h[3] = {0.5 * m.segments[0].theta_max / n_theta, M_PI / n_phi, (p.circle ? M_PI : 0.75) / n_tau};
    for (int round = 0; round < 60; ++round) {
      bool improved = false;
      for (int d = 0; d < 3; ++d)
        for (int sgn : {-1, 1}) {
          P q = p;
          (d == 0 ? q.th : d == 1 ? q.ph : q.u) += sgn * h[d];
          q.J = J_of(q.th, q.ph, q.u, q.circle, nullptr);
          if (q.J < p.J) p = q, improved = true;
        }
      if (!improved)
        for (double& x : h) x *= 0.5;
    }
    if (p.J < best) {
      best = p.J;
      if (best_q) J_of(p.th, p.ph, p.u, p.circle, best_q);
    }
  }
  return best;
}

}  // namespace pcc::test
