// The acceleration-limited motion step (pcc::motion_step): caps tick by tick,
// inside the limits, the trapezoid of the line from rest, the goal exactly.
#include <pcc/config.hpp>
#include <pcc/jacobian.hpp>
#include <pcc/motion.hpp>

#include <gtest/gtest.h>

#include "solver_support.hpp"

using namespace pcc;
using namespace pcc::test;

namespace {

constexpr double kDt = 1e-3;
constexpr double kSlack = 1e-12;  // relative, on every cap

ConfigurationRate x_of(const Configuration& q) { return to_bending_vector(q); }

/// Every cap of one kind on a rate (or a change of rate / dt), written out
/// again here rather than through cap_scale.
::testing::AssertionResult within(const ConfigurationRate& w, double bending, double length, double actuator,
                                  const ActuatorModel* act, const char* what) {
  for (int i = 0; i < kNumSegments; ++i) {
    const double b = w.segment<2>(3 * i).norm(), l = std::abs(w(3 * i + 2));
    if (bending > 0 && b > bending * (1 + kSlack))
      return ::testing::AssertionFailure() << what << ": segment " << i + 1 << " bending " << b << " > " << bending;
    if (length > 0 && l > length * (1 + kSlack))
      return ::testing::AssertionFailure() << what << ": segment " << i + 1 << " length " << l << " > " << length;
  }
  if (act && actuator > 0)
    for (int j = 0; j < act->count; ++j) {
      const double a = std::abs(actuator_row(act->actuators[j]).dot(w));
      if (a > actuator * (1 + kSlack))
        return ::testing::AssertionFailure() << what << ": actuator " << j << " " << a << " > " << actuator;
    }
  return ::testing::AssertionSuccess();
}

bool actuators_within(const Config& c, const Configuration& q, double slack = 1e-12) {
  ActuatorValues v;
  actuator_forward(c.actuators, c.robot, q, &v);
  for (int j = 0; j < v.count; ++j) {
    const Actuator& a = c.actuators.actuators[j];
    if (v.displacement[j] < a.displacement_min - slack || v.displacement[j] > a.displacement_max + slack) return false;
  }
  return true;
}

Configuration random_within(std::mt19937_64& g, const Config& c, double theta_fraction = 1.0) {
  for (;;) {
    const Configuration q = random_configuration(g, c.robot, theta_fraction);
    if (actuators_within(c, q)) return q;
  }
}

MotionLimits random_limits(std::mt19937_64& g, bool actuators) {
  MotionLimits m;
  m.max_bending_rate = uniform(g, 0, 1) < 0.2 ? 0.0 : uniform(g, 0.5, 10);
  m.max_length_rate = uniform(g, 0, 1) < 0.2 ? 0.0 : uniform(g, 0.01, 0.2);
  m.max_bending_accel = uniform(g, 5, 200);
  m.max_length_accel = uniform(g, 0, 1) < 0.2 ? 0.0 : uniform(g, 0.1, 5);
  if (actuators) {
    m.max_actuator_rate = uniform(g, 0, 1) < 0.3 ? 0.0 : uniform(g, 0.01, 0.2);
    m.max_actuator_accel = uniform(g, 0, 1) < 0.3 ? 0.0 : uniform(g, 0.1, 5);
  }
  return m;
}

/// Runs the motion from `s` for a tick towards goal and checks that tick.
struct Checker {
  const Config& c;
  const MotionLimits& m;
  const ActuatorModel* act;
  ::testing::AssertionResult step(MotionState* s, const Configuration& goal, MotionStep* out) {
    return step(s, goal, ConfigurationRate::Zero(), out);
  }
  ::testing::AssertionResult step(MotionState* s, const Configuration& goal, const ConfigurationRate& goal_rate,
                                  MotionStep* out) {
    const MotionStep st = motion_step(*s, goal, goal_rate, 0.0, m, kDt, c.robot, act);
    const ConfigurationRate dv = (st.state.rate - s->rate) / kDt;
    if (auto r = within(st.state.rate, m.max_bending_rate, m.max_length_rate, m.max_actuator_rate, act, "rate"); !r)
      return r;
    if (auto r = within(dv, m.max_bending_accel, m.max_length_accel, m.max_actuator_accel, act, "acceleration"); !r)
      return r;
    // The published rate is the tick's step (the velocity feed-forward).
    const ConfigurationRate moved = (x_of(st.state.q) - x_of(s->q)) / kDt;
    if ((moved - st.state.rate).norm() > 1e-9 * (1 + st.state.rate.norm()))
      return ::testing::AssertionFailure() << "rate " << st.state.rate.transpose() << " but moved " << moved.transpose();
    if (!within_limits(c.robot, st.state.q, 1e-11) || !actuators_within(c, st.state.q, 1e-11))
      return ::testing::AssertionFailure() << "left the limits";
    *s = st.state;
    *out = st;
    return ::testing::AssertionSuccess();
  }
};

/// The continuous time-optimal rest-to-rest time of a line of length D at
/// speed V and acceleration A (the trapezoid, or the triangle).
double trapezoid_s(double D, double V, double A) {
  if (!(V < std::numeric_limits<double>::infinity()) || D <= V * V / A) return 2.0 * std::sqrt(D / A);
  return D / V + V / A;
}

}  // namespace

