// pcc-ikd as a process over udpm:// on loopback, each test on its own port:
// tracking, a flood (latest wins, rate held), staleness, clean shutdown,
// a restart mid-stream, and bad configurations.
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "daemon_support.hpp"
#include "test_ports.hpp"
#include "tick_clock.hpp"

namespace pcc::test {
namespace {

const std::string kDaemon = std::string(PCC_BINARY_DIR) + "/pcc-ikd";
const std::string kConfig = std::string(PCC_SOURCE_DIR) + "/config/default.yaml";

// Every daemon a test starts: the fixture's TearDown kills the ones still
// running, so that a failed assertion never leaves a daemon on the bus.
std::vector<pid_t> g_spawned;

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    FILE* f = std::fopen(log.c_str(), "w");
    if (f) dup2(fileno(f), 2);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(kDaemon.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(kDaemon.c_str(), argv.data());
    _exit(127);
  }
  g_spawned.push_back(pid);
  return pid;
}

class DaemonProcess : public ::testing::Test {
 protected:
  void TearDown() override {
    for (const pid_t pid : g_spawned)
      if (waitpid(pid, nullptr, WNOHANG) == 0) {  // still running (reaped ones give -1)
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
      }
    g_spawned.clear();
  }
};

// Waits up to timeout for the process to end; returns its exit code or -1.
int wait_exit(pid_t pid, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// The machine's own floor for a 1 kHz loop, measured beside the daemon in
// the same seconds: a thread of this process ticking on the daemon's
// TickClock at the daemon's priority, its 0.1 s windows counted as the
// heartbeat counts them. This 2-core VM now and then stalls every process
// for a stretch (843-905 Hz in the daemon's median window once, on an idle
// machine); a daemon that the test's load slowed would fall below the probe,
// a stalled machine slows both.
class RateProbe {
 public:
  explicit RateProbe(int fifo_priority) {
    thread_ = std::thread([this, fifo_priority] {
      if (fifo_priority > 0) {
        sched_param sp{};
        sp.sched_priority = fifo_priority;
        pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
      }
      TickClock clock(1000000, monotonic_ns() + 1000000);
      std::int64_t late = 0, missed = 0;
      while (!stop_.load(std::memory_order_relaxed))
        if (clock.wait(monotonic_ns, &late, &missed)) ticks_ns_.push_back(clock.deadline_ns() + late);
    });
  }
  ~RateProbe() { stop(); }
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  // The median over its 0.1 s windows of ticks per second (after stop()).
  double median_window_hz() const {
    std::vector<double> windows;
    for (std::size_t i = 0, j = 0; i < ticks_ns_.size(); i = j) {
      for (j = i; j < ticks_ns_.size() && ticks_ns_[j] - ticks_ns_[i] < 100000000; ++j) {
      }
      // Complete windows only, as the heartbeat's: ticks after the first over the time they took.
      if (j < ticks_ns_.size() && j - i > 1) windows.push_back(double(j - i - 1) / (double(ticks_ns_[j - 1] - ticks_ns_[i]) * 1e-9));
    }
    if (windows.empty()) return 0.0;
    std::sort(windows.begin(), windows.end());
    return windows[windows.size() / 2];
  }
  // The daemon's median window must hold 950 Hz, or what this machine held
  // meanwhile, less 50 Hz (the two loops share its two cores).
  double gate_hz() const { return std::min(950.0, median_window_hz() - 50.0); }

 private:
  static std::int64_t monotonic_ns() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return std::int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
  }
  std::atomic<bool> stop_{false};
  std::vector<std::int64_t> ticks_ns_ = std::vector<std::int64_t>();
  std::thread thread_;
};

// A client on the daemon's LCM: sends targets, records answers on a thread.
class Client {
 public:
  // prefix: the daemon's channel names are PREFIX + TARGET, CONFIGURATION, ...
  explicit Client(const std::string& url, std::string prefix = "PCC_") : lcm_(url), prefix_(std::move(prefix)) {
    lcm_.subscribe(prefix_ + "CONFIGURATION", &Client::on_config, this);
    lcm_.subscribe(prefix_ + "STATUS", &Client::on_status, this);
    lcm_.subscribe(prefix_ + "ACTUATORS", &Client::on_actuators, this);
    thread_ = std::thread([this] {
      while (!stop_) lcm_.handleTimeout(10);
    });
  }
  ~Client() {
    stop_ = true;
    thread_.join();
  }
  void send(const TargetPose& t, std::int64_t seq) {
    const std::vector<std::uint8_t> buf = encode_target(t, seq, wall_utime());
    lcm_.publish(prefix_ + "TARGET", buf.data(), static_cast<unsigned>(buf.size()));
  }
  void send_raw(const void* data, unsigned n) { lcm_.publish(prefix_ + "TARGET", data, n); }
  void send_configuration(const Configuration& q, std::int64_t seq) {
    configuration_target_t m;
    m.utime = wall_utime();
    m.seq = seq;
    for (int i = 0; i < 3; ++i) m.theta[i] = q[i].theta, m.phi[i] = q[i].phi, m.length[i] = q[i].length;
    lcm_.publish(prefix_ + "CONFIGURATION_TARGET", &m);
  }
  void send_command(std::int8_t command) {
    command_t m;
    m.utime = wall_utime();
    m.seq = ++command_seq_;
    m.command = command;
    lcm_.publish(prefix_ + "COMMAND", &m);
  }
  std::vector<configuration_t> configs() {
    std::lock_guard<std::mutex> l(mu_);
    return configs_;
  }
  std::vector<actuator_command_t> actuators() {
    std::lock_guard<std::mutex> l(mu_);
    return actuators_;
  }
  std::vector<status_t> statuses() {
    std::lock_guard<std::mutex> l(mu_);
    return statuses_;
  }
  // Waits until pred(latest config) holds; false on timeout.
  template <typename Pred>
  bool wait_for(Pred pred, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      {
        std::lock_guard<std::mutex> l(mu_);
        if (!configs_.empty() && pred(configs_.back())) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  }

 private:
  void on_config(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    std::lock_guard<std::mutex> l(mu_);
    decode_into(rbuf, &configs_);
  }
  void on_status(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    std::lock_guard<std::mutex> l(mu_);
    decode_into(rbuf, &statuses_);
  }
  void on_actuators(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    std::lock_guard<std::mutex> l(mu_);
    decode_into(rbuf, &actuators_);
  }
  lcm::LCM lcm_;
  std::string prefix_;
  std::mutex mu_;
  std::vector<configuration_t> configs_;
  std::vector<status_t> statuses_;
  std::vector<actuator_command_t> actuators_;
  std::atomic<bool> stop_{false};
  std::int64_t command_seq_ = 0;
  std::thread thread_;
};

// A fake actuator driver: publishes actuator_state_t every 2 ms, starting at
// `lengths`, and (while following) takes each actuator_command_t's lengths
// as its new state, plus a per-actuator offset the test may set (a driver
// that does not follow). pause() stops its publishing.
class FakeDriver {
 public:
  FakeDriver(const std::string& url, std::vector<double> lengths) : lcm_(url), lengths_(std::move(lengths)) {
    offset_.assign(lengths_.size(), 0.0);
    lcm_.subscribe("PCC_ACTUATORS", &FakeDriver::on_command, this);
    receiver_ = std::thread([this] {
      while (!stop_) lcm_.handleTimeout(5);
    });
    publisher_ = std::thread([this] {
      while (!stop_) {
        if (publishing_) {
          actuator_state_t m;
          {
            std::lock_guard<std::mutex> l(mu_);
            m.utime = wall_utime();
            m.seq = ++seq_;
            m.count = static_cast<std::int32_t>(lengths_.size());
            for (std::size_t j = 0; j < lengths_.size(); ++j) m.length.push_back(lengths_[j] + offset_[j]);
            last_sent_utime_ = m.utime;
          }
          lcm_.publish("PCC_ACTUATOR_STATE", &m);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    });
  }
  ~FakeDriver() {
    stop_ = true;
    publisher_.join();
    receiver_.join();
  }
  void pause() { publishing_ = false; }
  void resume() { publishing_ = true; }
  void set_offset(int j, double m) {
    std::lock_guard<std::mutex> l(mu_);
    offset_[j] = m;
  }
  std::int64_t last_sent_utime() {
    std::lock_guard<std::mutex> l(mu_);
    return last_sent_utime_;
  }

 private:
  void on_command(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    actuator_command_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    std::lock_guard<std::mutex> l(mu_);
    if (m.count == static_cast<int>(lengths_.size())) lengths_ = m.length;
  }
  lcm::LCM lcm_;
  std::mutex mu_;
  std::vector<double> lengths_, offset_;
  std::int64_t seq_ = 0, last_sent_utime_ = 0;
  std::atomic<bool> stop_{false}, publishing_{true};
  std::thread receiver_, publisher_;
};

// A copy of a bundled configuration with `edits` applied (text replaced),
// written where the test's daemon can read it.
std::string edited_config(const std::string& bundled, const std::vector<std::pair<std::string, std::string>>& edits,
                          const std::string& name) {
  std::string text = slurp(std::string(PCC_SOURCE_DIR) + "/config/" + bundled);
  for (const auto& [from, to] : edits) {
    const std::size_t at = text.find(from);
    if (at == std::string::npos) ADD_FAILURE() << "'" << from << "' is not in " << bundled;
    else text.replace(at, from.size(), to);
  }
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

Configuration path(double t) {
  return Configuration{{{0.3 + 0.3 * std::sin(6.0 * t), wrap_to_pi(0.3 + 2.0 * t), 0.12 + 0.02 * std::sin(3.0 * t)},
                        {0.4, wrap_to_pi(2.0 - t), 0.12},
                        {0.5 + 0.2 * std::cos(4.0 * t), -1.5, 0.09}}};
}

TEST_F(DaemonProcess, TracksGoesStaleAndShutsDownCleanly) {
  const std::string url = url_for(7821), log = ::testing::TempDir() + "pcc_ikd_7821.log";
  // The bundled rate caps, without the acceleration caps: a path within the
  // rate caps is then answered exactly on every tick that has one new
  // target. (A busy machine delays some sends, so that two land in one tick
  // and the step between the answered ones may need a second tick: the count
  // of exact answers below is a floor, half the targets, not a timing.) (With acceleration caps the arm catches the stream
  // over about 0.13 s and lands on a target only when one falls in every
  // tick: a busy machine or a sanitizer build decides how many. That motion
  // is tested in test_motion and tools/tests/test_motion_process.py.)
  const std::string config = edited_config("default.yaml", {{"    max_bending_accel: 200.0", "    #"},
                                                             {"    max_length_accel: 10.0", "    #"}},
                                           "rate_caps_only.yaml");
  Client c(url);
  const pid_t pid = spawn({"--config", config, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::NO_TARGET; },
                         std::chrono::seconds(5)))
      << slurp(log);
  std::vector<TargetPose> sent;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < 400; ++k) {  // 0.4 s at 1 kHz, on a schedule (a sender at the tick rate)
    sent.push_back(target_of(path(k * 1e-3)));
    c.send(sent.back(), k);
    std::this_thread::sleep_until(start + std::chrono::microseconds(1000 * (k + 1)));
  }
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 399; }, std::chrono::seconds(2)));
  const auto configs = c.configs();
  int answered_ok = 0;
  for (const auto& m : configs) {
    if (m.target_seq < 0) continue;
    ASSERT_LT(m.target_seq, 400);
    if (m.status != configuration_t::OK) continue;
    ASSERT_TRUE(reaches(configuration_of(m), sent[m.target_seq])) << m.target_seq;
    ++answered_ok;
  }
  EXPECT_GT(answered_ok, 200);  // CI saw 298 with another build beside it; 380-400 on a quiet machine
  // The daemon's own latency: from the start of the solve for a new target to
  // the publish of its answer (the wait for the tick excluded), first answers.
  std::vector<double> latency_us;
  std::int64_t seen = -1;
  for (const auto& m : configs) {
    if (m.target_seq <= seen || m.status != configuration_t::OK) continue;
    seen = m.target_seq;
    latency_us.push_back(double(m.utime - m.solve_start_utime));
  }
  std::sort(latency_us.begin(), latency_us.end());
  ASSERT_FALSE(latency_us.empty());
  const auto pct = [&](double p) { return latency_us[std::min(latency_us.size() - 1, std::size_t(p * latency_us.size()))]; };
  std::cout << "[pcc] solve-to-publish latency over " << latency_us.size() << " targets: p50 " << pct(0.5)
            << " us, p99 " << pct(0.99) << " us, max " << latency_us.back() << " us\n";
  for (const double l : latency_us) ASSERT_GE(l, 0.0);
  // The stream stopped: stale after target_timeout_s (0.25 s), still holding.
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::STALE_TARGET; },
                         std::chrono::seconds(2)));
  EXPECT_TRUE(reaches(configuration_of(c.configs().back()), sent.back()));
  // SIGTERM ends it within a second with exit code 0.
  const auto t0 = std::chrono::steady_clock::now();
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1000));
  const auto statuses = c.statuses();
  ASSERT_FALSE(statuses.empty());
  EXPECT_GE(statuses.back().targets_received, 390);
}

