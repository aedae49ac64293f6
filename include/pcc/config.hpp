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

struct Config {
  RobotModel robot;
  SolverOptions solver;
};

/// Parse YAML text; `source` names it in messages (a file name).
Config parse_config(const std::string& yaml_text, const std::string& source = "<config>");

/// Read and parse a file.
Config load_config_file(const std::string& path);

}  // namespace pcc