// From rest to rest: the straight line in (b, L), the caps every tick, the
// goal bit for bit, and the duration of the trapezoid of that line within a tick.
TEST(MotionStep, FromRestItIsTheTrapezoidOfTheLine) {
  for (const char* file : {"default.yaml", "tendon.yaml"}) {
    const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/" + file);
    const ActuatorModel* act = c.actuators.count ? &c.actuators : nullptr;
    auto g = rng(701);
    for (int k = 0; k < cases() / 10; ++k) {
      const Configuration a = random_within(g, c), b = random_within(g, c);
      const MotionLimits m = random_limits(g, act != nullptr);
      Checker ck{c, m, act};
      MotionState s{a, ConfigurationRate::Zero()};
      const ConfigurationRate xa = x_of(a), xb = x_of(b), u = (xb - xa).normalized();
      MotionStep st;
      int ticks = 0;
      for (; ticks < 200000; ++ticks) {
        ASSERT_TRUE(ck.step(&s, b, &st)) << file << " case " << k << " tick " << ticks;
        ASSERT_FALSE(st.braking) << k;
        const ConfigurationRate off = (x_of(s.q) - xa) - u * u.dot(x_of(s.q) - xa);
        ASSERT_LE(off.norm(), 1e-12) << "off the line, case " << k;
        if (st.arrived) break;
      }
      ASSERT_TRUE(st.arrived) << k;
      for (int i = 0; i < kNumSegments; ++i) {
        EXPECT_EQ(s.q[i].theta, b[i].theta);
        EXPECT_EQ(s.q[i].phi, b[i].phi);
        EXPECT_EQ(s.q[i].length, b[i].length);
      }
      // ticks counts the steps after the one that landed: the last one brings
      // the rate to 0 and does not move.
      const double V = cap_scale(u, m.max_bending_rate, m.max_length_rate, m.max_actuator_rate, act);
      const double A = cap_scale(u, m.max_bending_accel, m.max_length_accel, m.max_actuator_accel, act);
      const double T = trapezoid_s((xb - xa).norm(), V, A);
      EXPECT_NEAR(ticks * kDt, T, kDt * (1 + 1e-9)) << file << " case " << k << " V " << V << " A " << A;
    }
  }
}

// A new goal at any time, including every tick between two far goals: the
// caps every tick, inside the limits, and the last goal is reached exactly.
TEST(MotionStep, RetargetingWhileMovingKeepsEveryCapAndEndsOnTheLastGoal) {
  for (const char* file : {"default.yaml", "tendon.yaml"}) {
    const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/" + file);
    const ActuatorModel* act = c.actuators.count ? &c.actuators : nullptr;
    auto g = rng(702);
    int braked = 0;
    for (int k = 0; k < cases() / 20; ++k) {
      const MotionLimits m = random_limits(g, act != nullptr);
      Checker ck{c, m, act};
      MotionState s{random_within(g, c), ConfigurationRate::Zero()};
      // Goals near the limits as often as not: where leaving them is possible.
      const Configuration p = random_within(g, c, k % 2 ? 1.0 : 0.3), q = random_within(g, c, 1.0);
      const bool alternate = k % 3 == 0;
      MotionStep st;
      Configuration goal = p;
      const int switches = alternate ? 600 : 12;
      for (int n = 0, tick = 0; n < switches; ++n) {
        goal = alternate ? (n % 2 ? q : p) : random_within(g, c, uniform(g, 0.2, 1.0));
        const int hold = alternate ? 1 : static_cast<int>(uniform(g, 1, 400));
        for (int t = 0; t < hold; ++t, ++tick) {
          ASSERT_TRUE(ck.step(&s, goal, &st)) << file << " case " << k << " tick " << tick;
          braked += st.braking;
        }
      }
      int ticks = 0;
      for (; ticks < 400000 && !st.arrived; ++ticks) ASSERT_TRUE(ck.step(&s, goal, &st)) << k;
      ASSERT_TRUE(st.arrived) << file << " case " << k << " never arrived";
      for (int i = 0; i < kNumSegments; ++i) {
        EXPECT_EQ(s.q[i].theta, goal[i].theta);
        EXPECT_EQ(s.q[i].phi, goal[i].phi);
        EXPECT_EQ(s.q[i].length, goal[i].length);
      }
    }
    std::printf("%s: braked on %d ticks to stay inside the limits\n", file, braked);
  }
}