TEST_F(DaemonProcess, FloodLatestWinsAndTheRateHolds) {
  const std::string url = url_for(7822), log = ::testing::TempDir() + "pcc_ikd_7822.log";
  Client c(url);
  // As deployed: SCHED_FIFO for the loop (root here; the flood and this
  // client share the machine's two cores with it).
  std::vector<std::string> args = {"--config", kConfig, "--lcm-url", url};
  if (geteuid() == 0) args.insert(args.end(), {"--priority", "20"});
  const pid_t pid = spawn(args, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  // 20 000 targets a second for 2 s: batches of 20 every millisecond.
  std::int64_t seq = 0;
  RateProbe probe(geteuid() == 0 ? 20 : 0);
  const auto start = std::chrono::steady_clock::now();
  for (int ms = 0; ms < 2000; ++ms) {
    for (int j = 0; j < 20; ++j, ++seq) c.send(target_of(path(seq * 5e-5)), seq);
    std::this_thread::sleep_until(start + std::chrono::milliseconds(ms + 1));
  }
  probe.stop();
  // Latest wins: a target sent after the flood is answered at once, not after
  // the thousands queued before it (first in, first out would take 40 s at
  // 1 kHz). It is sent again every 100 ms until answered: on a busy machine
  // the kernel drops the flood's tail, and any one datagram, from a full
  // receive buffer before the daemon reads it (the last 40 of 40 000 once).
  const std::int64_t last = seq;
  bool answered = false;
  for (int attempt = 0; attempt < 10 && !answered; ++attempt) {
    c.send(target_of(path(last * 5e-5)), last);
    answered = c.wait_for([&](const configuration_t& m) { return m.target_seq == last; },
                          std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(answered) << "last answered seq " << c.configs().back().target_seq << " of " << last;
  // Reached within the caps (the stream's last goal is completed exactly).
  EXPECT_TRUE(c.wait_for([&](const configuration_t& m) { return m.target_seq == last && m.status == configuration_t::OK; },
                         std::chrono::seconds(1)));
  const auto configs = c.configs();
  EXPECT_EQ(int(configs.back().status), int(configuration_t::OK));
  EXPECT_TRUE(reaches(configuration_of(configs.back()), target_of(path(last * 5e-5))));
  // While flooded, the daemon kept answering recent targets at its rate.
  const auto statuses = c.statuses();
  ASSERT_GE(statuses.size(), 15u);
  // Rate held: the heartbeat's 0.1 s windows. This 2-core VM stalls whole
  // processes (SCHED_FIFO ones too) for tens of ms now and then, which empties
  // single windows whatever the daemon does; the flood must not slow the loop,
  // so the median window must stay at the rate.
  const status_t& first = statuses[1];
  const status_t& final = statuses.back();
  const double achieved = double(final.ticks - first.ticks) / (double(final.uptime_us - first.uptime_us) * 1e-6);
  std::vector<double> windows;
  for (std::size_t i = 2; i < statuses.size(); ++i) windows.push_back(statuses[i].rate_hz);
  std::sort(windows.begin(), windows.end());
  const double median = windows[windows.size() / 2];
  std::cout << "[pcc] flood: median 0.1 s window " << median << " Hz, lowest " << windows.front() << " Hz, "
            << achieved << " ticks/s over the run, missed ticks " << final.missed_ticks << "; the machine's floor "
            << probe.median_window_hz() << " Hz; targets received " << final.targets_received << " of " << seq << "\n";
#if !defined(PCC_SANITIZE)  // sanitizer builds run several times slower: no timing claims there
  EXPECT_GT(median, probe.gate_hz());
  // The receive thread kept up with the flood (no lock of the tick's held it
  // up). A throughput claim too: in the sanitizer builds of two test
  // commands at once the instrumented decoding fell behind, and the kernel
  // dropped a fifth of the flood (31 543 and 32 333 of 40 000 received).
  EXPECT_GE(statuses.back().targets_received, 0.9 * 40000);
#endif
  kill(pid, SIGINT);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);
}

TEST_F(DaemonProcess, GarbageOnTheTargetChannelIsCounted) {
  const std::string url = url_for(7823), log = ::testing::TempDir() + "pcc_ikd_7823.log";
  Client c(url);
  const pid_t pid = spawn({"--config", kConfig, "--lcm-url", url, "--status-rate", "50"}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  const char junk[] = "junk junk junk";
  for (int i = 0; i < 5; ++i) c.send_raw(junk, sizeof junk);
  c.send(target_of(path(0.1)), 1);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 1 && m.status == configuration_t::OK; },
                         std::chrono::seconds(1)));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(c.statuses().back().decode_failures, 5);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0);
}

