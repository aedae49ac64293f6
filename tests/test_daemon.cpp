// pcc-ikd's tick logic in process over memq://: holding, tracking, latest-wins,
// bad input, garbage payloads, staleness, and the heartbeat.
#include "daemon_support.hpp"

namespace pcc::test {
namespace {

const char* kUrl = "memq://";

TEST(Daemon, HoldsTheInitialConfigurationBeforeAnyTarget) {
  Harness h(kUrl);
  const configuration_t& c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::NO_TARGET));
  EXPECT_EQ(c.target_seq, -1);
  EXPECT_EQ(c.target_utime, -1);
  EXPECT_EQ(c.tick, 1);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(c.theta[i], h.cfg.robot.initial[i].theta);
    EXPECT_EQ(c.length[i], h.cfg.robot.initial[i].length);
  }
  ASSERT_EQ(h.rec.configs.size(), 1u);  // published every tick, also while holding
  h.tick();
  EXPECT_EQ(h.rec.configs.size(), 2u);
}

TEST(Daemon, TracksATrajectoryExactly) {
  Harness h(kUrl);
  const RobotModel& m = h.cfg.robot;
  Configuration prev = m.initial;
  for (int k = 1; k <= 300; ++k) {
    const double t = k / 300.0;
    const Configuration gen{{{0.6 * t, 0.3, 0.12 + 0.02 * t}, {0.4 * t, 2.0, 0.12}, {0.5 * t, -1.5, 0.09 - 0.01 * t}}};
    const TargetPose target = target_of(gen);
    h.send(target, k);
    h.pump();
    const configuration_t& c = h.tick();
    ASSERT_EQ(int(c.status), int(configuration_t::OK)) << k;
    ASSERT_EQ(c.target_seq, k);
    ASSERT_GT(c.target_receive_utime, 0);
    ASSERT_GT(c.solve_ns, 0);
    const Configuration q = configuration_of(c);
    ASSERT_TRUE(reaches(q, target)) << k;
    ASSERT_LT(step_size(m, q, prev), 0.05) << k;
    ASSERT_LE(c.position_error, 1e-9);
    prev = q;
  }
  EXPECT_EQ(h.daemon->targets_received(), 300);
}

TEST(Daemon, TheLatestTargetWins) {
  Harness h(kUrl);
  std::mt19937_64 g(5);
  const Configuration home = h.cfg.robot.initial;
  TargetPose last;
  for (int k = 0; k < 200; ++k) {
    last = target_of(nearby(g, h.cfg.robot, home, 0.05, 0.005));
    h.send(last, 1000 + k);
  }
  h.pump();
  const configuration_t& c = h.tick();
  EXPECT_EQ(c.target_seq, 1199);
  EXPECT_EQ(int(c.status), int(configuration_t::OK));
  EXPECT_TRUE(reaches(configuration_of(c), last));
  EXPECT_EQ(h.daemon->targets_received(), 200);
}

TEST(Daemon, InvalidAndUnreachableTargetsHoldAndSayWhy) {
  Harness h(kUrl);
  std::mt19937_64 g(6);
  const TargetPose good = target_of(nearby(g, h.cfg.robot, h.cfg.robot.initial, 0.05, 0.005));
  h.send(good, 1);
  h.pump();
  const Configuration held = configuration_of(h.tick());
  TargetPose bad = good;
  bad.q_BT.coeffs().setZero();
  h.send(bad, 2);
  h.pump();
  configuration_t c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::INVALID_TARGET));
  EXPECT_EQ(c.target_seq, 2);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.length[i], held[i].length);
  TargetPose nan = good;
  nan.p_BT.x() = NAN;
  h.send(nan, 3);
  h.pump();
  EXPECT_EQ(int(h.tick().status), int(configuration_t::INVALID_TARGET));
  TargetPose far = good;
  far.p_BT = Vec3(0, 0, 3.0);
  h.send(far, 4);
  h.pump();
  c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::UNREACHABLE));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.length[i], held[i].length);
  EXPECT_EQ(h.daemon->counters().targets_rejected, 2);
  EXPECT_EQ(h.daemon->counters().targets_unreachable, 1);
  // The heartbeat carries the counts and the last error.
  h.tick(monotonic_ns() + 1000000000LL);
  ASSERT_FALSE(h.rec.statuses.empty());
  const status_t& s = h.rec.statuses.back();
  EXPECT_EQ(s.targets_received, 4);
  EXPECT_EQ(s.targets_rejected, 2);
  EXPECT_EQ(s.targets_unreachable, 1);
  EXPECT_NE(s.last_error.find("maximum reach"), std::string::npos) << s.last_error;
  // And a good target after all that is solved again.
  h.send(good, 5);
  h.pump();
  EXPECT_EQ(int(h.tick().status), int(configuration_t::OK));
}

