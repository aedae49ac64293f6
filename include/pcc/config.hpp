// YAML configuration of pcc-ik (robot model and solver), loaded once at start-up
// into plain structs and validated. Errors throw ConfigError with a message
// that names the file, the key path, the line and the offending value.
#pragma once

#include <pcc/actuators.hpp>
#include <pcc/motion.hpp>
#include <pcc/robot_model.hpp>

#include <cstddef>
#include <stdexcept>
#include <string>

namespace pcc {

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// When the ticks fall: on a free-running grid, or moved (a bounded amount
/// per tick) to fall tick_phase_margin_us after the targets' arrival.
enum class TickPhase { kFree, kFollowTargets };

/// daemon.measured: the drivers' measured actuator lengths (actuator_state_t)
/// at start (robot.initial: measured) and while running.
struct MeasuredConfig {
  double timeout_s = 0.1;            // state older than this is stale: FAULT [s]; also the window a tracking error must last
  double max_residual = 5e-4;        // RMS misfit of the measured lengths to the actuator map at start or RESET [m]
  double max_tracking_error = 0.01;  // |measured - commanded| of any actuator, for longer than timeout_s: FAULT [m]
};

/// The daemon section; every key may be omitted and takes these defaults.
struct DaemonConfig {
  double rate_hz = 1000.0;             // tick rate [Hz]
  std::string lcm_url;                 // "" = LCM's default ($LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
  std::string channel_target = "PCC_TARGET";
  std::string channel_configuration = "PCC_CONFIGURATION";
  std::string channel_status = "PCC_STATUS";
  std::string channel_actuators = "PCC_ACTUATORS";  // actuator_command_t, when the config has actuators
  std::string channel_actuator_state = "PCC_ACTUATOR_STATE";  // actuator_state_t from the drivers
  std::string channel_command = "PCC_COMMAND";                // command_t: ENABLE, DISABLE, ESTOP, RESET
  std::string channel_configuration_target = "PCC_CONFIGURATION_TARGET";  // configuration_target_t: homing
  bool require_enable = false;         // nothing moves until ENABLE (the .deb's /etc config turns it on)
  MeasuredConfig measured;
  double status_rate_hz = 10.0;        // heartbeat rate [Hz], at most rate_hz
  double target_timeout_s = 0.25;      // older targets are stale [s]
  int realtime_priority = 0;           // SCHED_FIFO priority 1..99; 0 = not requested
  bool realtime_lock_memory = false;   // mlockall; false = not requested
  int realtime_cpu = -1;               // CPU to pin the loop to; -1 = not requested
  bool local_only = true;              // refuse a udpm group whose route leaves this host
  double solve_budget_fraction = 0.5;  // a solve may take this fraction of the period: its best answer by then, else hold
  // A solve the budget cut short goes on off the tick thread, without a
  // budget, and the tick holds (SEARCHING) until its answer: the published
  // answer never depends on the tick's timing. false: the budget's answer.
  bool search_beyond_budget = true;
  TickPhase tick_phase = TickPhase::kFree;
  double tick_phase_margin_us = 100.0; // follow_targets: ticks fall this long after the targets' arrival [us]
  MotionLimits motion;                 // daemon.motion: rate caps and the far-target guard; all 0 (off) when absent
};

/// Limits the daemon section is checked against (validate_daemon_config).
struct DaemonLimits {
  static constexpr double kMinRateHz = 1.0;
  static constexpr double kMaxRateHz = 10000.0;
  static constexpr double kMinStatusRatio = 1e-6;  // status_rate_hz >= rate_hz * this
  static constexpr double kMaxTimeoutS = 3600.0;
  static constexpr int kMinTimeoutPeriods = 2;     // target_timeout_s >= this many periods
  static constexpr std::size_t kMaxChannelLength = 63;
};

/// An LCM URL the daemon accepts: udpm://GROUP:PORT[?ttl=N&...] or memq://.
struct LcmUrl {
  std::string provider;  // "udpm" or "memq"
  std::string group;     // udpm: IPv4 multicast group, e.g. "239.255.76.67"
  int port = 0;          // udpm: UDP port
  int ttl = 0;           // udpm: multicast TTL (0: the traffic stays on this host)
};

/// Parses and checks an LCM URL; throws ConfigError naming what is wrong.
/// Only udpm and memq are accepted (file:// would let the URL write files).
LcmUrl parse_lcm_url(const std::string& url);

/// The URL LCM opens for `configured`: itself, else $LCM_DEFAULT_URL, else
/// LCM's built-in default. `source` names which, for the start-up line.
std::string resolve_lcm_url(const std::string& configured, const char** source);

struct Config {
  RobotModel robot;
  bool initial_measured = false;  // robot.initial: measured (robot.initial then holds the straight robot,
                                  // published only while WAITING_FOR_STATE)
  SolverOptions solver;
  DaemonConfig daemon;
  ActuatorModel actuators;  // the optional `actuators:` section; count 0 when absent
};

/// `text`, cut to max_chars with its size appended: error messages quote
/// input values, and input can be megabytes long.
std::string bounded_text(const std::string& text, std::size_t max_chars = 120);

/// Checks the daemon section's values (used after command-line overrides too);
/// a non-empty lcm_url is checked with parse_lcm_url.
void validate_daemon_config(const DaemonConfig& d);

/// Parse YAML text; `source` names it in messages (a file name).
Config parse_config(const std::string& yaml_text, const std::string& source = "<config>");

/// Read and parse a file.
Config load_config_file(const std::string& path);

}  // namespace pcc
