// pcc-ikd's tick logic in process over memq://: holding, tracking, latest-wins,
// bad input, garbage payloads, staleness, and the heartbeat.
#include <chrono>
#include <thread>
#include <limits>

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
  EXPECT_EQ(int(c.status), int(configuration_t::OUT_OF_REACH));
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
  // A real target with bytes after it (issue #18): not a target either.
  TargetPose t;
  t.p_BT = Vec3(0.05, 0.0, 0.3);
  std::vector<std::uint8_t> trailing = encode_target(t, 1, wall_utime());
  trailing.push_back(0x42);
  h.lcm.publish(h.cfg.daemon.channel_target, trailing.data(), static_cast<unsigned>(trailing.size()));
  h.pump();
  const configuration_t& c = h.tick();
  EXPECT_EQ(h.daemon->decode_failures(), 4);
  EXPECT_EQ(h.daemon->targets_received(), 0);
  EXPECT_EQ(int(c.status), int(configuration_t::NO_TARGET));
}

// Staleness by the sender's stamp is judged against the sender's estimated
// clock offset, so a constant offset (a log recorded yesterday and played with
// lcm-logplayer, another machine's clock) is not stale, and a message delayed
// in transit is.
TEST(Daemon, AConstantClockOffsetIsNotStaleADelayedMessageIs) {
  Harness h(kUrl);
  std::mt19937_64 g(7);
  const std::int64_t yesterday_us = 86400LL * 1000000;
  Configuration q = h.cfg.robot.initial;
  for (int k = 1; k <= 50; ++k) {
    q = nearby(g, h.cfg.robot, q, 0.01, 0.001);
    h.send(target_of(q), k, wall_utime() - yesterday_us);  // every stamp a day old
    h.pump();
    const configuration_t& c = h.tick();
    ASSERT_EQ(int(c.status), int(configuration_t::OK)) << k;
    EXPECT_EQ(c.position_error <= 1e-9, true);
  }
  // One more from the same sender, held up in transit for 1 s beyond the offset: stale.
  const TargetPose late = target_of(nearby(g, h.cfg.robot, q, 0.01, 0.001));
  h.send(late, 51, wall_utime() - yesterday_us - 1000000);
  h.pump();
  configuration_t c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::STALE_TARGET));
  EXPECT_EQ(c.target_seq, 51);
  EXPECT_EQ(c.solve_ns, 0);             // no solve ran on this tick
  EXPECT_EQ(c.solve_start_utime, -1);
  EXPECT_TRUE(reaches(configuration_of(c), target_of(q)));  // holding the last answer
  EXPECT_GT(c.position_error, 0.0);     // ... which is this far from the stale target
  // Fresh again, then the stream stops: stale by arrival age once the timeout has passed.
  h.send(target_of(q), 52, wall_utime() - yesterday_us);
  h.pump();
  EXPECT_EQ(int(h.tick().status), int(configuration_t::OK));
  const std::int64_t later = monotonic_ns() + static_cast<std::int64_t>(h.cfg.daemon.target_timeout_s * 1e9) + 1000000;
  c = h.tick(later);
  EXPECT_EQ(int(c.status), int(configuration_t::STALE_TARGET));
  EXPECT_EQ(c.target_seq, 52);
  EXPECT_TRUE(reaches(configuration_of(c), target_of(q)));
}

// Any int64 stamp is safe (issue #10, item 5: INT64_MIN was a signed overflow).
TEST(Daemon, ExtremeStampsAreSafe) {
  Harness h(kUrl);
  std::mt19937_64 g(8);
  const TargetPose t = target_of(nearby(g, h.cfg.robot, h.cfg.robot.initial, 0.05, 0.005));
  const std::int64_t stamps[] = {std::numeric_limits<std::int64_t>::min(), wall_utime(),
                                 std::numeric_limits<std::int64_t>::max(), std::numeric_limits<std::int64_t>::min(), 0};
  std::int64_t seq = 1;
  for (const std::int64_t utime : stamps) {
    h.send(t, seq, utime);
    h.pump();
    const configuration_t& c = h.tick();
    EXPECT_EQ(c.target_seq, seq);
    EXPECT_TRUE(c.status == configuration_t::OK || c.status == configuration_t::STALE_TARGET) << int(c.status);
    ++seq;
  }
  // Normal stamps again: after SenderClock::kJumpRun of them the sender's clock
  // is learnt afresh, and they are answered; INT64_MIN after them is a target
  // delayed beyond any timeout.
  for (int k = 0; k <= SenderClock::kJumpRun; ++k, ++seq) {
    h.send(t, seq, wall_utime());
    h.pump();
    EXPECT_EQ(int(h.tick().status), int(configuration_t::OK)) << k;
  }
  h.send(t, seq, std::numeric_limits<std::int64_t>::min());
  h.pump();
  EXPECT_EQ(int(h.tick().status), int(configuration_t::STALE_TARGET));
}

