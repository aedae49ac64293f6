// pcc-ikd: the fixed-rate LCM inverse-kinematics daemon.
#include <lcm/lcm-cpp.hpp>
#include <pcc/config.hpp>

#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <functional>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <regex>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon.hpp"
#include "instance.hpp"
#include "realtime.hpp"

namespace {

/// A configuration as JSON: 3 x {theta, phi, length}, base to tip.
nlohmann::json configuration_json(const pcc::Configuration& q) {
  nlohmann::json a = nlohmann::json::array();
  for (const pcc::SegmentParams& s : q) a.push_back({{"theta", s.theta}, {"phi", s.phi}, {"length", s.length}});
  return a;
}

/// --check-config --json: the configuration in force, every default filled
/// in (what the tools read instead of keeping a copy of the defaults).
/// Angles [rad], lengths [m], rates [Hz], times [s].
nlohmann::json effective_json(const pcc::Config& c) {
  const pcc::DaemonConfig& d = c.daemon;
  nlohmann::json j;
  j["version"] = PCC_VERSION;
  nlohmann::json segs = nlohmann::json::array();
  for (const pcc::SegmentLimits& l : c.robot.segments)
    segs.push_back({{"length_min", l.length_min}, {"length_max", l.length_max}, {"length_nominal", l.length_nominal},
                    {"theta_max", l.theta_max}});
  j["robot"] = {{"segments", segs},
                {"initial", c.initial_measured ? nlohmann::json("measured") : configuration_json(c.robot.initial)}};
  const pcc::SolverOptions& s = c.solver;
  const pcc::Configuration posture = s.posture.configuration.value_or(pcc::straight_configuration(c.robot));
  j["solver"] = {{"weights", {{"bending", s.weights.bending}, {"length", s.weights.length}}},
                 {"max_iterations", s.max_iterations},
                 {"max_total_iterations", s.max_total_iterations},
                 {"budget_us", static_cast<double>(s.time_budget_ns) * 1e-3},
                 {"posture", {{"weight", s.posture.weight}, {"configuration", configuration_json(posture)}}}};
  const pcc::MotionLimits& m = d.motion;
  j["daemon"] = {
      {"rate_hz", d.rate_hz}, {"status_rate_hz", d.status_rate_hz}, {"target_timeout_s", d.target_timeout_s},
      {"lcm_url", d.lcm_url}, {"solve_budget_fraction", d.solve_budget_fraction},
      {"search_beyond_budget", d.search_beyond_budget}, {"local_only", d.local_only},
      {"require_enable", d.require_enable},
      {"tick_phase", d.tick_phase == pcc::TickPhase::kFree ? "free" : "follow_targets"},
      {"tick_phase_margin_us", d.tick_phase_margin_us},
      {"channels", {{"target", d.channel_target}, {"configuration", d.channel_configuration},
                    {"status", d.channel_status}, {"actuators", d.channel_actuators},
                    {"actuator_state", d.channel_actuator_state}, {"command", d.channel_command},
                    {"configuration_target", d.channel_configuration_target}}},
      {"motion", {{"max_bending_rate", m.max_bending_rate}, {"max_length_rate", m.max_length_rate},
                  {"max_actuator_rate", m.max_actuator_rate}, {"max_bending_accel", m.max_bending_accel},
                  {"max_length_accel", m.max_length_accel}, {"max_actuator_accel", m.max_actuator_accel},
                  {"max_goal_distance", m.max_goal_distance}}},
      {"realtime", {{"priority", d.realtime_priority}, {"lock_memory", d.realtime_lock_memory},
                    {"cpu", d.realtime_cpu}}}};
  nlohmann::json acts = nlohmann::json::array();
  for (int k = 0; k < c.actuators.count; ++k) {
    const pcc::Actuator& a = c.actuators.actuators[k];
    acts.push_back({{"name", a.name.data()}, {"kind", a.kind == pcc::ActuatorKind::kTendon ? "tendon" : "chamber"},
                    {"first", a.first_segment}, {"last", a.last_segment}, {"radius", a.radius}, {"angle", a.angle},
                    {"displacement_min", a.displacement_min}, {"displacement_max", a.displacement_max}});
  }
  j["actuators"] = acts;
  return j;
}

std::atomic<bool> g_stop{false};
std::atomic<bool> g_reload{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

void on_signal(int) { g_stop.store(true); }
void on_reload(int) { g_reload.store(true); }

const char* kUsage =
    "usage: pcc-ikd --config FILE [options]\n"
    "\n"
    "Subscribes to target poses (pcc.target_pose_t) and publishes, every tick, the\n"
    "minimal-change three-segment configuration (pcc.configuration_t) and a\n"
    "heartbeat (pcc.status_t). Command-line options override the file's daemon section.\n"
    "\n"
    "  --config FILE           YAML configuration (robot, solver, daemon)\n"
    "  --check-config          validate the configuration, print it, and exit\n"
    "  --json                  with --check-config: print the effective configuration as JSON on\n"
    "                          standard output (every default filled in; what pcc-replay reads)\n"
    "  --lcm-url URL           LCM provider URL (\"\" = LCM's default)\n"
    "  --rate HZ               tick rate [Hz]\n"
    "  --status-rate HZ        heartbeat rate [Hz]\n"
    "  --target-timeout S      age after which a target is stale [s]\n"
    "  --tick-phase MODE       free | follow_targets (ticks fall a margin after the targets arrive)\n"
    "  --priority P            SCHED_FIFO priority 1..99 (0: not requested)\n"
    "  --cpu N                 pin the loop to CPU N (-1: not requested)\n"
    "  --lock-memory           mlockall the process\n"
    "  --version               print the version and exit\n"
    "  -h, --help              this help\n";

// Exit codes (README, docs/daemon.md): 0 stopped cleanly; 1 a run-time failure
// that may pass (LCM not ready, a real-time setting refused): systemd retries;
// 2 a bad command line; 3 a bad configuration: systemd does not retry; 4 another
// pcc-ikd already publishes on the channels (retried: it may be stopping).
constexpr int kExitRuntime = 1, kExitUsage = 2, kExitConfig = 3, kExitOtherInstance = 4;
// How long start-up listens for another daemon [ms]: over two periods of a
// 10 Hz daemon's configuration stream. One at a lower rate is still caught
// while running (the heartbeat says so).
constexpr int kInstanceWindowMs = 250;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A decimal number for a command-line flag, the whole string ("0x10", "1e",
// "5 Hz" are errors, not 16, 1 and 5).
double parse_decimal(const std::string& flag, const std::string& v) {
  static const std::regex kDecimal(R"([+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?)");
  if (v.size() > 64 || !std::regex_match(v, kDecimal))
    throw UsageError(flag + " needs a decimal number, got '" + pcc::bounded_text(v, 64) + "'");
  return std::strtod(v.c_str(), nullptr);  // finite: at most 64 digits of exponent syntax checked above
}

int parse_int(const std::string& flag, const std::string& v) {
  static const std::regex kInt(R"([+-]?[0-9]{1,9})");
  if (!std::regex_match(v, kInt)) throw UsageError(flag + " needs an integer, got '" + pcc::bounded_text(v, 64) + "'");
  return std::stoi(v);
}

}  // namespace

int main(int argc, char** argv) {
  // First, so that no signal in start-up kills it either: SIGINT and SIGTERM
  // stop it cleanly, SIGHUP re-reads the configuration file (docs/daemon.md,
  // live reload); SIGPIPE, SIGUSR1 and SIGUSR2 are ignored.
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM}) sigaction(sig, &sa, nullptr);
  struct sigaction hup {};
  hup.sa_handler = on_reload;
  sigemptyset(&hup.sa_mask);
  sigaction(SIGHUP, &hup, nullptr);
  for (int sig : {SIGPIPE, SIGUSR1, SIGUSR2}) std::signal(sig, SIG_IGN);
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string config_path;
  bool check_only = false, json_out = false;
  pcc::Config cfg;
  const char* url_source = "";
  std::function<pcc::Config()> load;
  try {
    std::vector<std::pair<std::string, std::string>> overrides;
    bool lock_memory = false;
    for (std::size_t i = 0; i < args.size(); ++i) {
      const std::string& a = args[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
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
      } else if (a == "--json") {
        json_out = true;
      } else if (a == "--lock-memory") {
        lock_memory = true;
      } else if (a == "--lcm-url" || a == "--rate" || a == "--status-rate" || a == "--target-timeout" || a == "--tick-phase" ||
                 a == "--priority" || a == "--cpu") {
        overrides.emplace_back(a, value());
      } else {
        throw UsageError("unknown option '" + pcc::bounded_text(a, 64) + "'");
      }
    }
    if (config_path.empty()) throw UsageError("--config FILE is required (see config/default.yaml)");
    std::vector<std::pair<std::string, double>> numbers;  // parsed before the file: a bad flag is a usage error
    for (const auto& [flag, v] : overrides)
      if (flag != "--lcm-url" && flag != "--tick-phase") numbers.emplace_back(flag, flag == "--priority" || flag == "--cpu" ? parse_int(flag, v)
                                                                                                 : parse_decimal(flag, v));
    // The file with the command line's overrides: at start, and again on SIGHUP.
    load = [config_path, overrides, numbers, lock_memory, &url_source]() {
      pcc::Config c = pcc::load_config_file(config_path);
      pcc::DaemonConfig& d = c.daemon;
      for (const auto& [flag, v] : overrides) {
        if (flag == "--lcm-url") d.lcm_url = v;
        if (flag == "--tick-phase") {
          if (v != "free" && v != "follow_targets")
            throw UsageError("--tick-phase must be free or follow_targets, got '" + pcc::bounded_text(v, 64) + "'");
          d.tick_phase = v == "free" ? pcc::TickPhase::kFree : pcc::TickPhase::kFollowTargets;
        }
      }
      for (const auto& [flag, x] : numbers) {
        if (flag == "--rate") d.rate_hz = x;
        if (flag == "--status-rate") d.status_rate_hz = x;
        if (flag == "--target-timeout") d.target_timeout_s = x;
        if (flag == "--priority") d.realtime_priority = static_cast<int>(x);
        if (flag == "--cpu") d.realtime_cpu = static_cast<int>(x);
      }
      if (lock_memory) d.realtime_lock_memory = true;
      // "" is resolved first, so that $LCM_DEFAULT_URL is validated too.
      d.lcm_url = pcc::resolve_lcm_url(d.lcm_url, &url_source);
      pcc::validate_daemon_config(d);
      return c;
    };
    cfg = load();
  } catch (const UsageError& e) {
    std::cerr << "pcc-ikd: " << e.what() << "\n" << kUsage;
    return kExitUsage;
  } catch (const pcc::ConfigError& e) {
    std::cerr << "pcc-ikd: " << e.what() << "\n";
    return kExitConfig;
  }
  const pcc::DaemonConfig& d = cfg.daemon;
  std::cerr << "pcc-ikd " << PCC_VERSION << ": config " << config_path << ": rate " << d.rate_hz << " Hz, status "
            << d.status_rate_hz << " Hz, target timeout " << d.target_timeout_s << " s, tick phase "
            << (d.tick_phase == pcc::TickPhase::kFree ? "free" : "follow_targets") << ", LCM " << d.lcm_url << " ("
            << url_source << "), channels "
            << d.channel_target << " -> " << d.channel_configuration << ", " << d.channel_status << "\n";
  if (d.motion.any_cap() || d.motion.max_goal_distance > 0.0) {
    std::cerr << "pcc-ikd: motion: bending rate <= " << d.motion.max_bending_rate << " rad/s, length rate <= "
              << d.motion.max_length_rate << " m/s, actuator rate <= " << d.motion.max_actuator_rate
              << " m/s; bending accel <= " << d.motion.max_bending_accel << " rad/s^2, length accel <= "
              << d.motion.max_length_accel << " m/s^2, actuator accel <= " << d.motion.max_actuator_accel
              << " m/s^2 (0: no cap); far-target guard J <= " << d.motion.max_goal_distance << " (0: none)\n";
  } else {
    std::cerr << "pcc-ikd: motion: no caps (no daemon.motion section): every answer is published at once\n";
  }
  if (cfg.solver.posture.weight > 0.0) {
    const pcc::Configuration straight_q = pcc::straight_configuration(cfg.robot);
    const pcc::Configuration posture = cfg.solver.posture.configuration.value_or(straight_q);
    const bool straight = std::equal(posture.begin(), posture.end(), straight_q.begin(), [](const auto& a, const auto& b) {
      return a.theta == b.theta && a.length == b.length;  // phi is moot at theta = 0
    });
    std::cerr << "pcc-ikd: solver: least change plus a pull toward "
              << (straight ? "straight at nominal lengths" : "solver.posture.configuration")
              << " (solver.posture.weight " << cfg.solver.posture.weight << ")\n";
  } else {
    std::cerr << "pcc-ikd: solver: least change (no posture)\n";
  }
  std::cerr << "pcc-ikd: modes: start from " << (cfg.initial_measured ? "the measured state" : "robot.initial")
            << (cfg.initial_measured ? " (" + d.channel_actuator_state + ")" : std::string()) << ", "
            << (d.require_enable ? "DISABLED until ENABLE" : "running at start (daemon.require_enable: false)")
            << ", commands on " << d.channel_command << "\n";
  if (json_out && !check_only) {
    std::cerr << "pcc-ikd: --json goes with --check-config\n" << kUsage;
    return kExitUsage;
  }
  if (check_only && json_out) {
    std::cout << effective_json(cfg).dump(1) << "\n";
    std::cout.flush();
    return std::cout ? 0 : kExitRuntime;
  }
  if (check_only) {
    std::cout << "pcc-ikd: configuration OK\n";
    std::cout.flush();
    if (!std::cout) {  // e.g. > /dev/full: a check whose answer is lost has not passed
      std::cerr << "pcc-ikd: cannot write standard output: " << std::strerror(errno) << "\n";
      return kExitRuntime;
    }
    return 0;
  }
  try {
    const pcc::LcmUrl url = pcc::parse_lcm_url(d.lcm_url);
    if (d.local_only) {
      pcc::check_local_route(url);
    } else {
      std::cerr << "pcc-ikd: WARNING: daemon.local_only is false: any host that reaches " << d.lcm_url
                << " can send targets (LCM has no authentication)\n";
    }
    if (url.ttl > 0)
      std::cerr << "pcc-ikd: WARNING: ttl=" << url.ttl << ": LCM traffic leaves this host (up to " << url.ttl
                << " router hops)\n";
    lcm::LCM lcm(d.lcm_url);
    if (!lcm.good()) throw std::runtime_error("cannot create LCM for lcm_url '" + d.lcm_url + "'");
    pcc::Daemon daemon(cfg, lcm);
    try {
      daemon.refuse_if_another_instance(kInstanceWindowMs);
    } catch (const std::runtime_error& e) {
      std::cerr << "pcc-ikd: " << e.what() << "\n";
      return kExitOtherInstance;
    }
    std::cerr << "pcc-ikd: instance " << daemon.instance().name << " (instance_id " << daemon.instance().id << ")\n";
    pcc::apply_realtime(d.realtime_priority, d.realtime_lock_memory, d.realtime_cpu);
    daemon.set_reloader([&load] {
      try {
        return load();
      } catch (const UsageError& e) {  // the command line's overrides did not change: not expected
        throw pcc::ConfigError(e.what());
      }
    });
    daemon.run(g_stop, &g_reload);
    std::cerr << "pcc-ikd: stopped after " << daemon.counters().ticks << " ticks (" << daemon.counters().missed_ticks
              << " missed), " << daemon.targets_received() << " targets received, "
              << daemon.targets_out_of_order() << " out of order, " << daemon.counters().solves_over_budget
              << " solves over budget, " << daemon.foreign_messages() << " messages from other publishers\n";
  } catch (const pcc::ConfigError& e) {
    std::cerr << "pcc-ikd: " << e.what() << "\n";
    return kExitConfig;
  } catch (const std::exception& e) {
    std::cerr << "pcc-ikd: " << e.what() << "\n";
    return kExitRuntime;
  }
  return 0;
}
