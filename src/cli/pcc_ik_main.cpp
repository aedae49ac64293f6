// pcc-ik: command-line front end of the kinematics library and the solver
// (JSON lines in and out).
//
//   pcc-ik fk [--config FILE] [--input FILE] [--output FILE]
//   pcc-ik solve --config FILE [--input FILE] [--output FILE]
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

#include "json_io.hpp"

namespace {

constexpr std::size_t kMaxSegments = 64;

const char* kUsage =
    "usage: pcc-ik <command> [options]\n"
    "\n"
    "commands:\n"
    "  fk      forward kinematics of JSON lines\n"
    "  solve   minimal-change IK of JSON lines\n"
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

const char* kSolveUsage =
    "usage: pcc-ik solve --config FILE [--input FILE] [--output FILE]\n"
    "\n"
    "Minimal-change three-segment IK. Each input line\n"
    "  {\"position\": [x, y, z], \"orientation\": [w, x, y, z],\n"
    "   \"previous\": {\"segments\": [3 x {\"theta\", \"phi\", \"length\"}]}}\n"
    "(m, unit quaternion of the tip frame in the base frame) gives one output line\n"
    "  {\"status\": \"ok\" | \"unreachable\" | \"invalid\", \"segments\": [...], \"position_error\": m,\n"
    "   \"orientation_error\": rad, \"cost\": J, \"iterations\": n, \"solve_ns\": ns, \"error\": \"...\"}.\n"
    "\"previous\" is optional: the previous line's answer (robot.initial for the first line) is used,\n"
    "so a file of poses is tracked as the daemon tracks it. The lines that `pcc-replay generate`\n"
    "writes are accepted as they are: their \"seq\" and \"time_s\" are echoed, their \"configuration\"\n"
    "(the generator's) is ignored. Blank lines are skipped (they give no output line).\n"
    "\n"
    "  --config FILE   robot and solver configuration (YAML; required)\n"
    "  --input FILE    read from FILE instead of standard input\n"
    "  --output FILE   write to FILE instead of standard output\n"
    "  -h, --help      this help\n";

// Input lines are bounded: a JSON request is a few hundred bytes.
constexpr std::size_t kMaxLineBytes = 1 << 20;

enum class LineRead { kLine, kTooLong, kBinary, kEnd };

// One line without its '\n'. A line over kMaxLineBytes is read to its end but
// not kept (kTooLong); a NUL byte means the input is not text (kBinary).
LineRead read_line(std::istream& in, std::string* line) {
  line->clear();
  std::streambuf* sb = in.rdbuf();
  bool any = false, too_long = false;
  for (int c = sb->sbumpc(); c != std::char_traits<char>::eof(); c = sb->sbumpc()) {
    any = true;
    if (c == '\n') return too_long ? LineRead::kTooLong : LineRead::kLine;
    if (c == '\0') return LineRead::kBinary;
    if (line->size() < kMaxLineBytes) {
      line->push_back(static_cast<char>(c));
    } else {
      too_long = true;
    }
  }
  if (!any) return LineRead::kEnd;
  return too_long ? LineRead::kTooLong : LineRead::kLine;
}

nlohmann::json fk_line(const std::string& line) {
  using pcc::cli::InputError;
  nlohmann::json in;
  try {
    in = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception& e) {  // parse errors and number overflow
    throw InputError(std::string("malformed JSON: ") + pcc::bounded_text(e.what(), 200));
  }
  if (!in.is_object()) throw InputError("each line must be a JSON object");
  pcc::cli::reject_unknown_keys(in, {"segments"}, "line");
  if (!in.contains("segments")) throw InputError("missing key 'line.segments'");
  const std::vector<pcc::SegmentParams> q = pcc::cli::parse_segments(in["segments"], "segments", kMaxSegments);
  std::vector<pcc::Frame> tips(q.size() + 1);
  pcc::forward_kinematics(q.data(), static_cast<int>(q.size()), tips.data());
  nlohmann::json tips_json = nlohmann::json::array();
  for (std::size_t i = 1; i < tips.size(); ++i) tips_json.push_back(pcc::cli::to_json(tips[i].p));
  return {{"position", pcc::cli::to_json(tips.back().p)},
          {"orientation", pcc::cli::quaternion_wxyz(tips.back().R)},
          {"tips", tips_json}};
}

pcc::Vec3 parse_vec3(const nlohmann::json& j, const char* key) {
  using pcc::cli::InputError;
  const auto it = j.find(key);
  if (it == j.end()) throw InputError(std::string("missing key 'line.") + key + "'");
  if (!it->is_array() || it->size() != 3) throw InputError(std::string("'") + key + "' must be [x, y, z] in m");
  pcc::Vec3 v;
  for (int i = 0; i < 3; ++i) {
    if (!(*it)[i].is_number()) throw InputError(std::string("'") + key + "' must hold numbers");
    v(i) = (*it)[i].get<double>();
  }
  return v;
}

nlohmann::json configuration_json(const pcc::Configuration& q) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& s : q) a.push_back(pcc::cli::to_json(s));
  return a;
}