TEST_F(DaemonProcess, RestartMidStream) {
  const std::string url = url_for(7824), log = ::testing::TempDir() + "pcc_ikd_7824.log";
  Client c(url);
  pid_t pid = spawn({"--config", kConfig, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  std::int64_t seq = 0;
  auto stream = [&](int n) {
    for (int k = 0; k < n; ++k, ++seq) {
      c.send(target_of(path(seq * 1e-3)), seq);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  };
  stream(200);
  kill(pid, SIGTERM);
  ASSERT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0);
  pid = spawn({"--config", kConfig, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.tick < 50 && m.status == configuration_t::NO_TARGET; },
                         std::chrono::seconds(5)));
  stream(200);
  // The last target is reached (completed within the caps after the stream stops).
  ASSERT_TRUE(c.wait_for([&](const configuration_t& m) { return m.target_seq == seq - 1 && m.status == configuration_t::OK; },
                         std::chrono::seconds(1)));
  const configuration_t last = c.configs().back();
  EXPECT_EQ(int(last.status), int(configuration_t::OK));
  EXPECT_TRUE(reaches(configuration_of(last), target_of(path((seq - 1) * 1e-3))));
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0);
}

// A stream of targets that no configuration within the limits reaches (0.43 m
// up, within the 0.44 m reach, turned a quarter about x: no chain of arcs that
// long can also turn), at the tick rate: each solve runs the whole global
// stage or stops at its time budget (and goes on off the tick), and the loop
// keeps its rate (issue #10: it fell to 400-500 Hz at ~1.2 ms a solve). The
// base point, used here before, is reachable: a closed loop of three arcs.
TEST_F(DaemonProcess, AnUnreachableStreamDoesNotSlowTheLoop) {
  const std::string url = url_for(7827), log = ::testing::TempDir() + "pcc_ikd_7827.log";
  Client c(url);
  std::vector<std::string> args = {"--config", kConfig, "--lcm-url", url};
  if (geteuid() == 0) args.insert(args.end(), {"--priority", "20"});
  const pid_t pid = spawn(args, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  TargetPose unreachable;
  unreachable.p_BT = Vec3(0.0, 0.0, 0.43);
  unreachable.q_BT = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX()));
  RateProbe probe(geteuid() == 0 ? 20 : 0);
  const auto start = std::chrono::steady_clock::now();
  for (int ms = 0; ms < 2000; ++ms) {
    c.send(unreachable, ms);
    std::this_thread::sleep_until(start + std::chrono::milliseconds(ms + 1));
  }
  probe.stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  const auto statuses = c.statuses();
  ASSERT_GE(statuses.size(), 15u);
  std::vector<double> windows;
  for (std::size_t i = 2; i < statuses.size(); ++i) windows.push_back(statuses[i].rate_hz);
  std::sort(windows.begin(), windows.end());
  const status_t& first = statuses[1];
  const status_t& final = statuses.back();
  const double seconds = double(final.uptime_us - first.uptime_us) * 1e-6;
  const double ticks_per_s = double(final.ticks - first.ticks) / seconds;
  const double ticks_and_missed = double(final.ticks + final.missed_ticks - first.ticks - first.missed_ticks) / seconds;
  double solve_max_us = 0.0;
  for (const auto& st : statuses) solve_max_us = std::max(solve_max_us, st.solve_max_us);
  std::cout << "[pcc] unreachable stream: median 0.1 s window " << windows[windows.size() / 2] << " Hz, "
            << ticks_per_s << " ticks/s, missed " << final.missed_ticks << ", refused " << final.targets_unreachable
            << ", solves over budget "
            << final.solves_over_budget << ", solve max " << solve_max_us << " us; the machine's floor "
            << probe.median_window_hz() << " Hz\n";
  // Each tick's solve stops at its budget and goes on off the tick
  // (daemon.search_beyond_budget); the targets that arrive meanwhile wait,
  // and each search ends in a refusal: dozens in 2 s (each is the whole
  // unbudgeted search, ~10 ms here, 20-50x that under the sanitizers).
  EXPECT_GE(final.targets_unreachable, 3);
  EXPECT_GE(final.solves_over_budget, final.targets_unreachable);
  EXPECT_NEAR(ticks_and_missed, 1000.0, 20.0);  // every deadline is either ticked or counted