// A late copy (an older seq from the same sender, with its old stamp) is
// dropped and counted, however far back; a sender that restarts (seq from 0
// with a newer stamp) is a new stream at once, and one whose stamps are older
// (a log played again from its start, a host whose clock is behind) after
// StreamOrder::kRestartRun targets that continue each other.
TEST(Daemon, OutOfOrderTargetsAreDroppedRestartsAreNot) {
  Harness h(kUrl);
  std::mt19937_64 g(9);
  const TargetPose a = target_of(nearby(g, h.cfg.robot, h.cfg.robot.initial, 0.05, 0.005));
  const TargetPose b = target_of(nearby(g, h.cfg.robot, h.cfg.robot.initial, 0.05, 0.005));
  const std::int64_t now = wall_utime();
  h.send(a, 9100, now);
  h.pump();
  ASSERT_EQ(h.tick().target_seq, 9100);
  h.send(b, 9050, now - 50000);  // late: 50 seqs and 50 ms older
  h.pump();
  configuration_t c = h.tick();
  EXPECT_EQ(c.target_seq, 9100);
  EXPECT_TRUE(reaches(configuration_of(c), a));
  EXPECT_EQ(h.daemon->targets_out_of_order(), 1);
  h.send(b, 0, now + 1000);  // the sender restarted: seq 0, a newer stamp
  h.pump();
  c = h.tick();
  EXPECT_EQ(c.target_seq, 0);
  EXPECT_TRUE(reaches(configuration_of(c), b));
  h.send(a, 5000, now + 2000);
  h.pump();
  ASSERT_EQ(h.tick().target_seq, 5000);
  h.send(b, 3500, now - 1500000);  // one copy 1500 seqs back with its old stamp, 1.5 s late: never acted on
  h.pump();
  EXPECT_EQ(h.tick().target_seq, 5000);
  EXPECT_EQ(h.daemon->targets_out_of_order(), 2);
  h.send(a, 5001, now + 3000);
  h.pump();
  ASSERT_EQ(h.tick().target_seq, 5001);
  // A log played again from its start: far back in seq and time, seq + 1 each.
  for (int k = 0; k < StreamOrder::kRestartRun; ++k) {
    h.send(b, 3 + k, now - 3600LL * 1000000 + k * 1000);
    h.pump();
    const configuration_t& c3 = h.tick();
    EXPECT_EQ(c3.target_seq, k + 1 < StreamOrder::kRestartRun ? 5001 : 3 + k) << k;
  }
  EXPECT_EQ(h.daemon->targets_out_of_order(), 2 + StreamOrder::kRestartRun - 1);
  h.tick(monotonic_ns() + 1000000000LL);
  ASSERT_FALSE(h.rec.statuses.empty());
  EXPECT_EQ(h.rec.statuses.back().targets_out_of_order, 2 + StreamOrder::kRestartRun - 1);
}

// A holding answer says what this tick did (issue #10, honest fields).
TEST(Daemon, HoldingAnswersCarryThisTicksFields) {
  Harness h(kUrl);
  std::mt19937_64 g(10);
  const TargetPose good = target_of(nearby(g, h.cfg.robot, h.cfg.robot.initial, 0.05, 0.005));
  h.send(good, 1);
  h.pump();
  configuration_t c = h.tick();
  ASSERT_EQ(int(c.status), int(configuration_t::OK));
  EXPECT_GT(c.solve_ns, 0);
  const std::int64_t ok_start = c.solve_start_utime;
  // The same answer on the next tick, with no new target: no solve on this tick.
  c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::OK));
  EXPECT_EQ(c.solve_ns, 0);
  EXPECT_EQ(c.solve_start_utime, -1);
  // Unreachable (beyond the reach): a solve ran, and the held configuration's
  // error against this target is reported.
  TargetPose far = good;
  far.p_BT = Vec3(0.0, 0.0, 3.0);
  h.send(far, 2);
  h.pump();
  c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::OUT_OF_REACH));
  EXPECT_GT(c.solve_ns, 0);
  EXPECT_GT(c.solve_start_utime, ok_start);
  std::array<Frame, kNumSegments + 1> tips;
  const Configuration held = configuration_of(c);
  forward_kinematics(held.data(), kNumSegments, tips.data());
  EXPECT_NEAR(c.position_error, (tips[kNumSegments].p - far.p_BT).norm(), 1e-12);
}

// Each solve gets a time budget: past it the tick holds and says why (issue #10).
// With daemon.search_beyond_budget off, the budget's answer stands.
TEST(Daemon, ASolveThatRunsOutOfItsBudgetHolds) {
  Config cfg = default_config(kUrl);
  cfg.daemon.solve_budget_fraction = 0.005;  // 5 us at 1 kHz: no restart fits
  cfg.daemon.search_beyond_budget = false;
  Harness h(kUrl, cfg, false);
  std::mt19937_64 g(11);
  const TargetPose good = target_of(nearby(g, h.cfg.robot, h.cfg.robot.initial, 0.05, 0.005));
  TargetPose base = good;
  base.p_BT = Vec3::Zero();  // within reach, but no configuration within the limits gets there
  h.send(base, 1);
  h.pump();
  const configuration_t c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::BUDGET_EXCEEDED));
