// pcc-ik: command-line front end of the kinematics library (JSON lines in and out).
//
//   pcc-ik fk [--input FILE] [--output FILE]
//
// Each input line {"segments": [{"theta": rad, "phi": rad, "length": m}, ...]}
// yields one output line {"position": [m], "orientation": [w, x, y, z],
// "tips": [[m], ...]} or {"status": "invalid", "error": "..."}; processing goes on.
#include <pcc/kinematics.hpp>

#include <fstream>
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
    "  fk      forward kinematics of JSON lines {\"segments\": [{theta, phi, length}, ...]}\n"
    "\n"
    "options:\n"
    "  --input FILE    read from FILE instead of standard input\n"
    "  --output FILE   write to FILE instead of standard output\n"
    "  -h, --help      show this help\n"
    "\n"
    "Units: theta, phi in rad; length and positions in m; orientation is a unit\n"
    "quaternion (w, x, y, z) of the tip frame in the base frame.\n";

nlohmann::json fk_line(const std::string& line) {
  using pcc::cli::InputError;
  nlohmann::json in;
  try {
    in = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception& e) {  // parse errors and number overflow
    throw InputError(std::string("malformed JSON: ") + e.what());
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

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "-h" || args[0] == "--help") {
    std::cout << kUsage;
    return args.empty() ? 2 : 0;
  }
  const std::string command = args[0];
  std::string input_path, output_path;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    if ((a == "--input" || a == "--output") && i + 1 < args.size()) {
      (a == "--input" ? input_path : output_path) = args[++i];
    } else if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else {
      std::cerr << "pcc-ik: unknown or incomplete option '" << a << "'\n" << kUsage;
      return 2;
    }
  }
  if (command != "fk") {
    std::cerr << "pcc-ik: unknown command '" << command << "'\n" << kUsage;
    return 2;
  }
  std::ifstream in_file;
  std::ofstream out_file;
  if (!input_path.empty()) {
    in_file.open(input_path);
    if (!in_file) {
      std::cerr << "pcc-ik: cannot open input file '" << input_path << "'\n";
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
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // blank lines carry no request
    nlohmann::json result;
    try {
      result = fk_line(line);
    } catch (const std::exception& e) {
      ++invalid;
      result = {{"status", "invalid"}, {"error", "line " + std::to_string(line_no) + ": " + e.what()}};
    }
    out << result.dump() << '\n';
  }
  out.flush();
  if (invalid) std::cerr << "pcc-ik: " << invalid << " invalid line(s)\n";
  return 0;
}