#if !defined(PCC_SANITIZE)
  EXPECT_GT(windows[windows.size() / 2], probe.gate_hz());
  // (No bound on the longest solve here: it is wall time, and this VM
  // preempts threads for ms now and then. The budget itself is checked in
  // process by Daemon.ASolveThatRunsOutOfItsBudgetHolds.)
#endif
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);
}

// Two daemons on one bus answer every target twice: the second refuses to
// start and names the first (exit code 4).
TEST_F(DaemonProcess, ASecondDaemonOnTheBusIsRefused) {
  const std::string url = url_for(7828), log_a = ::testing::TempDir() + "pcc_ikd_7828a.log",
                    log_b = ::testing::TempDir() + "pcc_ikd_7828b.log";
  Client c(url);
  const pid_t a = spawn({"--config", kConfig, "--lcm-url", url}, log_a);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log_a);
  const std::int64_t id_a = c.configs().back().instance_id;
  EXPECT_GT(id_a, 0);
  const pid_t b = spawn({"--config", kConfig, "--lcm-url", url}, log_b);
  EXPECT_EQ(wait_exit(b, std::chrono::seconds(5)), 4) << slurp(log_b);
  EXPECT_NE(slurp(log_b).find(std::to_string(id_a)), std::string::npos) << slurp(log_b);
  EXPECT_NE(slurp(log_b).find(":" + std::to_string(a) + ":"), std::string::npos) << slurp(log_b);  // host:pid:start
  for (const auto& m : c.configs()) ASSERT_EQ(m.instance_id, id_a);  // only the first ever published
  kill(a, SIGTERM);
  EXPECT_EQ(wait_exit(a, std::chrono::milliseconds(1000)), 0);
}

// SIGPIPE, SIGUSR1 and SIGUSR2 do not kill it (under systemd a signal death
// counts as a clean exit, so the unit would not have restarted it); SIGHUP is
// a reload (DaemonProcess.LiveReload), SIGINT stops it with its shutdown line.
TEST_F(DaemonProcess, SignalsThatUsedToKillIt) {
  const std::string url = url_for(7829), log = ::testing::TempDir() + "pcc_ikd_7829.log";
  Client c(url);
  const pid_t pid = spawn({"--config", kConfig, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  for (int sig : {SIGPIPE, SIGUSR1, SIGUSR2}) kill(pid, sig);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::int64_t tick = c.configs().back().tick;
  ASSERT_TRUE(c.wait_for([&](const configuration_t& m) { return m.tick > tick + 50; }, std::chrono::seconds(2)))
      << "stopped ticking after SIGPIPE/SIGUSR1/SIGUSR2\n" << slurp(log);
  kill(pid, SIGINT);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);
  EXPECT_NE(slurp(log).find("stopped after"), std::string::npos) << slurp(log);
}

// Reproducers of issue #10 that reach the process: a stamp of INT64_MIN (a
// signed overflow that ended the sanitizer build), and configurations that
// --check-config used to pass.
TEST_F(DaemonProcess, HostileTargetsAndConfigurations) {
  const std::string url = url_for(7830), log = ::testing::TempDir() + "pcc_ikd_7830.log";
  Client c(url);
  const pid_t pid = spawn({"--config", kConfig, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  const std::vector<std::uint8_t> min_stamp = encode_target(target_of(path(0.2)), 1, INT64_MIN);
  c.send_raw(min_stamp.data(), static_cast<unsigned>(min_stamp.size()));
  // Near the initial configuration: a warm-start solve, well inside the solve
  // budget also in the sanitizer build (the daemon's budget is wall time).
  const Configuration near{{{0.05, 0.3, 0.12}, {0.04, 2.0, 0.12}, {0.03, -1.5, 0.09}}};
  c.send(target_of(near), 2);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 2 && m.status == configuration_t::OK; },
                         std::chrono::seconds(2)))
      << slurp(log);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);

  const std::string text = slurp(kConfig);
  auto check = [&](const std::string& yaml, const std::vector<std::string>& extra = {},
                   const char* env_url = nullptr) {
    const std::string path = ::testing::TempDir() + "pcc_hostile.yaml";
    std::ofstream(path) << yaml;
    std::vector<std::string> args = {"--config", path, "--check-config"};
    args.insert(args.end(), extra.begin(), extra.end());
    if (env_url) setenv("LCM_DEFAULT_URL", env_url, 1);
    const int rc = wait_exit(spawn(args, log), std::chrono::seconds(5));
    unsetenv("LCM_DEFAULT_URL");
    return rc;
  };
  std::string channel = text;
  channel.replace(channel.find("target: PCC_TARGET"), 18, "target: '['");
  EXPECT_EQ(check(channel), 3) << slurp(log);
  EXPECT_NE(slurp(log).find("daemon.channels.target"), std::string::npos);
  EXPECT_EQ(check(text, {"--lcm-url", "file:///tmp/pcc_overwritten?mode=w"}), 3);
  EXPECT_NE(slurp(log).find("not accepted"), std::string::npos);
  EXPECT_EQ(check(text, {}, "file:///tmp/pcc_overwritten?mode=w"), 3);  // LCM_DEFAULT_URL is checked too
  EXPECT_EQ(check("? {a: 1}\n: 2\n"), 3);
  EXPECT_EQ(check(text, {"--rate", "1e-11"}), 3);
  EXPECT_EQ(check(text, {"--status-rate", "1e-5"}), 3);
  struct stat st {};
  EXPECT_NE(stat("/tmp/pcc_overwritten", &st), 0) << "a file:// URL wrote a file";
}