#if !defined(PCC_SANITIZE)  // sanitizer builds run 20-50x slower, and the warm start (30 iterations) is not cut
  EXPECT_LT(c.solve_ns, 1000000);  // far below the unbudgeted worst case (~1 ms)
#endif
  EXPECT_EQ(h.daemon->counters().solves_over_budget, 1);
  h.tick(monotonic_ns() + 1000000000LL);
  ASSERT_FALSE(h.rec.statuses.empty());
  EXPECT_EQ(h.rec.statuses.back().solves_over_budget, 1);
  EXPECT_NE(h.rec.statuses.back().last_error.find("time budget"), std::string::npos);
}

// daemon.search_beyond_budget (the default): the solve the budget cut short
// goes on off the tick thread, the ticks hold with SEARCHING, and the tick
// that takes its answer publishes the unbudgeted solver's answer bit for bit;
// a target with no answer within the limits gets its refusal the same way.
TEST(Daemon, ASolveCutByItsBudgetGoesOnOffTheTickAndAnswersAsUnbudgeted) {
  Config cfg = default_config(kUrl);
  cfg.daemon.solve_budget_fraction = 0.005;  // 5 us at 1 kHz: every far jump is cut
  ASSERT_TRUE(cfg.daemon.search_beyond_budget);
  // The unreachable target's search takes 0.3-1 s in the sanitizer build
  // beside other work: past target_timeout_s (0.25 s) its refusal would be
  // published as STALE_TARGET (the stream stopped). Staleness has its own
  // tests; here no target may age out while its search runs.
  cfg.daemon.target_timeout_s = 60.0;
  Harness h(kUrl, cfg, false);
  SolverOptions unbudgeted = cfg.solver;
  unbudgeted.time_budget_ns = 0;
  const Solver reference(cfg.robot, unbudgeted, cfg.actuators);
  auto answer_of = [&](const TargetPose& t, std::int64_t seq) {
    h.send(t, seq);
    h.pump();
    configuration_t c = h.tick();
    EXPECT_EQ(int(c.status), int(configuration_t::SEARCHING)) << seq;
    for (int i = 0; i < 5000 && c.status == configuration_t::SEARCHING; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      c = h.tick();
      EXPECT_EQ(c.target_seq, seq);
    }
    return c;
  };
  std::mt19937_64 g(12);
  Configuration previous = cfg.robot.initial;
  for (int k = 1; k <= 3; ++k) {
    const TargetPose far = target_of(random_configuration(g, cfg.robot, 0.9));
    const SolveResult want = reference.solve(far, previous);
    ASSERT_EQ(want.status, SolveStatus::kOk) << want.reason;
    const configuration_t c = answer_of(far, k);
    ASSERT_EQ(int(c.status), int(configuration_t::OK)) << k;
    const Configuration got = configuration_of(c);
    for (int i = 0; i < kNumSegments; ++i) {  // bit for bit
      EXPECT_EQ(got[i].theta, want.configuration[i].theta) << k << " segment " << i;
      EXPECT_EQ(got[i].phi, want.configuration[i].phi) << k << " segment " << i;
      EXPECT_EQ(got[i].length, want.configuration[i].length) << k << " segment " << i;
    }
    EXPECT_NE(c.certificate & configuration_t::CERTIFIED_MINIMAL, 0) << k;  // the search completed
    previous = got;
  }
  TargetPose base = target_of(nearby(g, cfg.robot, cfg.robot.initial, 0.05, 0.005));
  base.p_BT = Vec3::Zero();  // within reach, but no configuration within the limits gets there
  ASSERT_EQ(reference.solve(base, previous).status, SolveStatus::kNoSolutionInLimits);
  const configuration_t c = answer_of(base, 9);
  EXPECT_EQ(int(c.status), int(configuration_t::NO_SOLUTION_IN_LIMITS));
  const Configuration held = configuration_of(c);
  for (int i = 0; i < kNumSegments; ++i)  // held where the last answer put it
    EXPECT_TRUE(held[i].theta == previous[i].theta && held[i].phi == previous[i].phi &&
                held[i].length == previous[i].length) << i;
  EXPECT_EQ(h.daemon->counters().solves_over_budget, 4);
}

