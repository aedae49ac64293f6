// The daemon's tick path allocates nothing: operator new is counted (and, in
// builds without AddressSanitizer, malloc too, which also sees LCM's C code)
// over many ticks of every kind: holding before any target, slewing and
// tracking, invalid and unreachable targets, a solve out of its time budget,
// targets stale on arrival, late copies, stale holds, and heartbeats. Publishing goes over a
// private udpm:// port on loopback (memq:// copies every message on publish).
// Counts are per thread: LCM's own receive thread may allocate, the tick may not.
#include <atomic>
#include <cstddef>
#include <chrono>
#include <thread>

#include "alloc_counter.hpp"

#if !defined(__SANITIZE_ADDRESS__)
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
namespace pcc::test {
inline thread_local long t_mallocs = 0;  // per thread, like allocations()
}
extern "C" void* malloc(std::size_t n) {
  ++pcc::test::t_mallocs;
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t a, std::size_t b) {
  ++pcc::test::t_mallocs;
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, std::size_t n) {
  ++pcc::test::t_mallocs;
  return __libc_realloc(p, n);
}
namespace pcc::test {
inline long mallocs() { return t_mallocs; }
}  // namespace pcc::test
#else
namespace pcc::test {
inline long mallocs() { return 0; }
}  // namespace pcc::test
#endif

#include "daemon_support.hpp"
#include "test_ports.hpp"