// Soak (off by default; test_daemon_process --soak=SECONDS): a 1 kHz stream for
// that long; RSS and open file descriptors are flat, and every deadline is
// either a tick or a counted miss.
TEST_F(DaemonProcess, Soak) {
  if (soak_seconds() <= 0.0) GTEST_SKIP() << "soak off (--soak=SECONDS)";
  const std::string url = url_for(7831), log = ::testing::TempDir() + "pcc_ikd_7831.log";
  Client c(url);
  const pid_t pid = spawn({"--config", kConfig, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  auto rss_kb = [&] {
    std::ifstream f("/proc/" + std::to_string(pid) + "/status");
    std::string key;
    long value = -1;
    while (f >> key)
      if (key == "VmRSS:" && (f >> value)) break;
    return value;
  };
  auto fds = [&] {
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/fd")) (void)e, ++n;
    return n;
  };
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const long rss0 = rss_kb();
  const int fds0 = fds();
  const auto start = std::chrono::steady_clock::now();
  const auto end = start + std::chrono::milliseconds(static_cast<long>(soak_seconds() * 1000));
  for (std::int64_t k = 0; std::chrono::steady_clock::now() < end; ++k) {
    c.send(target_of(path(k * 1e-3)), k);
    std::this_thread::sleep_until(start + std::chrono::milliseconds(k + 1));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const long rss1 = rss_kb();
  const int fds1 = fds();
  const auto statuses = c.statuses();
  ASSERT_GE(statuses.size(), 3u);
  const status_t& s = statuses.back();
  const double deadlines = double(s.ticks + s.missed_ticks);
  const double expected = double(s.uptime_us) * 1e-3;  // 1 kHz
  std::cout << "[pcc] soak " << soak_seconds() << " s: RSS " << rss0 << " -> " << rss1 << " kB, fds " << fds0 << " -> "
            << fds1 << ", ticks " << s.ticks << " + missed " << s.missed_ticks << " over " << s.uptime_us * 1e-6
            << " s\n";
  EXPECT_LE(rss1, rss0 + 1024);  // flat within 1 MB
  EXPECT_EQ(fds1, fds0);
  EXPECT_NEAR(deadlines, expected, 2.0 + 1e-3 * expected);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);
}

// The tendon robot over LCM: both channels recorded and checked against each
// other: every actuator_command_t holds the model's map of the configuration_t
// of its tick, and no tick's change exceeds the caps.
TEST_F(DaemonProcess, ActuatorCommandsMatchThePublishedConfigurations) {
  const std::string tendon = std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml";
  const Config cfg = load_config_file(tendon);
  const std::string url = url_for(7833), log = ::testing::TempDir() + "pcc_ikd_7833.log";
  Client c(url);
  const pid_t pid = spawn({"--config", tendon, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  for (int k = 0; k < 300; ++k) {
    c.send(target_of(path(k * 1e-3)), k);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 299 && m.status == configuration_t::OK; },
                         std::chrono::seconds(3)))
      << slurp(log);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0);
  const auto configs = c.configs();
  const auto acts = c.actuators();
  std::map<std::int64_t, const configuration_t*> by_tick;
  for (const auto& m : configs) by_tick[m.tick] = &m;
  int matched = 0, moving = 0;
  const double dt = 1.0 / cfg.daemon.rate_hz;
  const configuration_t* prev = nullptr;
  for (const auto& a : acts) {
    const auto it = by_tick.find(a.tick);
    if (it == by_tick.end()) continue;  // its configuration_t was lost on the way (UDP)
    const configuration_t& m = *it->second;
    ASSERT_EQ(a.count, 9);
    ASSERT_EQ(a.status, m.status);
    ASSERT_EQ(a.instance_id, m.instance_id);
    ActuatorValues v;
    actuator_forward(cfg.actuators, cfg.robot, configuration_of(m), &v);
    for (int j = 0; j < 9; ++j) {
      ASSERT_NEAR(a.length[j], v.length[j], 1e-15) << "tick " << a.tick;
      ASSERT_NEAR(a.displacement[j], v.displacement[j], 1e-15);
    }
    if (prev && m.tick == prev->tick + 1) {
      const ConfigurationChange d = largest_change(configuration_of(*prev), configuration_of(m));
      ASSERT_LE(d.bending, cfg.daemon.motion.max_bending_rate * dt + 1e-12) << "tick " << m.tick;
      ASSERT_LE(d.length, cfg.daemon.motion.max_length_rate * dt + 1e-12);
    }
    prev = &m;
    moving += m.status == configuration_t::MOVING;
    ++matched;
  }
  EXPECT_GT(matched, 300);
  EXPECT_GT(moving, 0);  // the start from the straight pose was slewed
  const auto statuses = c.statuses();
  ASSERT_FALSE(statuses.empty());
  EXPECT_EQ(statuses.back().actuator_names.substr(0, 14), "t1.1,t1.2,t1.3");
}

// --version, and the start-up line names the LCM URL actually opened.
TEST_F(DaemonProcess, VersionAndTheLcmUrlInUse) {
  FILE* p = popen((kDaemon + " --version").c_str(), "r");
  ASSERT_NE(p, nullptr);
  char line[256] = {0};
  ASSERT_NE(std::fgets(line, sizeof line, p), nullptr);
  EXPECT_EQ(pclose(p), 0);
  EXPECT_EQ(std::string(line), std::string("pcc-ikd ") + PCC_VERSION + "\n");
  const std::string log = ::testing::TempDir() + "pcc_ikd_url.log";
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--check-config", "--lcm-url", url_for(7826)}, log),
                      std::chrono::seconds(5)), 0);
  EXPECT_NE(slurp(log).find("LCM " + url_for(7826) + " (configured)"), std::string::npos) << slurp(log);
  setenv("LCM_DEFAULT_URL", "memq://", 1);
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--check-config"}, log), std::chrono::seconds(5)), 0);
  unsetenv("LCM_DEFAULT_URL");
  EXPECT_NE(slurp(log).find("LCM memq:// (LCM_DEFAULT_URL)"), std::string::npos) << slurp(log);
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--check-config"}, log), std::chrono::seconds(5)), 0);
  EXPECT_NE(slurp(log).find("LCM udpm://239.255.76.67:7667?ttl=0 (LCM's default)"), std::string::npos) << slurp(log);
}

TEST_F(DaemonProcess, BadConfigurationsAndFlagsExitNonZero) {
  const std::string bad = ::testing::TempDir() + "pcc_bad.yaml";
  std::string text = slurp(kConfig);
  text.replace(text.find("status_rate_hz"), 14, "statu_rate_hz");
  std::ofstream(bad) << text;
  const std::string log = ::testing::TempDir() + "pcc_ikd_bad.log";
  // Exit codes: 3 a bad configuration, 2 a bad command line, 1 a run-time failure.
  EXPECT_EQ(wait_exit(spawn({"--config", bad}, log), std::chrono::seconds(5)), 3);
  EXPECT_NE(slurp(log).find("daemon.statu_rate_hz"), std::string::npos) << slurp(log);
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--rate", "fast"}, log), std::chrono::seconds(5)), 2);
  EXPECT_NE(slurp(log).find("--rate needs a decimal number"), std::string::npos) << slurp(log);
  // Reproducer of issue #10, item 9: hexadecimal was read as 16 Hz.
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--rate", "0x10", "--check-config"}, log), std::chrono::seconds(5)), 2);
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--rate", "-5"}, log), std::chrono::seconds(5)), 3);
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--bogus"}, log), std::chrono::seconds(5)), 2);
  EXPECT_EQ(wait_exit(spawn({}, log), std::chrono::seconds(5)), 2);
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--check-config"}, log), std::chrono::seconds(5)), 0);
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--lcm-url", "bogus://nowhere"}, log), std::chrono::seconds(5)), 3);
  // Real-time settings that cannot be applied are loud run-time errors (systemd retries those).
  EXPECT_EQ(wait_exit(spawn({"--config", kConfig, "--cpu", "4000", "--lcm-url", url_for(7825)}, log),
                      std::chrono::seconds(5)),
            1);
  EXPECT_NE(slurp(log).find("sched_setaffinity"), std::string::npos) << slurp(log);
}