// A stream whose every solve is cut (a far target each tick, each cut by a
// 5 us budget): the targets that arrive during a search wait, and each
// search's answer is taken, so the stream is answered a search late (the
// first answer is the unbudgeted one from the initial configuration, then the
// newest waiting target's from it). Dropping the search for each newer target
// never answered such a stream.
TEST(Daemon, AStreamWhoseEverySolveIsCutIsStillAnswered) {
  Config cfg = default_config(kUrl);
  cfg.daemon.solve_budget_fraction = 0.005;
  Harness h(kUrl, cfg, false);
  SolverOptions unbudgeted = cfg.solver;
  unbudgeted.time_budget_ns = 0;
  const Solver reference(cfg.robot, unbudgeted, cfg.actuators);
  std::mt19937_64 g(13);
  std::vector<TargetPose> sent(1, TargetPose{});
  std::vector<configuration_t> answers;
  for (std::int64_t seq = 1; seq <= 4000 && answers.size() < 3; ++seq) {
    sent.push_back(target_of(random_configuration(g, cfg.robot, 0.9)));
    h.send(sent.back(), seq);
    h.pump();
    const configuration_t c = h.tick();
    if (c.status == configuration_t::OK) answers.push_back(c);
    else EXPECT_EQ(int(c.status), int(configuration_t::SEARCHING)) << seq;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(answers.size(), 3u);
  EXPECT_EQ(answers[0].target_seq, 1);  // the first search's target, not a newer one
  Configuration previous = cfg.robot.initial;
  for (std::size_t k = 0; k < answers.size(); ++k) {
    const SolveResult want = reference.solve(sent[answers[k].target_seq], previous);
    ASSERT_EQ(want.status, SolveStatus::kOk) << want.reason;
    const Configuration got = configuration_of(answers[k]);
    for (int i = 0; i < kNumSegments; ++i)
      EXPECT_TRUE(got[i].theta == want.configuration[i].theta && got[i].phi == want.configuration[i].phi &&
                  got[i].length == want.configuration[i].length) << k << " segment " << i;
    if (k > 0) {
      EXPECT_GT(answers[k].target_seq, answers[k - 1].target_seq + 1);  // newer ones waited
    }
    previous = got;
  }
}

// Every answer names its daemon; a second daemon on the same bus is refused at
// start-up, and a fake publisher on our channels is flagged in the heartbeat.
TEST(Daemon, AnotherPublisherOnOurChannelsIsDetected) {
  Harness h(kUrl);
  EXPECT_GT(h.tick().instance_id, 0);
  EXPECT_EQ(h.rec.configs.back().instance_id, h.daemon->instance().id);
  Daemon second(h.cfg, h.lcm);
  EXPECT_NE(second.instance().id, h.daemon->instance().id);
  for (int k = 0; k < 3; ++k) h.daemon->tick(monotonic_ns(), 0);  // the first daemon keeps publishing
  h.daemon->tick(monotonic_ns() + 1000000000LL, 0);                // and its heartbeat names it
  try {
    second.refuse_if_another_instance(20);
    ADD_FAILURE() << "a second daemon on the same channels was not refused";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(std::to_string(h.daemon->instance().id)), std::string::npos) << what;
    EXPECT_NE(what.find(h.daemon->instance().name), std::string::npos) << what;
  }
  // A fake publisher: garbage and a configuration_t without an instance id.
  Harness solo(kUrl);
  const char junk[] = "not a configuration";
  solo.lcm.publish(solo.cfg.daemon.channel_configuration, junk, sizeof junk);
  configuration_t fake = solo.tick();
  fake.instance_id = 0;
  fake.length[0] = -1.0;
  std::vector<std::uint8_t> buf(fake.getEncodedSize());
  fake.encode(buf.data(), 0, static_cast<int>(buf.size()));
  solo.lcm.publish(solo.cfg.daemon.channel_configuration, buf.data(), static_cast<unsigned>(buf.size()));
  solo.pump();
  EXPECT_EQ(solo.daemon->foreign_messages(), 2);
  solo.tick(monotonic_ns() + 1000000000LL);
  ASSERT_FALSE(solo.rec.statuses.empty());
  EXPECT_EQ(solo.rec.statuses.back().foreign_messages, 2);
  EXPECT_NE(solo.rec.statuses.back().last_error.find("another publisher"), std::string::npos)
      << solo.rec.statuses.back().last_error;
  EXPECT_NO_THROW(solo.daemon->refuse_if_another_instance(1));  // not a pcc-ikd: flagged, not refused
}

// Issue #18: a message on our channels that this daemon did not send is
// foreign even when it carries our own instance_id (200 such went unnoticed),
// and our own loopback is never counted.
TEST(Daemon, AMessageWithOurOwnInstanceIdThatWeDidNotSendIsForeign) {
  Harness h(kUrl);
  std::int64_t now = monotonic_ns();
  for (int k = 0; k < 500; ++k, now += 1000000) {
    h.daemon->tick(now, 0);
    h.pump();
  }
  EXPECT_EQ(h.daemon->foreign_messages(), 0) << "our own messages counted as foreign";
  configuration_t spoof = h.daemon->last_published();  // our instance_id, and a plausible configuration
  for (int k = 0; k < 200; ++k) {
    spoof.tick = 1000000 + k;
    spoof.theta[0] = 0.01 * k;
    std::vector<std::uint8_t> buf(spoof.getEncodedSize());
    spoof.encode(buf.data(), 0, static_cast<int>(buf.size()));
    h.lcm.publish(h.cfg.daemon.channel_configuration, buf.data(), static_cast<unsigned>(buf.size()));
  }
  h.pump();
  EXPECT_EQ(h.daemon->foreign_messages(), 200);
  h.tick(now + 1000000000LL);
  ASSERT_FALSE(h.rec.statuses.empty());
  EXPECT_EQ(h.rec.statuses.back().foreign_messages, 200);
  EXPECT_EQ(h.rec.statuses.back().foreign_instance_id, h.daemon->instance().id);
  EXPECT_NE(h.rec.statuses.back().last_error.find("with our own instance_id"), std::string::npos)
      << h.rec.statuses.back().last_error;
}

