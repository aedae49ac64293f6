// pcc-ikd: the fixed-rate LCM inverse-kinematics daemon.
#include <lcm/lcm-cpp.hpp>
#include <pcc/config.hpp>

#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>
#include <type_traits>
#include <vector>

#include "daemon.hpp"

namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

void on_signal(int) { g_stop.store(true); }

const char* kUsage =
    "usage: pcc-ikd --config FILE [options]\n"
    "\n"
    "Subscribes to target poses (pcc.target_pose_t) and publishes, every tick, the\n"
    "minimal-change three-segment configuration (pcc.configuration_t) and a\n"
    "heartbeat (pcc.status_t). Command-line options override the file's daemon section.\n"
    "\n"
    "  --config FILE           YAML configuration (robot, solver, daemon)\n"
    "  --check-config          validate the configuration, print it, and exit\n"
    "  --lcm-url URL           LCM provider URL (\"\" = LCM's default)\n"
    "  --rate HZ               tick rate [Hz]\n"
    "  --status-rate HZ        heartbeat rate [Hz]\n"
    "  --target-timeout S      age after which a target is stale [s]\n"
    "  --priority P            SCHED_FIFO priority 1..99 (0: not requested)\n"
    "  --cpu N                 pin the loop to CPU N (-1: not requested)\n"
    "  --lock-memory           mlockall the process\n"
    "  --version               print the version and exit\n"
    "  -h, --help              this help\n";

// The URL LCM will open for `configured`: "" means $LCM_DEFAULT_URL, else LCM's
// built-in default (liblcm 1.5.3). `source` says which, for the start-up line.
std::string resolve_lcm_url(const std::string& configured, const char** source) {
  if (!configured.empty()) return *source = "configured", configured;
  if (const char* env = std::getenv("LCM_DEFAULT_URL"); env && *env) return *source = "LCM_DEFAULT_URL", env;
  return *source = "LCM's default", "udpm://239.255.76.67:7667?ttl=0";
}

// A whole-string number for a command-line flag (stod / stoi), else an error naming the flag.
template <typename T>
T parse_number(const std::string& flag, const std::string& v) {
  std::size_t used = 0;
  T x{};
  try {
    if constexpr (std::is_same_v<T, int>) {
      x = std::stoi(v, &used);
    } else {
      x = std::stod(v, &used);
    }
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || v.empty())
    throw pcc::ConfigError(flag + (std::is_same_v<T, int> ? " needs an integer" : " needs a number") + ", got '" + v +
                           "'");
  return x;
}

void apply_realtime(const pcc::DaemonConfig& d) {
  // Each setting is applied only when asked for, and failing is an error.
  if (d.realtime_lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    throw std::runtime_error(std::string("daemon.realtime.lock_memory: mlockall failed: ") + std::strerror(errno) +
                             " (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity)");
  if (d.realtime_cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(d.realtime_cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0)
      throw std::runtime_error("daemon.realtime.cpu = " + std::to_string(d.realtime_cpu) +
                               ": sched_setaffinity failed: " + std::strerror(errno));
  }
  if (d.realtime_priority > 0) {
    sched_param p{};
    p.sched_priority = d.realtime_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
      throw std::runtime_error("daemon.realtime.priority = " + std::to_string(d.realtime_priority) +
                               ": sched_setscheduler(SCHED_FIFO) failed: " + std::strerror(errno) +
                               " (needs CAP_SYS_NICE or LimitRTPRIO)");
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string config_path;
  bool check_only = false;
  pcc::Config cfg;
  try {
    std::vector<std::pair<std::string, std::string>> overrides;
    bool lock_memory = false;
    for (std::size_t i = 0; i < args.size(); ++i) {
      const std::string& a = args[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= args.size()) throw pcc::ConfigError(a + " needs a value");
        return args[++i];
      };
      if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return 0;
      } else if (a == "--version") {
        std::cout << "pcc-ikd " << PCC_VERSION << "\n";
        return 0;
      } else if (a == "--config") {
        config_path = value();
      } else if (a == "--check-config") {
        check_only = true;
      } else if (a == "--lock-memory") {
        lock_memory = true;
      } else if (a == "--lcm-url" || a == "--rate" || a == "--status-rate" || a == "--target-timeout" ||
                 a == "--priority" || a == "--cpu") {
        overrides.emplace_back(a, value());
      } else {
        std::cerr << "pcc-ikd: unknown option '" << a << "'\n" << kUsage;
        return 2;
      }
    }
    if (config_path.empty()) {
      std::cerr << "pcc-ikd: --config FILE is required (see config/default.yaml)\n";
      return 2;
    }
    cfg = pcc::load_config_file(config_path);
    pcc::DaemonConfig& d = cfg.daemon;
    for (const auto& [flag, v] : overrides) {
      if (flag == "--lcm-url") d.lcm_url = v;
      if (flag == "--rate") d.rate_hz = parse_number<double>(flag, v);
      if (flag == "--status-rate") d.status_rate_hz = parse_number<double>(flag, v);
      if (flag == "--target-timeout") d.target_timeout_s = parse_number<double>(flag, v);
      if (flag == "--priority") d.realtime_priority = parse_number<int>(flag, v);
      if (flag == "--cpu") d.realtime_cpu = parse_number<int>(flag, v);
    }
    if (lock_memory) d.realtime_lock_memory = true;
    pcc::validate_daemon_config(d);
  } catch (const pcc::ConfigError& e) {
    std::cerr << "pcc-ikd: " << e.what() << "\n";
    return 1;
  }
  const char* url_source = "";
  cfg.daemon.lcm_url = resolve_lcm_url(cfg.daemon.lcm_url, &url_source);
  const pcc::DaemonConfig& d = cfg.daemon;
  std::cerr << "pcc-ikd " << PCC_VERSION << ": config " << config_path << ": rate " << d.rate_hz << " Hz, status "
            << d.status_rate_hz << " Hz, target timeout " << d.target_timeout_s << " s, LCM " << d.lcm_url << " ("
            << url_source << "), channels "
            << d.channel_target << " -> " << d.channel_configuration << ", " << d.channel_status << "\n";
  if (check_only) {
    std::cout << "pcc-ikd: configuration OK\n";
    return 0;
  }
  try {
    lcm::LCM lcm(d.lcm_url);
    if (!lcm.good()) throw std::runtime_error("cannot create LCM for lcm_url '" + d.lcm_url + "'");
    pcc::Daemon daemon(cfg, lcm);
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    apply_realtime(d);
    daemon.run(g_stop);
    std::cerr << "pcc-ikd: stopped after " << daemon.counters().ticks << " ticks (" << daemon.counters().missed_ticks
              << " missed), " << daemon.targets_received() << " targets received\n";
  } catch (const std::exception& e) {
    std::cerr << "pcc-ikd: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
