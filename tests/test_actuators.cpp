// The actuator map: the offset-line length formula against a numerically
// integrated offset curve from FK, the inverse (least squares) round trip, and
// the degenerate actuator sets.
#include <pcc/actuators.hpp>
#include <pcc/kinematics.hpp>

#include "test_support.hpp"

namespace pcc::test {
namespace {

// The length of the line at radius r, angle sigma in the cross-section of
// segments first..last, by a polyline through FK of partial segments (a
// segment cut at arc length s has the same curvature: theta s / L).
double integrated_length(const Configuration& q, int first, int last, const std::array<double, 3>& r,
                         const std::array<double, 3>& sigma, int steps = 4000) {
  Frame base;  // frame at the base of the current segment
  std::array<Frame, kNumSegments + 1> tips;
  forward_kinematics(q.data(), kNumSegments, tips.data());
  double total = 0.0;
  for (int i = first; i <= last; ++i) {
    base = tips[i];
    const Vec3 rho(r[i] * std::cos(sigma[i]), r[i] * std::sin(sigma[i]), 0.0);
    Vec3 prev = base.p + base.R * rho;
    for (int k = 1; k <= steps; ++k) {
      const double s = q[i].length * k / steps;
      const Frame f = segment_transform(SegmentParams{q[i].theta * s / q[i].length, q[i].phi, s});
      const Vec3 p = base.p + base.R * (f.p + f.R * rho);
      total += (p - prev).norm();
      prev = p;
    }
  }
  return total;
}

Configuration random_configuration(std::mt19937_64& g, double max_theta) {
  std::uniform_real_distribution<double> th(0.0, max_theta), ph(-M_PI, M_PI), len(0.08, 0.16);
  Configuration q;
  for (auto& s : q) s = SegmentParams{th(g), ph(g), len(g)};
  return q;
}

TEST(Actuators, OffsetLineLengthMatchesTheIntegratedCurve) {
  auto g = rng(40);
  std::uniform_real_distribution<double> rad(0.002, 0.02), ang(-M_PI, M_PI);
  const int n = std::max(20, cases() / 50);  // each case integrates 12 000 FK steps
  for (int k = 0; k < n; ++k) {
    const Configuration q = k == 0 ? Configuration{{{0, 0, 0.12}, {0, 0, 0.1}, {0, 0, 0.09}}}
                                   : random_configuration(g, k < 5 ? 1e-6 : 2.5);  // straight, near-straight, bent
    for (int last = 0; last < kNumSegments; ++last) {
      Actuator a;
      a.kind = ActuatorKind::kTendon;
      a.first_segment = 0;
      a.last_segment = last;
      for (int i = 0; i < kNumSegments; ++i) a.radius[i] = rad(g), a.angle[i] = ang(g);
      const double formula = actuator_length(a, q);
      const double integrated = integrated_length(q, 0, last, a.radius, a.angle);
      ASSERT_NEAR(formula, integrated, 1e-8) << "case " << k << ", tendon to segment " << last + 1;
    }
    // A chamber within the middle segment.
    Actuator c;
    c.kind = ActuatorKind::kChamber;
    c.first_segment = c.last_segment = 1;
    c.radius[1] = 0.015, c.angle[1] = 0.7;
    ASSERT_NEAR(actuator_length(c, q), integrated_length(q, 1, 1, c.radius, c.angle), 1e-8) << k;
    // And the row form, in the solver's coordinates, is the same number.
    Eigen::Matrix<double, 9, 1> x;
    for (int i = 0; i < kNumSegments; ++i) x.segment<3>(3 * i) << to_bending(q[i]).b, q[i].length;
    ASSERT_NEAR((actuator_row(c) * x)(0), actuator_length(c, q), 1e-15);
  }
}

// Three tendons per segment at 120 degrees, each set offset, routed from the base.
ActuatorModel tendons(double offset_rad = 0.7) {
  ActuatorModel m;
  for (int seg = 0; seg < kNumSegments; ++seg)
    for (int k = 0; k < 3; ++k) {
      Actuator& a = m.actuators[m.count++];
      a.first_segment = 0;
      a.last_segment = seg;
      for (int i = 0; i < kNumSegments; ++i) a.radius[i] = 0.01 - 0.002 * i, a.angle[i] = seg * offset_rad + k * 2.0 * M_PI / 3.0;
    }
  return m;
}

TEST(Actuators, InverseRecoversTheConfigurationExactly) {
  auto g = rng(41);
  const ActuatorModel m = tendons();
  RobotModel robot;
  for (auto& l : robot.segments) l = SegmentLimits{0.08, 0.16, 0.12, M_PI};
  for (int k = 0; k < cases(); ++k) {
    const Configuration q = random_configuration(g, k < 10 ? 1e-7 : 2.5);
    ActuatorValues v;
    actuator_forward(m, robot, q, &v);
    ASSERT_EQ(v.count, 9);
    const ActuatorInverse inv = actuator_inverse(m, std::vector<double>(v.length.begin(), v.length.begin() + 9));
    ASSERT_EQ(inv.status, ActuatorInverseStatus::kOk) << k;
    EXPECT_LE(inv.residual_m, 1e-14);
    for (int i = 0; i < kNumSegments; ++i) {
      ASSERT_LE((to_bending(inv.configuration[i]).b - to_bending(q[i]).b).norm(), 1e-9) << k;
      ASSERT_NEAR(inv.configuration[i].length, q[i].length, 1e-12) << k;
    }
    EXPECT_NEAR(v.displacement[0], v.length[0] - 0.12, 1e-15);  // against the straight robot at nominal lengths
  }
  // Measurement noise shows in the residual.
  ActuatorValues v;
  actuator_forward(m, robot, random_configuration(g, 1.0), &v);
  std::vector<double> noisy(v.length.begin(), v.length.begin() + 9);
  noisy.push_back(noisy[0] + 1e-4);  // a tenth tendon would disagree: here, a repeated one off by 0.1 mm
  ActuatorModel m10 = m;
  m10.actuators[m10.count++] = m.actuators[0];
  EXPECT_GT(actuator_inverse(m10, noisy).residual_m, 1e-5);
}

TEST(Actuators, DegenerateSetsAreReported) {
  ActuatorModel few = tendons();
  few.count = 8;
  EXPECT_EQ(actuator_inverse(few, std::vector<double>(8, 0.1)).status, ActuatorInverseStatus::kTooFew);
  EXPECT_EQ(actuator_inverse(tendons(), std::vector<double>(5, 0.1)).status, ActuatorInverseStatus::kTooFew);
  ActuatorModel collinear = tendons();
  for (int j = 0; j < collinear.count; ++j)
    for (int i = 0; i < kNumSegments; ++i) collinear.actuators[j].angle[i] = (j % 2) * M_PI;  // 0 and 180 degrees only
  EXPECT_EQ(actuator_inverse(collinear, std::vector<double>(9, 0.1)).status, ActuatorInverseStatus::kDegenerate);
  ActuatorModel chambers;  // three chambers in each of segments 1 and 2, none in 3
  for (int seg = 0; seg < 2; ++seg)
    for (int k = 0; k < 5; ++k) {
      Actuator& a = chambers.actuators[chambers.count++];
      a.kind = ActuatorKind::kChamber;
      a.first_segment = a.last_segment = seg;
      a.radius[seg] = 0.01, a.angle[seg] = k * 2.0 * M_PI / 5.0;
    }
  EXPECT_EQ(actuator_inverse(chambers, std::vector<double>(10, 0.1)).status, ActuatorInverseStatus::kDegenerate);
}

// One definition of "within the actuator limits" (daemon guard, CLI): a
// displacement may pass a limit by the rounding slack, not by more.
TEST(Actuators, TheFirstActuatorBeyondItsLimitsIsNamedPastTheSlackOnly) {
  ActuatorModel m = tendons();
  for (int j = 0; j < m.count; ++j) m.actuators[j].displacement_min = -0.01, m.actuators[j].displacement_max = 0.01;
  ActuatorValues v;
  v.count = m.count;
  EXPECT_EQ(first_actuator_beyond_limits(m, v), -1);
  v.displacement[4] = 0.01 + 0.5 * kActuatorLimitSlack_m;
  v.displacement[7] = -0.01 - 0.5 * kActuatorLimitSlack_m;
  EXPECT_EQ(first_actuator_beyond_limits(m, v), -1);
  v.displacement[7] = -0.01 - 2.0 * kActuatorLimitSlack_m;
  EXPECT_EQ(first_actuator_beyond_limits(m, v), 7);
  v.displacement[4] = 0.01 + 2.0 * kActuatorLimitSlack_m;
  EXPECT_EQ(first_actuator_beyond_limits(m, v), 4);
}

}  // namespace
}  // namespace pcc::test