TEST(Daemon, LocalRouteIsTheMostSpecificUpRoute) {
  const std::string header = "Iface\tDestination\tGateway\tFlags\tRefCnt\tUse\tMetric\tMask\tMTU\tWindow\tIRTT\n";
  const std::string default_eth0 = "eth0\t00000000\t010200C0\t0003\t0\t0\t0\t00000000\t0\t0\t0\n";
  const std::string group_lo = "lo\t434CFFEF\t00000000\t0005\t0\t0\t0\tFFFFFFFF\t0\t0\t0\n";
  const std::string mcast_lo = "lo\t000000E0\t00000000\t0001\t0\t0\t0\t000000F0\t0\t0\t0\n";
  EXPECT_EQ(route_interface("239.255.76.67", header + default_eth0), "eth0");
  EXPECT_EQ(route_interface("239.255.76.67", header + default_eth0 + group_lo), "lo");
  EXPECT_EQ(route_interface("239.255.76.67", header + mcast_lo + default_eth0), "lo");
  EXPECT_EQ(route_interface("239.255.76.68", header + default_eth0 + group_lo), "eth0");
  EXPECT_EQ(route_interface("239.255.76.67", header), "");
  // A udpm URL whose group is routed elsewhere is refused with the fix; memq passes.
  EXPECT_NO_THROW(check_local_route(parse_lcm_url("memq://")));
}

// daemon.tick_phase follow_targets: with a regular stream the ticks move, at
// most 0.05 % of a period per tick, until they fall the margin after the
// arrivals; an irregular stream never moves them.
TEST(PhaseFollower, RegularArrivalsAreFollowedWithinTheStepBound) {
  const std::int64_t P = 1000000, margin = 100000;  // 1 kHz, 100 us
  for (const std::int64_t offset : {300000LL, 900000LL, 50000LL}) {  // where in the period the targets arrive
    PhaseFollower f(P, margin);
    std::int64_t deadline = P, shift_total = 0;
    std::int64_t wait_first = -1, wait_last = -1;
    for (int k = 1; k <= 2500; ++k) {  // up to half a period to move, 0.5 us a tick
      // The newest target at or before this deadline (one a period, with 20 us of jitter).
      const std::int64_t jitter = (k * 7919 % 41 - 20) * 1000;
      std::int64_t arrival = (deadline - offset) / P * P + offset + jitter;
      if (arrival > deadline) arrival -= P;
      const std::int64_t shift = f.on_arrival(arrival, deadline);
      ASSERT_LE(std::abs(shift), P / 2000) << k;  // every output period within +-0.05 % of nominal
      shift_total += shift;
      if (k == 1) wait_first = deadline - arrival;
      wait_last = deadline - arrival;
      deadline += P + shift;
    }
    EXPECT_NEAR(double(wait_last), double(margin), 30000.0) << "offset " << offset << ", first wait " << wait_first;
    EXPECT_GT(f.regularity(), 0.9);
  }
}

// Issue #19: a sender whose clock steps back by 1 s looks delayed; three
// targets in a row with that delay, arriving at their pace, are the clock
// (the third is on time), while a backlog flushed in a burst after a stall
// stays delayed.
TEST(SenderClock, AClockSteppingBackIsLearntAfterThreePacedTargetsABurstIsNot) {
  const std::int64_t guard = 250000;  // [us]
  SenderClock paced(guard), burst(guard);
  std::int64_t t = 1000000000;  // receive clock [us]
  for (int k = 0; k < 200; ++k, t += 1000) {  // 1 kHz, 80 us in transit
    ASSERT_EQ(paced.on_target(t - 80, t), 0) << k;
    ASSERT_EQ(burst.on_target(t - 80, t), 0) << k;
  }
  // The clock steps back by 1 s: same pace, stamps 1 s older.
  for (int k = 0; k < SenderClock::kJumpRun; ++k, t += 1000) {
    const std::int64_t transit = paced.on_target(t - 80 - 1000000, t);
    if (k + 1 < SenderClock::kJumpRun) EXPECT_GT(transit, guard) << k;
    else EXPECT_EQ(transit, 0) << "the third is the clock";
  }
  for (int k = 0; k < 10; ++k, t += 1000) EXPECT_EQ(paced.on_target(t - 80 - 1000000, t), 0);
  // A stall of 0.5 s, then its backlog at once (stamps 1 ms apart, received together).
  const std::int64_t flushed = t + 500000;
  for (int k = 0; k < 10; ++k) EXPECT_GT(burst.on_target(t + 1000 * k - 80, flushed), guard) << k;
}