namespace pcc::test {
namespace {

TEST(DaemonAllocation, NoHeapAllocationOverManyTicks) {
  // As deployed: the bundled caps (slewing) and the bundled solve budget.
  Config cfg = default_config(url_for(7811));
  const Config bundled = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  cfg.daemon.motion = bundled.daemon.motion;
  cfg.daemon.solve_budget_fraction = bundled.daemon.solve_budget_fraction;
  Harness h(cfg.daemon.lcm_url, cfg, false);
  std::mt19937_64 g(8);
  const RobotModel& m = h.cfg.robot;
  const std::int64_t period = static_cast<std::int64_t>(1e9 / h.cfg.daemon.rate_hz);
  std::int64_t now = monotonic_ns();
  long news = 0, mallocs_in_ticks = 0;
  int ticks = 0;
  auto counted_tick = [&](int n) {
    for (int k = 0; k < n; ++k) {
      const long a0 = allocations(), m0 = mallocs();
      h.daemon->tick(now, 0);
      news += allocations() - a0;
      mallocs_in_ticks += mallocs() - m0;
      now += period;
      ++ticks;
    }
    h.pump();  // receiving (outside the counted window) may allocate
  };
  counted_tick(50);  // holding: no target yet
  Configuration prev = m.initial;
  int moving = 0;
  for (int k = 0; k < 300; ++k) {  // tracking, slewing where a step is above the caps
    const Configuration gen = nearby(g, m, prev, 0.02, 0.002);
    h.send(target_of(gen), k);
    h.pump(5);
    counted_tick(1);
    prev = configuration_of(h.daemon->last_published());
    moving += h.daemon->last_published().status == configuration_t::MOVING;
  }
  EXPECT_GT(moving, 0) << "no tick slewed";
  TargetPose bad;
  bad.q_BT.coeffs().setZero();
  h.send(bad, 1000);  // invalid
  h.pump(5);
  counted_tick(5);
  TargetPose far;
  far.p_BT = Vec3(0, 0, 2.0);
  h.send(far, 1001);  // unreachable
  h.pump(5);
  counted_tick(5);
  TargetPose base;  // the tip back at the base: a closed loop, reached only by a far jump (the global stage)
  // Over udpm the pump may return before a target arrives: wait for it.
  auto deliver = [&](std::int64_t received_before) {
    for (int i = 0; i < 200 && h.daemon->targets_received() == received_before; ++i) h.pump(5);
  };
  h.send(base, 1002);
  deliver(h.daemon->targets_received());
  now = monotonic_ns();  // the tick's clock at the target's arrival, so that it is not aged
  counted_tick(5);
  // Cut by the budget, it goes on off the tick (SEARCHING, or MOVING while an
  // earlier goal is still being moved to): ticks until its answer is taken
  // (the targets below would wait for it).
  for (int i = 0; i < 20000 && h.daemon->searching(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    counted_tick(1);
  }
  std::int64_t before = h.daemon->targets_received();
  h.send(target_of(prev), 1003, wall_utime() - 10'000'000);  // a stamp far behind the sender's offset: stale on arrival
  deliver(before);
  now = monotonic_ns();
  counted_tick(5);
  // Refused; a goal still being moved to is completed (MOVING), else it holds.
  EXPECT_EQ(h.daemon->last_published().target_seq, 1003);
  EXPECT_TRUE(h.daemon->last_published().status == configuration_t::STALE_TARGET ||
              h.daemon->last_published().status == configuration_t::MOVING)
      << int(h.daemon->last_published().status);
  before = h.daemon->targets_received();
  h.send(target_of(prev), 900, wall_utime() - 20'000'000);  // older seq and stamp: a late copy, dropped on receipt
  deliver(before);
  counted_tick(5);
  EXPECT_EQ(h.daemon->targets_out_of_order(), 1);
  now += 2'000'000'000LL;  // the stream stopped: stale holds, heartbeats
  counted_tick(300);
  h.pump(50);
  EXPECT_EQ(news, 0) << "operator new calls in " << ticks << " ticks";
  EXPECT_EQ(mallocs_in_ticks, 0) << "malloc calls in " << ticks << " ticks";
  EXPECT_GE(h.rec.statuses.size(), 2u);
  EXPECT_GE(h.rec.configs.size(), 300u);  // the ticks really published (loopback may drop some)
  EXPECT_EQ(int(h.daemon->last_published().status), int(configuration_t::STALE_TARGET));
  EXPECT_EQ(h.daemon->counters().publish_failures, 0);
}

// A budget far below any far jump's solve time. With search_beyond_budget
// off, the anytime search stops at its deadline and the tick holds
// (BUDGET_EXCEEDED); with it on (the default), the search goes on off the
// tick (SEARCHING) and a later tick takes its answer. Nothing is allocated on
// the tick either way (the off-tick solve is Solver::solve, counted in
// test_solver_alloc).
TEST(DaemonAllocation, NoHeapAllocationWhenTheBudgetRunsOut) {
  for (const bool beyond : {false, true}) {
    SCOPED_TRACE(beyond ? "search_beyond_budget: true" : "search_beyond_budget: false");
    Config cfg = default_config(url_for(beyond ? 7814 : 7813));
    cfg.daemon.solve_budget_fraction = 0.005;  // 5 us at 1 kHz
    cfg.daemon.search_beyond_budget = beyond;
    Harness h(cfg.daemon.lcm_url, cfg, false);
    std::mt19937_64 g(10);
    long news = 0, mallocs_in_ticks = 0, answered_off_tick = 0;
    for (int k = 0; k < 20; ++k) {
      const std::int64_t before = h.daemon->targets_received();
      h.send(target_of(random_configuration(g, cfg.robot, 0.9)), k);  // far from the held configuration
      for (int i = 0; i < 200 && h.daemon->targets_received() == before; ++i) h.pump(5);
      bool searching = true;
      for (int i = 0; i < 2000 && searching; ++i) {  // the tick that takes the answer too (up to 2 s)
        const long a0 = allocations(), m0 = mallocs();
        h.daemon->tick(monotonic_ns(), 0);
        news += allocations() - a0;
        mallocs_in_ticks += mallocs() - m0;
        searching = h.daemon->last_published().status == configuration_t::SEARCHING;
        if (searching) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        else if (i > 0) ++answered_off_tick;
      }
      EXPECT_FALSE(searching) << k;
    }
    EXPECT_EQ(news, 0);
    EXPECT_EQ(mallocs_in_ticks, 0);
    EXPECT_GE(h.daemon->counters().solves_over_budget, 1);
    if (beyond) EXPECT_GE(answered_off_tick, 1);
    else EXPECT_EQ(answered_off_tick, 0);
  }
}

// With actuators (the tendon example): the actuator command is computed and
// published every tick, and slews are capped in actuator space too.
TEST(DaemonAllocation, NoHeapAllocationWithActuators) {
  Config cfg = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
  cfg.daemon.lcm_url = url_for(7812);
  cfg.daemon.motion.max_actuator_rate = 0.05;
  Harness h(cfg.daemon.lcm_url, cfg, false);
  std::mt19937_64 g(9);
  const std::int64_t period = static_cast<std::int64_t>(1e9 / cfg.daemon.rate_hz);
  std::int64_t now = monotonic_ns();
  long news = 0, mallocs_in_ticks = 0;
  Configuration prev = cfg.robot.initial;
  int moving = 0;
  for (int k = 0; k < 200; ++k) {
    const std::int64_t before = h.daemon->targets_received();
    h.send(target_of(nearby(g, cfg.robot, prev, 0.03, 0.002)), k);
    for (int i = 0; i < 200 && h.daemon->targets_received() == before; ++i) h.pump(5);
    now = monotonic_ns();
    for (int t = 0; t < 3; ++t) {
      const long a0 = allocations(), m0 = mallocs();
      h.daemon->tick(now, 0);
      news += allocations() - a0;
      mallocs_in_ticks += mallocs() - m0;
      now += period;
      moving += h.daemon->last_published().status == configuration_t::MOVING;
    }
    prev = configuration_of(h.daemon->last_published());
  }
  EXPECT_EQ(news, 0);
  EXPECT_EQ(mallocs_in_ticks, 0);
  EXPECT_GT(moving, 0);
}

// The modes (issue #18): a measured start from the drivers' state, the
// drivers watched every tick, ENABLE, DISABLE, ESTOP and RESET, a stale
// state and a tracking fault, and the restart from the measured state on
// RESET: every tick allocates nothing.
TEST(DaemonAllocation, NoHeapAllocationThroughTheModes) {
  Config cfg = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
  cfg.daemon.lcm_url = url_for(7814);
  cfg.initial_measured = true;
  cfg.daemon.require_enable = true;
  Harness h(cfg.daemon.lcm_url, cfg, false);
  const Configuration bent{{{0.5, 0.3, 0.12}, {0.4, -1.0, 0.11}, {0.3, 2.0, 0.09}}};
  ActuatorValues v;
  actuator_forward(cfg.actuators, cfg.robot, bent, &v);
  const std::int64_t period = static_cast<std::int64_t>(1e9 / cfg.daemon.rate_hz);
  std::int64_t seq = 0;
  long news = 0, mallocs_in_ticks = 0;
  auto state = [&](double offset) {
    actuator_state_t m;
    m.utime = wall_utime();
    m.seq = ++seq;
    m.count = v.count;
    for (int j = 0; j < v.count; ++j) m.length.push_back(v.length[j] + (j == 0 ? offset : 0.0));
    const std::int64_t before = h.daemon->actuator_states_received();
    h.lcm.publish(cfg.daemon.channel_actuator_state, &m);
    // Over udpm the loopback takes a moment: wait until the daemon has it.
    for (int i = 0; i < 200 && h.daemon->actuator_states_received() == before; ++i) h.pump(5);
  };
  auto command = [&](std::int8_t c) {
    command_t m;
    m.utime = wall_utime();
    m.seq = ++seq;
    m.command = c;
    const std::int64_t before = h.daemon->commands_received();
    h.lcm.publish(cfg.daemon.channel_command, &m);
    for (int i = 0; i < 200 && h.daemon->commands_received() == before; ++i) h.pump(5);
  };
  auto ticks = [&](int n, std::int64_t* now) {
    h.pump(5);
    for (int k = 0; k < n; ++k) {
      const long a0 = allocations(), m0 = mallocs();
      h.daemon->tick(*now, 0);
      news += allocations() - a0;
      mallocs_in_ticks += mallocs() - m0;
      *now += period;
    }
  };
  std::int64_t now = monotonic_ns();
  ticks(5, &now);
  EXPECT_EQ(h.daemon->mode(), Mode::kWaitingForState);
  state(0.0);
  now = monotonic_ns();
  ticks(5, &now);
  EXPECT_EQ(h.daemon->mode(), Mode::kDisabled);
  command(command_t::ENABLE);
  const std::int64_t targets_before = h.daemon->targets_received();
  h.send(target_of(bent), 1);
  for (int i = 0; i < 200 && h.daemon->targets_received() == targets_before; ++i) h.pump(5);
  now = monotonic_ns();
  ticks(5, &now);
  EXPECT_EQ(h.daemon->mode(), Mode::kRunning);
  command(command_t::DISABLE);
  command(command_t::ENABLE);
  command(command_t::ESTOP);
  command(command_t::ENABLE);  // ignored, with a message
  command(99);                 // unknown, with a message
  now = monotonic_ns();
  ticks(5, &now);
  EXPECT_EQ(h.daemon->mode(), Mode::kEstop);
  state(0.0);
  command(command_t::RESET);  // restarts from the measured state
  now = monotonic_ns();
  ticks(5, &now);
  EXPECT_EQ(h.daemon->mode(), Mode::kDisabled);
  state(0.05);  // 50 mm off on t1.1: a tracking fault after timeout_s
  now = monotonic_ns();
  ticks(2, &now);
  now += static_cast<std::int64_t>(cfg.daemon.measured.timeout_s * 0.5e9);
  state(0.05);
  ticks(1, &now);
  now += static_cast<std::int64_t>(cfg.daemon.measured.timeout_s * 0.6e9);
  state(0.05);
  ticks(1, &now);
  EXPECT_EQ(h.daemon->mode(), Mode::kFault);
  state(0.0);
  command(command_t::RESET);
  now = monotonic_ns();
  ticks(3, &now);
  EXPECT_EQ(h.daemon->mode(), Mode::kDisabled);
  now += 2'000'000'000LL;  // the drivers stop: stale
  ticks(300, &now);
  EXPECT_EQ(h.daemon->mode(), Mode::kFault);
  h.pump(20);
  EXPECT_EQ(news, 0);
  EXPECT_EQ(mallocs_in_ticks, 0);
  EXPECT_GE(h.daemon->mode_transitions(), 8);
}

}  // namespace
}  // namespace pcc::test
