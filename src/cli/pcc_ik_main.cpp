// pcc-ik: command-line front end of the kinematics library and the solver
// (JSON lines in and out).
//
//   pcc-ik fk [--config FILE] [--input FILE] [--output FILE]
//   pcc-ik solve --config FILE [--input FILE] [--output FILE]
//   pcc-ik workspace --config FILE --lower .. --upper .. --counts .. --output DIR.zarr
//   pcc-ik --version | <command> --help
//
// Bad lines get {"status": "invalid", "error": "..."} and processing goes on.
#include <pcc/config.hpp>
#include <pcc/kinematics.hpp>
#include <pcc/solver.hpp>

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <iostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "workspace.hpp"

namespace {

const char* kUsage =
    "usage: pcc-ik <command> [options]\n"
    "\n"
    "commands:\n"
    "  fk      forward kinematics of JSON lines\n"
    "  solve   minimal-change IK of JSON lines\n"
    "  actuate actuator lengths from a configuration, or a configuration from lengths\n"
    "  workspace  a workspace map over a box grid, written as a Zarr store\n"
    "\n"
    "  pcc-ik <command> --help   the command's input, output and options\n"
    "  pcc-ik --version          the version\n";

const char* kFkUsage =
    "usage: pcc-ik fk [--config FILE] [--input FILE] [--output FILE]\n"
    "\n"
    "Forward kinematics. Each input line {\"segments\": [{\"theta\": rad, \"phi\": rad, \"length\": m}, ...]}\n"
    "(1 to 64 segments, base to tip) gives one output line\n"
    "{\"position\": [x, y, z], \"orientation\": [w, x, y, z], \"tips\": [[x, y, z], ...]} (m; unit\n"
    "quaternion of the tip frame in the base frame, w >= 0). A bad line gives\n"
    "{\"status\": \"invalid\", \"error\": \"line N: ...\"} and processing goes on. Blank lines are\n"
    "skipped (they give no output line).\n"
    "\n"
    "  --config FILE   a configuration to validate (YAML); fk itself does not use it\n"
    "  --input FILE    read from FILE instead of standard input\n"
    "  --output FILE   write to FILE instead of standard output\n"
    "  -h, --help      this help\n";

const char* kActuateUsage =
    "usage: pcc-ik actuate --config FILE [--input FILE] [--output FILE]\n"
    "\n"
    "Actuator space of the configuration's `actuators:` section (tendons or chambers). Each input\n"
    "line is either\n"
    "  {\"segments\": [3 x {\"theta\": rad, \"phi\": rad, \"length\": m}]}\n"
    "    -> {\"names\": [...], \"lengths\": [m], \"displacements\": [m], \"within_limits\": bool}\n"
    "(displacements against the straight robot at nominal lengths), or\n"
    "  {\"lengths\": [m, one per actuator in the configuration's order]}\n"
    "    -> {\"status\": \"ok\" | \"too_few\" | \"degenerate\" | \"not_physical\", \"segments\": [...],\n"
    "        \"residual\": m} (not_physical: a segment length <= 0 or theta beyond theta_max; \"error\" says which)\n"
    "(least squares; exact with three or more actuators at non-collinear angles per segment).\n"
    "A bad line gives {\"status\": \"invalid\", \"error\": ...}; blank lines are skipped.\n"
    "\n"
    "  --config FILE   robot and actuators (YAML; required)\n"
    "  --input FILE    read from FILE instead of standard input\n"
    "  --output FILE   write to FILE instead of standard output\n"
    "  -h, --help      this help\n";

const char* kSolveUsage =
    "usage: pcc-ik solve --config FILE [--all] [--input FILE] [--output FILE]\n"
    "\n"
    "Minimal-change three-segment IK. Each input line\n"
    "  {\"position\": [x, y, z], \"orientation\": [w, x, y, z],\n"
    "   \"previous\": {\"segments\": [3 x {\"theta\", \"phi\", \"length\"}]}}\n"
    "(m, unit quaternion of the tip frame in the base frame) gives one output line\n"
    "  {\"status\": \"ok\" | \"out_of_reach\" | \"no_solution_in_limits\" | \"search_stopped\" | \"budget_exceeded\" |\n"
    "              \"invalid\" | \"internal_error\",\n"
    "   \"segments\": [...], \"position_error\": m, \"orientation_error\": rad, \"cost\": J, \"iterations\": n,\n"
    "   \"solve_ns\": ns, \"certificate\": {\"kkt\", \"minimal\", \"stationarity\", \"active_limits\",\n"
    "   \"global_stage\", \"candidates\"}, \"binding\": {\"limit\", \"segment\" | \"actuator\"} (an answer on a\n"
    "   limit), \"blocking\": {...} (no solution within limits because of it), \"error\": \"...\"}.\n"
    "\"previous\" is optional: the previous line's answer (robot.initial for the first line) is used,\n"
    "so a file of poses is tracked as the daemon tracks it. The lines that `pcc-replay generate`\n"
    "writes are accepted as they are: their \"seq\" and \"time_s\" are echoed, their \"configuration\"\n"
    "(the generator's) is ignored. Blank lines are skipped (they give no output line).\n"
    "\n"
    "  --config FILE   robot and solver configuration (YAML; required)\n"
    "  --all           every exact solution (robots whose segments are all inextensible, where they\n"
    "                  are isolated points): {\"status\", \"count\", \"solutions\": [{\"segments\", \"cost\",\n"
    "                  \"within_limits\"}], \"best\": index of the least-J one within limits or null}\n"
    "  --input FILE    read from FILE instead of standard input\n"
    "  --output FILE   write to FILE instead of standard output\n"
    "  -h, --help      this help\n";

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "-h" || args[0] == "--help") {
    std::cout << kUsage;
    return args.empty() ? 2 : 0;
  }
  if (args[0] == "--version") {
    std::cout << "pcc-ik " << PCC_VERSION << "\n";
    return 0;
  }
  const std::string command = args[0];
  if (command == "workspace") return pcc::cli::run_workspace(args);
  if (command != "fk" && command != "solve" && command != "actuate") {
    std::cerr << "pcc-ik: unknown command '" << command << "'\n" << kUsage;
    return 2;
  }
  const char* usage = command == "fk" ? kFkUsage : command == "actuate" ? kActuateUsage : kSolveUsage;
  std::string input_path, output_path, config_path;
  bool all = false;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    if ((a == "--input" || a == "--output" || a == "--config") && i + 1 < args.size()) {
      (a == "--input" ? input_path : a == "--output" ? output_path : config_path) = args[++i];
    } else if (a == "--all" && command == "solve") {
      all = true;
    } else if (a == "-h" || a == "--help") {
      std::cout << usage;
      return 0;
    } else if (a == "--version") {
      std::cout << "pcc-ik " << PCC_VERSION << "\n";
      return 0;
    } else {
      std::cerr << "pcc-ik " << command << ": unknown or incomplete option '" << a << "'\n" << usage;
      return 2;
    }
  }
  // Configuration: required by solve, validated by fk when given.
  std::unique_ptr<pcc::Config> config;
  if (command != "fk" && config_path.empty()) {
    std::cerr << "pcc-ik: " << command << " needs --config FILE (see config/default.yaml)\n";
    return 2;
  }
  if (!config_path.empty()) {
    try {
      config = std::make_unique<pcc::Config>(pcc::load_config_file(config_path));
    } catch (const pcc::ConfigError& e) {
      std::cerr << "pcc-ik: " << e.what() << "\n";
      return 1;
    }
  }
  std::unique_ptr<pcc::Solver> solver;
  pcc::Configuration held{};
  if (config) {
    solver = std::make_unique<pcc::Solver>(config->robot, config->solver, config->actuators);
    held = config->robot.initial;
  }
  std::ifstream in_file;
  std::ofstream out_file;
  if (!input_path.empty()) {
    struct stat st {};
    if (stat(input_path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
      std::cerr << "pcc-ik: input '" << input_path << "' is a directory, not a file of JSON lines\n";
      return 1;
    }
    in_file.open(input_path, std::ios::binary);
    if (!in_file) {
      std::cerr << "pcc-ik: cannot open input file '" << input_path << "': " << std::strerror(errno) << "\n";
      return 1;
    }
  }
  if (!output_path.empty()) {
    out_file.open(output_path);
    if (!out_file) {
      std::cerr << "pcc-ik: cannot open output file '" << output_path << "'\n";
      return 1;
    }
  }
  std::istream& in = input_path.empty() ? std::cin : in_file;
  std::ostream& out = output_path.empty() ? std::cout : out_file;

  const pcc::cli::Command cmd = command == "fk"        ? pcc::cli::Command::kFk
                                : command == "actuate" ? pcc::cli::Command::kActuate
                                : all                  ? pcc::cli::Command::kSolveAll
                                                       : pcc::cli::Command::kSolve;
  if (cmd == pcc::cli::Command::kActuate && config->actuators.count == 0) {
    std::cerr << "pcc-ik: actuate needs a configuration with an `actuators:` section (see config/tendon.yaml)\n";
    return 2;
  }
  std::string line;
  long line_no = 0, invalid = 0;
  for (;;) {
    const pcc::cli::LineRead got = pcc::cli::read_line(in, &line);
    if (got == pcc::cli::LineRead::kEnd) break;
    ++line_no;
    if (got == pcc::cli::LineRead::kBinary) {
      out.flush();
      std::cerr << "pcc-ik: line " << line_no << " holds a NUL byte: the input is not text (JSON lines)\n";
      return 1;
    }
    if (got == pcc::cli::LineRead::kLine && line.find_first_not_of(" \t\r") == std::string::npos)
      continue;  // blank lines carry no request
    bool bad = false;
    out << pcc::cli::answer_line(cmd, line, got, line_no, solver.get(), config ? &config->actuators : nullptr, &held, &bad)
        << '\n';
    invalid += bad;
    if (!out) break;  // the output is gone (a full disk, a closed pipe): stop, and say so below
  }
  out.flush();
  if (!out) {
    std::cerr << "pcc-ik: cannot write the output (" << (output_path.empty() ? "standard output" : output_path)
              << "): " << std::strerror(errno) << "; answers are lost\n";
    return 1;
  }
  if (invalid) std::cerr << "pcc-ik: " << invalid << " invalid line(s)\n";
  return 0;
}