TEST(PhaseFollower, AnIrregularStreamNeverMovesTheTicks) {
  const std::int64_t P = 1000000;
  PhaseFollower f(P, 100000);
  std::mt19937_64 g(12);
  std::uniform_int_distribution<std::int64_t> anywhere(0, P - 1);
  std::int64_t deadline = P;
  for (int k = 0; k < 500; ++k, deadline += P) EXPECT_EQ(f.on_arrival(deadline - anywhere(g), deadline), 0) << k;
  EXPECT_LT(f.regularity(), PhaseFollower::kMinRegularity);
}

TEST(PhaseFollower, TheDaemonMovesOnlyInFollowModeAndOnlyOnANewTarget) {
  Config cfg = default_config(kUrl);
  cfg.daemon.tick_phase = TickPhase::kFollowTargets;
  Harness follow(kUrl, cfg, false);
  Harness free_running(kUrl);
  std::mt19937_64 g(13);
  const TargetPose t = target_of(nearby(g, cfg.robot, cfg.robot.initial, 0.05, 0.005));
  int moved = 0;
  for (int k = 0; k < PhaseFollower::kWindow; ++k) {
    follow.send(t, k);
    follow.pump();
    free_running.send(t, k);
    free_running.pump();
    const std::int64_t now = monotonic_ns();
    follow.daemon->tick(now, 0);
    free_running.daemon->tick(now, 0);
    EXPECT_EQ(free_running.daemon->phase_shift_ns(now - 500000), 0);
    moved += follow.daemon->phase_shift_ns(now - 500000) != 0;  // the target arrived ~0.5 ms after this "deadline"
  }
  EXPECT_GT(moved, 0);
  const std::int64_t now = monotonic_ns();
  follow.daemon->tick(now, 0);  // no new target
  EXPECT_EQ(follow.daemon->phase_shift_ns(now), 0);
}

// daemon.motion (issue #9): a far step target is slewed to, never jumped to.
Config capped_config(double bending_rate, double length_rate, double goal_distance = 0.0) {
  Config cfg = default_config(kUrl);
  cfg.daemon.motion.max_bending_rate = bending_rate;
  cfg.daemon.motion.max_length_rate = length_rate;
  cfg.daemon.motion.max_goal_distance = goal_distance;
  return cfg;
}

TEST(Motion, AStepTargetIsSlewedWithinTheCapsAndArrivesExactly) {
  auto g = rng(30);
  for (int trial = 0; trial < 20; ++trial) {
    const double bend_cap = 2.0 + trial, len_cap = 0.05 + 0.02 * trial;  // [rad/s], [m/s]
    Harness h(kUrl, capped_config(bend_cap, len_cap), false);
    const double dt = 1.0 / h.cfg.daemon.rate_hz;
    const Configuration start = h.cfg.robot.initial;
    const Configuration goal = nearby(g, h.cfg.robot, start, 0.8, 0.03);
    const TargetPose target = target_of(goal);
    h.send(target, 1);
    h.pump();
    Configuration prev = start, exact{};
    int ticks = 0;
    bool arrived = false;
    double last_remaining = INFINITY;
    for (; ticks < 5000 && !arrived; ++ticks) {
      const configuration_t& c = h.tick();
      const Configuration q = configuration_of(c);
      const ConfigurationChange d = largest_change(prev, q);
      ASSERT_LE(d.bending, bend_cap * dt + 1e-12) << "tick " << ticks;  // no tick exceeds a cap
      ASSERT_LE(d.length, len_cap * dt + 1e-12) << "tick " << ticks;
      ASSERT_TRUE(within_limits(h.cfg.robot, q));
      arrived = c.status == configuration_t::OK;
      if (!arrived) {
        ASSERT_EQ(int(c.status), int(configuration_t::MOVING)) << ticks;
      }
      if (ticks == 0) {
        // The goal: the exact minimal-change solution from the start (the daemon's own solve).
        const SolveResult r = Solver(h.cfg.robot, h.cfg.solver).solve(target, start);
        ASSERT_EQ(r.status, SolveStatus::kOk);
        exact = r.configuration;
      }
      const ConfigurationChange rem = largest_change(q, exact);
      const double remaining = std::max(rem.bending / bend_cap, rem.length / len_cap);
      ASSERT_LE(remaining, last_remaining + 1e-12) << "overshoot at tick " << ticks;  // never away from the goal
      last_remaining = remaining;
      prev = q;
      if (arrived) {
        EXPECT_TRUE(reaches(q, target)) << trial;  // exact to 1e-9 once arrived
        EXPECT_LE(c.position_error, 1e-9);
      }
    }
    ASSERT_TRUE(arrived) << trial;
    const ConfigurationChange whole = largest_change(start, exact);
    const int expected = static_cast<int>(std::ceil(std::max(whole.bending / (bend_cap * dt), whole.length / (len_cap * dt))));
    EXPECT_NEAR(ticks, expected, 1) << trial;  // arrival takes ceil(distance / (cap dt)) ticks
  }
}