// One solve line; `held` is the configuration the next line starts from.
nlohmann::json solve_line(const std::string& line, const pcc::Solver& solver, pcc::Configuration* held) {
  using pcc::cli::InputError;
  nlohmann::json in;
  try {
    in = nlohmann::json::parse(line);
    if (!in.is_object()) throw InputError("each line must be a JSON object");
    // seq, time_s and configuration: the fields of `pcc-replay generate` streams.
    pcc::cli::reject_unknown_keys(in, {"position", "orientation", "previous", "seq", "time_s", "configuration"},
                                  "line");
    pcc::TargetPose target;
    target.p_BT = parse_vec3(in, "position");
    const auto o = in.find("orientation");
    if (o == in.end()) throw InputError("missing key 'line.orientation'");
    if (!o->is_array() || o->size() != 4) throw InputError("'orientation' must be a quaternion [w, x, y, z]");
    for (int i = 0; i < 4; ++i)
      if (!(*o)[i].is_number()) throw InputError("'orientation' must hold numbers");
    target.q_BT = Eigen::Quaterniond((*o)[0].get<double>(), (*o)[1].get<double>(), (*o)[2].get<double>(),
                                     (*o)[3].get<double>());
    pcc::Configuration previous = *held;
    if (const auto p = in.find("previous"); p != in.end()) {
      if (!p->is_object()) throw InputError("'previous' must be {\"segments\": [...]}");
      pcc::cli::reject_unknown_keys(*p, {"segments"}, "previous");
      if (!p->contains("segments")) throw InputError("missing key 'previous.segments'");
      const auto segs = pcc::cli::parse_segments((*p)["segments"], "previous.segments", 3);
      if (segs.size() != 3) throw InputError("'previous.segments' must hold exactly 3 segments");
      std::copy(segs.begin(), segs.end(), previous.begin());
    }
    const pcc::SolveResult r = solver.solve(target, previous);
    nlohmann::json out = {{"status", pcc::to_string(r.status)},
                          {"segments", configuration_json(r.configuration)},
                          {"position_error", r.position_error},
                          {"orientation_error", r.orientation_error},
                          {"cost", r.cost},
                          {"iterations", r.iterations},
                          {"solve_ns", r.solve_ns}};
    for (const char* echo : {"seq", "time_s"})
      if (const auto e = in.find(echo); e != in.end()) {
        if (!e->is_number()) throw InputError(std::string("'line.") + echo + "' must be a number");
        out[echo] = *e;
      }
    if (r.status != pcc::SolveStatus::kOk) {
      out["error"] = r.reason;
      out["position_error"] = nullptr;  // no answer for this target: the held configuration is repeated
      out["orientation_error"] = nullptr;
      out["cost"] = nullptr;
    }
    *held = r.configuration;
    return out;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("malformed JSON: ") + pcc::bounded_text(e.what(), 200));
  }
}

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
  if (command != "fk" && command != "solve") {
    std::cerr << "pcc-ik: unknown command '" << command << "'\n" << kUsage;
    return 2;
  }
  const char* usage = command == "fk" ? kFkUsage : kSolveUsage;
  std::string input_path, output_path, config_path;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    if ((a == "--input" || a == "--output" || a == "--config") && i + 1 < args.size()) {
      (a == "--input" ? input_path : a == "--output" ? output_path : config_path) = args[++i];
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
  if (command == "solve" && config_path.empty()) {
    std::cerr << "pcc-ik: solve needs --config FILE (see config/default.yaml)\n";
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
    solver = std::make_unique<pcc::Solver>(config->robot, config->solver);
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

  std::string line;
  long line_no = 0, invalid = 0;
  for (;;) {
    const LineRead got = read_line(in, &line);
    if (got == LineRead::kEnd) break;
    ++line_no;
    if (got == LineRead::kBinary) {
      out.flush();
      std::cerr << "pcc-ik: line " << line_no << " holds a NUL byte: the input is not text (JSON lines)\n";
      return 1;
    }
    if (got == LineRead::kLine && line.find_first_not_of(" \t\r") == std::string::npos)
      continue;  // blank lines carry no request
    nlohmann::json result;
    try {
      if (got == LineRead::kTooLong)
        throw pcc::cli::InputError("longer than " + std::to_string(kMaxLineBytes >> 20) + " MiB: skipped");
      result = command == "fk" ? fk_line(line) : solve_line(line, *solver, &held);
      if (!pcc::cli::all_numbers_finite(result))  // never an answer with a non-finite number in it
        throw pcc::cli::InputError("the result is not finite (the input is too large to compute with)");
    } catch (const std::exception& e) {
      ++invalid;
      result = {{"status", "invalid"},
                {"error", "line " + std::to_string(line_no) + ": " + pcc::bounded_text(e.what(), 300)}};
      if (command == "solve") result["segments"] = configuration_json(held);  // held unchanged
    }
    out << pcc::cli::dump_line(result) << '\n';
  }
  out.flush();
  if (invalid) std::cerr << "pcc-ik: " << invalid << " invalid line(s)\n";
  return 0;
}
