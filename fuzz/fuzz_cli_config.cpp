// The pcc-ik line handler (fk, solve and actuate, with the tendon robot's
// actuators) and the YAML loader on arbitrary text.
// Properties: the loader returns a configuration or throws ConfigError, nothing
// else; the line handler never throws, and its answer is one line of valid
// JSON (an object) whose numbers are all finite, with an OK solve exact.
#include <fuzzer/FuzzedDataProvider.h>
#include <nlohmann/json.hpp>

#include <cmath>

#include "commands.hpp"
#include "fuzz_support.hpp"
#include "json_io.hpp"

using namespace pcc;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  const int what = in.ConsumeIntegralInRange<int>(0, 3);  // the loader, fk, solve, actuate
  const std::string text = in.ConsumeRemainingBytesAsString();
  if (what == 0) {
    try {
      const Config c = parse_config(text, "fuzz.yaml");
      PCC_FUZZ_CHECK(c.daemon.rate_hz >= DaemonLimits::kMinRateHz && c.daemon.rate_hz <= DaemonLimits::kMaxRateHz,
                     "rate %g accepted", c.daemon.rate_hz);
      for (const auto& l : c.robot.segments)
        PCC_FUZZ_CHECK(l.length_min >= RobotLimits::kMinLength_m && l.length_max <= RobotLimits::kMaxLength_m &&
                           l.length_min <= l.length_nominal && l.length_nominal <= l.length_max,
                       "limits accepted: %g %g %g", l.length_min, l.length_nominal, l.length_max);
    } catch (const ConfigError&) {
      // the expected way to say no
    }
    return 0;
  }
  static const Solver solver(fuzz::bundled_config().robot, fuzz::bundled_config().solver);
  Configuration held = fuzz::bundled_config().robot.initial;
  const cli::Command command = what == 1 ? cli::Command::kFk : what == 2 ? cli::Command::kSolve : cli::Command::kActuate;
  bool invalid = false;
  const std::string line = text.substr(0, text.find('\n'));  // one line, as read_line hands it over
  static const Config tendon = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/tendon.yaml");
  const std::string answer =
      cli::answer_line(command, line, cli::LineRead::kLine, 1, &solver, &tendon.actuators, &held, &invalid);
  PCC_FUZZ_CHECK(answer.find('\n') == std::string::npos, "the answer spans lines");
  const nlohmann::json out = nlohmann::json::parse(answer, nullptr, false);
  PCC_FUZZ_CHECK(out.is_object(), "the answer is not a JSON object: %.200s", answer.c_str());
  PCC_FUZZ_CHECK(cli::all_numbers_finite(out), "a non-finite number in %.200s", answer.c_str());
  PCC_FUZZ_CHECK(invalid == (out.value("status", "") == "invalid"), "invalid flag disagrees");
  if (command == cli::Command::kSolve && out.value("status", "") == "ok")
    PCC_FUZZ_CHECK(out["position_error"].get<double>() <= 1e-9 && out["orientation_error"].get<double>() <= 1e-9,
                   "an ok answer that misses: %.200s", answer.c_str());
  return 0;
}
