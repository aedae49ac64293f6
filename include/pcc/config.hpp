// YAML configuration of pcc-ik (robot model and solver), loaded once at start-up
// into plain structs and validated. Errors throw ConfigError with a message
// that names the file, the key path, the line and the offending value.
#pragma once

#include <pcc/robot_model.hpp>

#include <stdexcept>
#include <string>

namespace pcc {

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The daemon section; every key may be omitted and takes these defaults.
struct DaemonConfig {
  double rate_hz = 1000.0;             // tick rate [Hz]
  std::string lcm_url;                 // "" = LCM's default ($LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
  std::string channel_target = "PCC_TARGET";
  std::string channel_configuration = "PCC_CONFIGURATION";
  std::string channel_status = "PCC_STATUS";
  double status_rate_hz = 10.0;        // heartbeat rate [Hz], at most rate_hz
  double target_timeout_s = 0.25;      // older targets are stale [s]
  int realtime_priority = 0;           // SCHED_FIFO priority 1..99; 0 = not requested
  bool realtime_lock_memory = false;   // mlockall; false = not requested
  int realtime_cpu = -1;               // CPU to pin the loop to; -1 = not requested
};

struct Config {
  RobotModel robot;
  SolverOptions solver;
  DaemonConfig daemon;
};

/// Checks the daemon section's values (used after command-line overrides too).
void validate_daemon_config(const DaemonConfig& d);

/// Parse YAML text; `source` names it in messages (a file name).
Config parse_config(const std::string& yaml_text, const std::string& source = "<config>");

/// Read and parse a file.
Config load_config_file(const std::string& path);

}  // namespace pcc