// Moving already along the line to the goal (a stream of targets on a line):
// no braking, the same exact landing.
TEST(MotionStep, AGoalAheadOnTheLineIsFollowedWithoutStopping) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  auto g = rng(703);
  for (int k = 0; k < cases() / 20; ++k) {
    const Configuration a = random_within(g, c), b = random_within(g, c);
    MotionLimits m;
    m.max_bending_rate = 2.0;
    m.max_length_rate = 0.05;
    m.max_bending_accel = 20.0;
    m.max_length_accel = 0.5;
    Checker ck{c, m, nullptr};
    const ConfigurationRate xa = x_of(a), xb = x_of(b);
    MotionState s{a, ConfigurationRate::Zero()};
    MotionStep st;
    int tick = 0;
    double slowest = std::numeric_limits<double>::infinity();
    // Intermediate goals along the line, each a little farther, every tick.
    for (; tick < 100000 && !st.arrived; ++tick) {
      const double f = std::min(1.0, (tick + 1) * 2e-3);
      Configuration goal = b;
      if (f < 1.0) {
        ConfigurationRate xg = xa + f * (xb - xa);
        for (int i = 0; i < kNumSegments; ++i) goal[i] = from_bending(BendingCoords{xg.segment<2>(3 * i), xg(3 * i + 2)});
      }
      ASSERT_TRUE(ck.step(&s, goal, &st)) << k << " tick " << tick;
      ASSERT_FALSE(st.braking);
      if (tick > 50 && f < 0.9) slowest = std::min(slowest, s.rate.norm());
    }
    ASSERT_TRUE(st.arrived) << k;
    EXPECT_GT(slowest, 0.0) << "case " << k << ": stopped on the way";
  }
}

TEST(MotionStep, AtTheGoalAtRestItArrivesAtOnce) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  MotionLimits m;
  m.max_bending_accel = 10;
  const MotionStep st = motion_step(MotionState{c.robot.initial, ConfigurationRate::Zero()}, c.robot.initial, m, kDt, c.robot);
  EXPECT_TRUE(st.arrived);
  EXPECT_TRUE(st.state.rate.isZero(0.0));
}

// A stream of goals that advance (a path within the caps), with the goal
// rate taken from the last two goals, as pcc-ikd does: after the start every
// tick lands on its goal exactly, and the caps hold; when the stream stops
// the arm comes back to the last goal, exactly, within the caps.
TEST(MotionStep, AStreamWithinTheCapsIsFollowedExactly) {
  const Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
  const ActuatorModel* act = &c.actuators;
  MotionLimits m = c.daemon.motion;
  auto g = rng(704);
  for (int k = 0; k < std::max(3, cases() / 200); ++k) {
    Checker ck{c, m, act};
    // A circle of the first segment's bending vector and a slow length wave.
    const double radius = uniform(g, 0.1, 0.5), omega = uniform(g, 1.0, 6.0);  // [rad], [rad/s]: speed <= 3 rad/s
    auto path = [&](int tick) {
      Configuration q = c.robot.initial;
      const double t = tick * kDt;
      q[0] = from_bending(BendingCoords{Vec2(radius * std::cos(omega * t), radius * std::sin(omega * t)),
                                        c.robot.initial[0].length + 0.002 * std::sin(omega * t)});
      return q;
    };
    MotionState s{path(0), ConfigurationRate::Zero()};
    MotionStep st;
    int on_goal = 0, ticks = 2000;
    Configuration last = path(0);
    for (int tick = 1; tick <= ticks; ++tick) {
      const Configuration goal = path(tick);
      const ConfigurationRate goal_rate = configuration_rate(last, goal, kDt);
      last = goal;
      ASSERT_TRUE(ck.step(&s, goal, goal_rate, &st)) << k << " tick " << tick;
      if (tick > 500) on_goal += st.at_goal;
    }
    EXPECT_EQ(on_goal, ticks - 500) << "case " << k << ": radius " << radius << ", omega " << omega;
    int tail = 0;
    for (; tail < 100000 && !st.arrived; ++tail) ASSERT_TRUE(ck.step(&s, last, ConfigurationRate::Zero(), &st));
    ASSERT_TRUE(st.arrived);
    for (int i = 0; i < kNumSegments; ++i) EXPECT_EQ(s.q[i].length, last[i].length);
  }
}