// Issue #18: the measured start, from a bent configuration, with a fake
// driver that follows the commands; then the driver stops publishing, and
// later lags on one tendon: FAULT each time, within daemon.measured.timeout_s
// (0.1 s) of the cause, and RESET clears it once the cause is gone.
TEST_F(DaemonProcess, MeasuredStartAndTheDriversWatched) {
  const std::string url = url_for(7840), log = ::testing::TempDir() + "pcc_ikd_7840.log";
  const std::string cfg_path = edited_config("tendon.yaml", {{"initial: straight", "initial: measured"}}, "measured.yaml");
  const Config cfg = load_config_file(cfg_path);
  Client c(url);
  const pid_t pid = spawn({"--config", cfg_path, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::WAITING_FOR_STATE; },
                         std::chrono::seconds(5)))
      << slurp(log);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_TRUE(c.actuators().empty()) << "an actuator command before any measured state";
  c.send(target_of(path(0.0)), 1);  // not acted on while waiting
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(int(c.configs().back().status), int(configuration_t::WAITING_FOR_STATE));

  const Configuration bent{{{0.5, 0.3, 0.12}, {0.4, -1.0, 0.11}, {0.3, 2.0, 0.09}}};
  ActuatorValues v;
  actuator_forward(cfg.actuators, cfg.robot, bent, &v);
  const std::vector<double> measured(v.length.begin(), v.length.begin() + v.count);
  FakeDriver driver(url, measured);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::NO_TARGET; },
                         std::chrono::seconds(2)))
      << slurp(log);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const std::vector<actuator_command_t> first = c.actuators();
  ASSERT_FALSE(first.empty());
  double worst = 0.0;
  for (int j = 0; j < v.count; ++j) worst = std::max(worst, std::abs(first.front().length[j] - measured[j]));
  EXPECT_LE(worst, 1e-9) << "the first command is not the measured state";
  const Configuration started = configuration_of(c.configs().back());
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(started[i].theta, bent[i].theta, 1e-9);
    EXPECT_NEAR(started[i].length, bent[i].length, 1e-9);
  }
  // Running from there: a target near the bent pose is reached (slewed within the caps).
  Configuration near = bent;
  near[0].theta += 0.05;
  c.send(target_of(near), 2);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 2 && m.status == configuration_t::OK; },
                         std::chrono::seconds(2)));

  // The driver stops publishing: FAULT, measured on the daemon's clock from the last state sent.
  driver.pause();
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::FAULT; },
                         std::chrono::seconds(2)))
      << slurp(log);
  std::int64_t fault_utime = 0;
  for (const configuration_t& m : c.configs())
    if (m.status == configuration_t::FAULT) {
      fault_utime = m.utime;
      break;
    }
  const double stale_delay_s = double(fault_utime - driver.last_sent_utime()) * 1e-6;
  std::cout << "[pcc] FAULT " << stale_delay_s << " s after the last actuator state (timeout_s 0.1)\n";
  EXPECT_GE(stale_delay_s, 0.1);
#if !defined(PCC_SANITIZE)  // the window is the daemon's; how late it notices is this machine's load
  EXPECT_LE(stale_delay_s, 0.1 + 0.25);
#endif
  std::this_thread::sleep_for(std::chrono::milliseconds(150));  // a heartbeat with the fault
  EXPECT_NE(c.statuses().back().fault.find("old"), std::string::npos) << c.statuses().back().fault;
  EXPECT_EQ(int(c.statuses().back().mode), int(configuration_t::FAULT));
  const std::size_t commands_before = c.actuators().size();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_GT(c.actuators().size(), commands_before) << "FAULT holds the last command (it keeps publishing it)";
  EXPECT_EQ(c.actuators().back().length, c.actuators()[commands_before].length);

  // RESET while the cause remains: still FAULT. Then the driver is back: RESET -> DISABLED, ENABLE -> running.
  c.send_command(command_t::RESET);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(int(c.configs().back().status), int(configuration_t::FAULT));
  driver.resume();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  c.send_command(command_t::RESET);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::DISABLED; },
                         std::chrono::seconds(1)))
      << slurp(log);
  c.send_command(command_t::ENABLE);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::NO_TARGET; },
                         std::chrono::seconds(1)));

  // The driver lags 20 mm on t1.2 (max_tracking_error 10 mm): FAULT naming it after the 0.1 s window.
  const std::int64_t lag_start = wall_utime();
  driver.set_offset(1, 0.02);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::FAULT; },
                         std::chrono::seconds(2)))
      << slurp(log);
  for (const configuration_t& m : c.configs())
    if (m.status == configuration_t::FAULT && m.utime > lag_start) {
      fault_utime = m.utime;
      break;
    }
  const double lag_delay_s = double(fault_utime - lag_start) * 1e-6;
  std::cout << "[pcc] FAULT " << lag_delay_s << " s after the driver began to lag (window 0.1 s)\n";
  EXPECT_GE(lag_delay_s, 0.1);
#if !defined(PCC_SANITIZE)  // the window is the daemon's; how late it notices is this machine's load
  EXPECT_LE(lag_delay_s, 0.1 + 0.25);
#endif
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  EXPECT_NE(c.statuses().back().fault.find("t1.2 is 20.00 mm from its command"), std::string::npos)
      << c.statuses().back().fault;
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);
  const std::string text = slurp(log);
  EXPECT_NE(text.find("mode WAITING_FOR_STATE -> RUNNING: started from the measured state"), std::string::npos) << text;
  EXPECT_NE(text.find("mode FAULT -> DISABLED: RESET received: restarted from the measured state"), std::string::npos)
      << text;
}

// A measured state that no configuration within the limits has is refused
// with FAULT, and no command is sent: two drivers' cables swapped (nine
// tendons determine a configuration exactly, here one outside the limits),
// and, with a fourth tendon on segment 1, one length 10 mm off (lengths that
// fit no configuration: the least-squares residual).
TEST_F(DaemonProcess, AMeasuredStateThatFitsNoConfigurationIsAFault) {
  const std::string four_tendons = "angles: [0, 90, 180, 270]\n      names: [t1.1, t1.2, t1.3, t1.4]";
  const struct {
    std::string name;
    std::vector<std::pair<std::string, std::string>> edits;
    const char* fault;
  } cases[] = {
      {"swapped.yaml", {{"initial: straight", "initial: measured"}}, "outside the limits"},
      {"misfit.yaml",
       {{"initial: straight", "initial: measured"}, {"angles: [0, 120, 240]\n      names: [t1.1, t1.2, t1.3]", four_tendons}},
       "fit no configuration"},
  };
  int port = 7841;
  for (const auto& k : cases) {
    const std::string url = url_for(port), log = ::testing::TempDir() + "pcc_ikd_" + std::to_string(port++) + ".log";
    const std::string cfg_path = edited_config("tendon.yaml", k.edits, k.name);
    const Config cfg = load_config_file(cfg_path);
    Client c(url);
    const pid_t pid = spawn({"--config", cfg_path, "--lcm-url", url}, log);
    ActuatorValues v;
    actuator_forward(cfg.actuators, cfg.robot, cfg.robot.initial, &v);
    std::vector<double> measured(v.length.begin(), v.length.begin() + v.count);
    if (cfg.actuators.count == 9) {
      std::swap(measured[0], measured[4]);
      measured[0] += 0.01;
    } else {
      measured[0] += 0.01;
    }
    FakeDriver driver(url, measured);
    ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::FAULT; },
                           std::chrono::seconds(5)))
        << slurp(log);
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    EXPECT_TRUE(c.actuators().empty()) << k.name << ": a command from a state that fits no configuration";
    ASSERT_FALSE(c.statuses().empty());
    EXPECT_NE(c.statuses().back().fault.find(k.fault), std::string::npos) << c.statuses().back().fault;
    kill(pid, SIGTERM);
    EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0);
  }
}