TEST(Motion, TheFirstTargetAfterStartIsSlewedFromTheInitialConfiguration) {
  Harness h(kUrl, capped_config(10.0, 0.5), false);
  std::mt19937_64 g(31);
  const TargetPose t = target_of(nearby(g, h.cfg.robot, h.cfg.robot.initial, 0.9, 0.02));
  h.send(t, 1);
  h.pump();
  const configuration_t& c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::MOVING));
  EXPECT_LE(largest_change(h.cfg.robot.initial, configuration_of(c)).bending, 0.01 + 1e-12);  // one 10 mrad step
}

TEST(Motion, AFarTargetIsRefusedAndANearOneAfterItIsTaken) {
  Harness h(kUrl, capped_config(10.0, 0.5, 0.05), false);
  std::mt19937_64 g(32);
  const Configuration home = h.cfg.robot.initial;
  Configuration far = home;
  far[0].theta = 1.2, far[1].theta = 1.0, far[1].phi = 2.0;  // J of about 2.4 from home
  h.send(target_of(far), 1);
  h.pump();
  configuration_t c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::TARGET_TOO_FAR));
  EXPECT_TRUE(reaches(configuration_of(c), target_of(home)));  // held where it was
  EXPECT_EQ(h.daemon->counters().targets_too_far, 1);
  const Configuration near = nearby(g, h.cfg.robot, home, 0.05, 0.002);
  h.send(target_of(near), 2);
  h.pump();
  for (int k = 0; k < 100 && c.status != configuration_t::OK; ++k) c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::OK));
  EXPECT_TRUE(reaches(configuration_of(c), target_of(near)));
  h.tick(monotonic_ns() + 1000000000LL);
  ASSERT_FALSE(h.rec.statuses.empty());
  EXPECT_EQ(h.rec.statuses.back().targets_too_far, 1);
  EXPECT_NE(h.rec.statuses.back().last_error.find("max_goal_distance"), std::string::npos);
}

// A target refused while the arm moves to an earlier one: that goal is
// completed, and on arrival the refusal stands (OUT_OF_REACH), not OK, which
// would say the newest target was answered.
TEST(Motion, ARefusalWhileMovingStandsOnceTheEarlierGoalIsReached) {
  Harness h(kUrl, capped_config(10.0, 0.5), false);
  std::mt19937_64 g(33);
  const Configuration goal = nearby(g, h.cfg.robot, h.cfg.robot.initial, 0.5, 0.02);
  h.send(target_of(goal), 1);
  h.pump();
  configuration_t c = h.tick();
  ASSERT_EQ(int(c.status), int(configuration_t::MOVING));
  TargetPose far;
  far.p_BT = Vec3(0, 0, 2.0);  // beyond the reach
  h.send(far, 2);
  h.pump();
  c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::OUT_OF_REACH));
  int moving = 0;
  for (int k = 0; k < 1000; ++k) {
    c = h.tick();
    if (c.status != configuration_t::MOVING) break;
    ++moving;
  }
  EXPECT_GT(moving, 0) << "the earlier goal is still moved to";
  EXPECT_EQ(int(c.status), int(configuration_t::OUT_OF_REACH)) << "on arrival";
  EXPECT_EQ(c.target_seq, 2);
  EXPECT_TRUE(reaches(configuration_of(c), target_of(goal)));  // the accepted goal, exactly
  h.send(target_of(goal), 3);  // accepted again: OK
  h.pump();
  c = h.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::OK));
}

TEST(Motion, SlewStepIsTheStraightLineInBendingCoordinates) {
  auto g = rng(33);
  const RobotModel& m = default_config(kUrl).robot;
  for (int k = 0; k < cases(); ++k) {
    const Configuration a = nearby(g, m, m.initial, 1.5, 0.03), b = nearby(g, m, m.initial, 1.5, 0.03);
    if (!within_limits(m, a) || !within_limits(m, b)) continue;
    MotionLimits lim;
    lim.max_bending_rate = 1.0 + k % 7;
    lim.max_length_rate = 0.1;
    const SlewStep s = slew_step(a, b, lim, 1e-3);
    const ConfigurationChange d = largest_change(a, s.q);
    ASSERT_LE(d.bending, lim.max_bending_rate * 1e-3 + 1e-12);
    ASSERT_LE(d.length, lim.max_length_rate * 1e-3 + 1e-12);
    ASSERT_TRUE(within_limits(m, s.q)) << k;  // convex limits: the line stays inside
    for (int i = 0; i < kNumSegments; ++i) {  // on the line: q = a + s (b - a) in (b, L)
      const Vec2 expect = to_bending(a[i]).b + s.fraction * (to_bending(b[i]).b - to_bending(a[i]).b);
      ASSERT_LE((to_bending(s.q[i]).b - expect).norm(), 1e-12);
    }
  }
  MotionLimits none;
  const Configuration a = m.initial;
  EXPECT_TRUE(slew_step(a, a, none, 1e-3).arrived);
}