TEST(Daemon, GarbagePayloadsAreCountedAndIgnored) {
  Harness h(kUrl);
  const char junk[] = "definitely not a target_pose_t";
  h.lcm.publish(h.cfg.daemon.channel_target, junk, sizeof junk);
  std::vector<std::uint8_t> wrong_type(pcc::status_t().getEncodedSize());
  pcc::status_t st;
  st.encode(wrong_type.data(), 0, static_cast<int>(wrong_type.size()));
  h.lcm.publish(h.cfg.daemon.channel_target, wrong_type.data(), static_cast<unsigned>(wrong_type.size()));
  h.lcm.publish(h.cfg.daemon.channel_target, junk, 0);
  h.pump();
  const configuration_t& c = h.tick();
  EXPECT_EQ(h.daemon->decode_failures(), 3);
  EXPECT_EQ(h.daemon->targets_received(), 0);
  EXPECT_EQ(int(c.status), int(configuration_t::NO_TARGET));
}

TEST(Daemon, StaleTargetsAreHeld) {
  Harness h(kUrl);
  std::mt19937_64 g(7);
  const TargetPose t = target_of(nearby(g, h.cfg.robot, h.cfg.robot.initial, 0.05, 0.005));
  // Stamped 1 s ago by the sender: stale on arrival.
  h.send(t, 1, wall_utime() - 1000000);
  h.pump();
  configuration_t c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::STALE_TARGET));
  EXPECT_EQ(c.target_seq, 1);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(c.length[i], h.cfg.robot.initial[i].length);
  // Fresh, then the stream stops: stale once the timeout has passed.
  h.send(t, 2);
  h.pump();
  EXPECT_EQ(int(h.tick().status), int(configuration_t::OK));
  const std::int64_t later = monotonic_ns() + static_cast<std::int64_t>(h.cfg.daemon.target_timeout_s * 1e9) + 1000000;
  c = h.tick(later);
  EXPECT_EQ(int(c.status), int(configuration_t::STALE_TARGET));
  EXPECT_EQ(c.target_seq, 2);
  EXPECT_TRUE(reaches(configuration_of(c), t));  // still holding the last answer
}

TEST(Daemon, HeartbeatAtTheStatusRate) {
  Harness h(kUrl);
  const std::int64_t t0 = monotonic_ns();
  const std::int64_t period = static_cast<std::int64_t>(1e9 / h.cfg.daemon.rate_hz);
  for (int k = 0; k < 1000; ++k) h.daemon->tick(t0 + k * period, 1000 * (k % 7));  // 1 s of ticks, 0-6 us late
  h.pump();
  EXPECT_EQ(h.rec.configs.size(), 1000u);
  ASSERT_GE(h.rec.statuses.size(), 9u);
  ASSERT_LE(h.rec.statuses.size(), 10u);
  const status_t& s = h.rec.statuses.back();
  EXPECT_NEAR(s.rate_hz, 1000.0, 1.0);
  EXPECT_LE(s.jitter_max_us, 6.0 + 1e-9);
  EXPECT_GE(s.jitter_p99_us, 5.0);
  EXPECT_GE(s.ticks, 900);
}

}  // namespace
}  // namespace pcc::test