// daemon.require_enable: nothing moves before ENABLE (a target sent before it
// is never acted on); DISABLE holds; ESTOP holds at once and latches through
// ENABLE until RESET, after which it is DISABLED. Every transition is counted
// and logged.
TEST_F(DaemonProcess, NothingMovesBeforeEnableAndEstopLatchesUntilReset) {
  const std::string url = url_for(7844), log = ::testing::TempDir() + "pcc_ikd_7844.log";
  const std::string cfg_path =
      edited_config("default.yaml", {{"  rate_hz: 1000\n", "  rate_hz: 1000\n  require_enable: true\n"}}, "enable.yaml");
  Client c(url);
  const pid_t pid = spawn({"--config", cfg_path, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::DISABLED; },
                         std::chrono::seconds(5)))
      << slurp(log);
  const Configuration start = configuration_of(c.configs().back());
  c.send(target_of(path(0.0)), 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  for (const configuration_t& m : c.configs()) {
    EXPECT_EQ(int(m.status), int(configuration_t::DISABLED));
    EXPECT_EQ(configuration_of(m)[0].theta, start[0].theta);
  }
  c.send_command(command_t::ENABLE);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::NO_TARGET; },
                         std::chrono::seconds(1)));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(int(c.configs().back().status), int(configuration_t::NO_TARGET)) << "the target sent before ENABLE was acted on";
  c.send(target_of(path(0.01)), 2);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 2 && m.status == configuration_t::OK; },
                         std::chrono::seconds(3)));

  // ESTOP in the middle of a slew: held at once.
  c.send(target_of(path(0.5)), 3);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 3 && m.status == configuration_t::MOVING; },
                         std::chrono::seconds(1)));
  c.send_command(command_t::ESTOP);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::ESTOP; },
                         std::chrono::seconds(1)));
  const Configuration stopped = configuration_of(c.configs().back());
  c.send_command(command_t::ENABLE);
  c.send(target_of(path(0.6)), 4);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const auto configs = c.configs();
  EXPECT_EQ(int(configs.back().status), int(configuration_t::ESTOP)) << "ENABLE cleared a latched ESTOP";
  EXPECT_EQ(configuration_of(configs.back())[0].theta, stopped[0].theta) << "moved in ESTOP";
  EXPECT_NE(c.statuses().back().last_error.find("ENABLE ignored in ESTOP"), std::string::npos)
      << c.statuses().back().last_error;
  c.send_command(command_t::RESET);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::DISABLED; },
                         std::chrono::seconds(1)));
  c.send_command(command_t::ENABLE);
  c.send(target_of(path(0.6)), 5);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 5 && m.status == configuration_t::OK; },
                         std::chrono::seconds(3)));
  c.send_command(command_t::DISABLE);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.status == configuration_t::DISABLED; },
                         std::chrono::seconds(1)));
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  // DISABLED->RUNNING, RUNNING->ESTOP, ESTOP->DISABLED, DISABLED->RUNNING, RUNNING->DISABLED
  EXPECT_EQ(c.statuses().back().mode_transitions, 5);
  EXPECT_EQ(c.statuses().back().commands_received, 6);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0);
  const std::string text = slurp(log);
  for (const char* line : {"mode DISABLED -> RUNNING: ENABLE received", "mode RUNNING -> ESTOP: ESTOP received",
                           "mode ESTOP -> DISABLED: RESET received", "mode RUNNING -> DISABLED: DISABLE received"})
    EXPECT_NE(text.find(line), std::string::npos) << line << "\n" << text;
}

// Issue #18: two arms on one bus (config/arm_left.yaml, arm_right.yaml: the
// same lcm_url, channels with their own prefixes). Both run, neither takes
// the other for a second instance of itself, each answers only its own
// targets, and neither sees a foreign publisher.
TEST_F(DaemonProcess, TwoArmsOnOneBus) {
  const std::string url = url_for(7845);
  const std::string left_log = ::testing::TempDir() + "pcc_ikd_left.log",
                    right_log = ::testing::TempDir() + "pcc_ikd_right.log";
  Client left(url, "LEFT_"), right(url, "RIGHT_");
  const pid_t l = spawn({"--config", std::string(PCC_SOURCE_DIR) + "/config/arm_left.yaml", "--lcm-url", url}, left_log);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the left one is publishing when the right one starts
  const pid_t r = spawn({"--config", std::string(PCC_SOURCE_DIR) + "/config/arm_right.yaml", "--lcm-url", url}, right_log);
  ASSERT_TRUE(left.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(left_log);
  ASSERT_TRUE(right.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(right_log);
  Configuration a = path(0.0), b = path(0.0);
  a[0].theta += 0.01;
  b[2].theta += 0.02;
  left.send(target_of(a), 11);
  right.send(target_of(b), 22);
  ASSERT_TRUE(left.wait_for([](const configuration_t& m) { return m.target_seq == 11 && m.status == configuration_t::OK; },
                            std::chrono::seconds(3)))
      << slurp(left_log);
  ASSERT_TRUE(right.wait_for([](const configuration_t& m) { return m.target_seq == 22 && m.status == configuration_t::OK; },
                             std::chrono::seconds(3)))
      << slurp(right_log);
  EXPECT_TRUE(reaches(configuration_of(left.configs().back()), target_of(a)));
  EXPECT_TRUE(reaches(configuration_of(right.configs().back()), target_of(b)));
  for (const configuration_t& m : left.configs()) EXPECT_NE(m.target_seq, 22);
  for (const configuration_t& m : right.configs()) EXPECT_NE(m.target_seq, 11);
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  EXPECT_EQ(left.statuses().back().foreign_messages, 0);
  EXPECT_EQ(right.statuses().back().foreign_messages, 0);
  EXPECT_NE(left.configs().back().instance_id, right.configs().back().instance_id);
  kill(l, SIGTERM);
  kill(r, SIGTERM);
  EXPECT_EQ(wait_exit(l, std::chrono::milliseconds(1000)), 0) << slurp(left_log);
  EXPECT_EQ(wait_exit(r, std::chrono::milliseconds(1000)), 0) << slurp(right_log);
}

// Issue #18: SIGHUP re-reads the file and applies it at a tick boundary: a
// lower bending-rate cap slows the next slew; a broken file, a change of what
// cannot change while running (rate_hz), and limits that the held
// configuration violates are refused with a message while the old
// configuration runs on; status_t counts both.
TEST_F(DaemonProcess, LiveReload) {
  const std::string url = url_for(7846), log = ::testing::TempDir() + "pcc_ikd_7846.log";
  const std::string base = slurp(kConfig);
  const std::string cfg_file = ::testing::TempDir() + "pcc_reload.yaml";
  std::ofstream(cfg_file) << base;
  Client c(url);
  const pid_t pid = spawn({"--config", cfg_file, "--lcm-url", url, "--status-rate", "50"}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  // The largest bending step per tick of segment 1 while slewing to `to` (seq).
  auto slew = [&](const Configuration& to, std::int64_t seq) {
    const std::size_t from = c.configs().size();
    c.send(target_of(to), seq);
    EXPECT_TRUE(c.wait_for([&](const configuration_t& m) { return m.target_seq == seq && m.status == configuration_t::OK; },
                           std::chrono::seconds(5)))
        << slurp(log);
    const auto configs = c.configs();
    double worst = 0.0;
    for (std::size_t k = std::max<std::size_t>(from, 1); k < configs.size(); ++k) {
      if (configs[k].tick != configs[k - 1].tick + 1) continue;  // a dropped datagram in between
      const BendingCoords a = to_bending(configuration_of(configs[k - 1])[0]), b = to_bending(configuration_of(configs[k])[0]);
      worst = std::max(worst, (a.b - b.b).norm());
    }
    return worst;
  };
  Configuration q = path(0.0);
  q[0].theta = 0.3;
  const double before = slew(q, 1);
  EXPECT_LE(before, 0.010 + 1e-12);
  EXPECT_GT(before, 0.008);
  // A lower cap: applied.
  std::string slower = base;
  slower.replace(slower.find("max_bending_rate: 10.0"), 22, "max_bending_rate: 4.0");
  std::ofstream(cfg_file) << slower;
  kill(pid, SIGHUP);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::milliseconds(100)));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_FALSE(c.statuses().empty());
  EXPECT_EQ(c.statuses().back().reloads, 1) << slurp(log);
  q[0].theta = 0.6;
  const double after = slew(q, 2);
  EXPECT_LE(after, 0.004 + 1e-12) << "the new cap was not applied";
  EXPECT_GT(after, 0.003);
  // Refused: a broken file, a changed rate, limits the held configuration violates.
  // Each is written, signalled, then the n-th refusal and its message checked.
  auto refused = [&](const std::string& text, std::int64_t n, const char* message) {
    std::ofstream(cfg_file) << text;
    kill(pid, SIGHUP);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    EXPECT_EQ(c.statuses().back().reload_failures, n) << message;
    EXPECT_NE(c.statuses().back().last_error.find(message), std::string::npos) << c.statuses().back().last_error;
  };
  refused(base.substr(0, base.find("solver:")) + "solver:\n  weigths: {bending: 1}\n", 1, "solver.weigths");
  std::string rate = slower;
  rate.replace(rate.find("rate_hz: 1000"), 13, "rate_hz: 500");
  refused(rate, 2, "daemon.rate_hz cannot change while running");
  std::string home_channel = slower;  // a channel: the subscriptions cannot follow
  home_channel.replace(home_channel.find("status: PCC_STATUS}"), 19,
                       "status: PCC_STATUS, configuration_target: PCC_HOME}");
  refused(home_channel, 3, "daemon.channels cannot change while running");
  std::string tight = slower;  // theta_max 0.4 on segment 1, which holds 0.6
  tight.replace(tight.find("theta_max: 3.14159"), 18, "theta_max: 0.4");
  refused(tight, 4, "violates the new limits of segment 1");
  // The old configuration (the 4 rad/s cap) runs on.
  q[0].theta = 0.9;
  EXPECT_LE(slew(q, 3), 0.004 + 1e-12);
  EXPECT_EQ(c.statuses().back().reloads, 1);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);
  const std::string text = slurp(log);
  EXPECT_NE(text.find("reload: daemon.motion.max_bending_rate 10 -> 4"), std::string::npos) << text;
  EXPECT_NE(text.find("reload: applied at a tick boundary"), std::string::npos) << text;
}