// With actuators: every tick also publishes actuator_command_t, whose lengths
// are the model's map of the configuration published on the same tick; the
// actuator rate cap holds; an exact answer outside the actuator limits is
// refused, never commanded.
TEST(Actuators, TheDaemonPublishesTheActuatorsOfWhatItPublishes) {
  Config cfg = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
  cfg.daemon.lcm_url = kUrl;
  cfg.daemon.solve_budget_fraction = cfg.daemon.rate_hz;  // no wall-clock budget in logic tests
  cfg.daemon.motion = MotionLimits{};
  cfg.daemon.motion.max_actuator_rate = 0.02;  // [m/s]: 20 um a tick
  Harness h(kUrl, cfg, false);
  std::vector<actuator_command_t> commands;
  struct Rec {
    std::vector<actuator_command_t>* out;
    void on(const lcm::ReceiveBuffer* rbuf, const std::string&) { decode_into(rbuf, out); }
  } rec{&commands};
  h.lcm.subscribe(cfg.daemon.channel_actuators, &Rec::on, &rec);
  std::mt19937_64 g(34);
  const Configuration goal = nearby(g, cfg.robot, cfg.robot.initial, 0.3, 0.01);
  h.send(target_of(goal), 1);
  h.pump();
  for (int k = 0; k < 2000 && h.daemon->last_published().status != configuration_t::OK; ++k) h.tick();
  ASSERT_EQ(int(h.daemon->last_published().status), int(configuration_t::OK));
  h.pump();
  ASSERT_EQ(commands.size(), h.rec.configs.size());
  ASSERT_GT(commands.size(), 10u);  // it slewed
  for (std::size_t k = 0; k < commands.size(); ++k) {
    const actuator_command_t& a = commands[k];
    const configuration_t& c = h.rec.configs[k];
    ASSERT_EQ(a.tick, c.tick);
    ASSERT_EQ(a.status, c.status);
    ASSERT_EQ(a.count, 9);
    ActuatorValues v;
    actuator_forward(cfg.actuators, cfg.robot, configuration_of(c), &v);
    for (int j = 0; j < 9; ++j) {
      ASSERT_NEAR(a.length[j], v.length[j], 1e-15);
      if (k > 0) {
        ASSERT_LE(std::abs(a.length[j] - commands[k - 1].length[j]), 0.02e-3 + 1e-12) << "tick " << k;
      }
    }
  }
  h.tick(monotonic_ns() + 1000000000LL);
  ASSERT_FALSE(h.rec.statuses.empty());
  EXPECT_EQ(h.rec.statuses.back().actuator_names, "t1.1,t1.2,t1.3,t2.1,t2.2,t2.3,t3.1,t3.2,t3.3");
  // A tight limit on t1.1 that the unconstrained answer breaks (it pulls t1.1,
  // at 0 degrees, in by 6 mm): the solver finds the exact answer within it.
  Config tight = cfg;
  tight.actuators.actuators[0].displacement_max = 1e-6;
  tight.actuators.actuators[0].displacement_min = -1e-6;
  tight.daemon.motion = MotionLimits{};
  Configuration bent = cfg.robot.initial;
  bent[0].theta = 0.5, bent[0].phi = 0.0;
  {
    Harness t(kUrl, tight, false);
    t.send(target_of(bent), 1);
    t.pump();
    const configuration_t& c = t.tick();
    ASSERT_EQ(int(c.status), int(configuration_t::OK));
    ActuatorValues v;
    actuator_forward(tight.actuators, tight.robot, configuration_of(c), &v);
    EXPECT_LE(std::abs(v.displacement[0]), 1e-6 + 1e-12);
    EXPECT_LE(c.position_error, 1e-9);
  }
  // Every tendon pinned: the robot is held straight at its nominal lengths
  // and cannot bend to the pose: refused, with the actuator that blocks
  // named. (Pinning only segment 1's is not enough: segments 2 and 3 reach
  // this pose in a planar S; test_solver's Actuators tests check that.)
  for (int j = 0; j < tight.actuators.count; ++j)
    tight.actuators.actuators[j].displacement_max = 1e-9, tight.actuators.actuators[j].displacement_min = -1e-9;
  Harness t(kUrl, tight, false);
  t.send(target_of(bent), 1);
  t.pump();
  const configuration_t& c = t.tick();
  EXPECT_EQ(int(c.status), int(configuration_t::NO_SOLUTION_IN_LIMITS));
  t.tick(monotonic_ns() + 1000000000LL);
  ASSERT_FALSE(t.rec.statuses.empty());
  EXPECT_NE(t.rec.statuses.back().last_error.find("actuator t"), std::string::npos)
      << t.rec.statuses.back().last_error;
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