// Issue #18: homing. A configuration target (straight at nominal lengths)
// takes the arm there within the caps, exactly; one outside the limits is
// refused and names the limit.
TEST_F(DaemonProcess, AConfigurationTargetHomesTheArmWithinTheCaps) {
  const std::string url = url_for(7847), log = ::testing::TempDir() + "pcc_ikd_7847.log";
  const std::string tendon = std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml";
  const Config cfg = load_config_file(tendon);
  Client c(url);
  const pid_t pid = spawn({"--config", tendon, "--lcm-url", url}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  const Configuration bent{{{0.5, 0.3, 0.12}, {0.4, -1.0, 0.11}, {0.3, 2.0, 0.09}}};
  c.send(target_of(bent), 1);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 1 && m.status == configuration_t::OK; },
                         std::chrono::seconds(5)));
  const std::size_t from = c.configs().size();
  const Configuration home = straight_configuration(cfg.robot);
  c.send_configuration(home, 2);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) { return m.target_seq == 2 && m.status == configuration_t::OK; },
                         std::chrono::seconds(5)))
      << slurp(log);
  const auto configs = c.configs();
  int moving = 0;
  double worst = 0.0;
  for (std::size_t k = from; k < configs.size(); ++k) {
    moving += configs[k].status == configuration_t::MOVING;
    if (configs[k].tick == configs[k - 1].tick + 1)
      for (int i = 0; i < 3; ++i)
        worst = std::max(worst, (to_bending(configuration_of(configs[k])[i]).b - to_bending(configuration_of(configs[k - 1])[i]).b).norm());
  }
  EXPECT_GT(moving, 10) << "not slewed";
  EXPECT_LE(worst, cfg.daemon.motion.max_bending_rate / cfg.daemon.rate_hz + 1e-12);
  const Configuration arrived = configuration_of(configs.back());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(arrived[i].theta, home[i].theta);
    EXPECT_EQ(arrived[i].length, home[i].length);
  }
  Configuration beyond = home;
  beyond[1].length = 0.2;  // length_max 0.16
  c.send_configuration(beyond, 3);
  ASSERT_TRUE(c.wait_for([](const configuration_t& m) {
    return m.target_seq == 3 && m.status == configuration_t::NO_SOLUTION_IN_LIMITS;
  }, std::chrono::seconds(2)));
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  EXPECT_NE(c.statuses().back().last_error.find("segment 2"), std::string::npos) << c.statuses().back().last_error;
  EXPECT_EQ(configuration_of(c.configs().back())[1].length, home[1].length) << "moved towards a refused goal";
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);
}

// Issue #18, over LCM: 200 configuration_t on the daemon's own channel that
// carry its own instance_id but that it did not send are counted as foreign
// and named; its own 1 kHz output never is.
TEST_F(DaemonProcess, ASpoofWithOurOwnInstanceIdIsCounted) {
  const std::string url = url_for(7848), log = ::testing::TempDir() + "pcc_ikd_7848.log";
  Client c(url);
  const pid_t pid = spawn({"--config", kConfig, "--lcm-url", url, "--status-rate", "50"}, log);
  ASSERT_TRUE(c.wait_for([](const configuration_t&) { return true; }, std::chrono::seconds(5))) << slurp(log);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_FALSE(c.statuses().empty());
  EXPECT_EQ(c.statuses().back().foreign_messages, 0) << "its own output counted as foreign";
  configuration_t spoof = c.configs().back();
  lcm::LCM spoofer(url);
  for (int k = 0; k < 200; ++k) {
    spoof.tick += 1000000;
    spoof.theta[0] = 0.001 * k;
    spoofer.publish("PCC_CONFIGURATION", &spoof);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const status_t st = c.statuses().back();
  // Every one that arrived (a busy kernel may drop a datagram), and nothing of its own.
  EXPECT_LE(st.foreign_messages, 200);
  EXPECT_GE(st.foreign_messages, 190);
  EXPECT_EQ(st.foreign_instance_id, st.instance_id);
  EXPECT_NE(st.last_error.find("with our own instance_id"), std::string::npos) << st.last_error;
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid, std::chrono::milliseconds(1000)), 0) << slurp(log);
}

}  // namespace
}  // namespace pcc::test
