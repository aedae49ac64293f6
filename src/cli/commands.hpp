// The line handlers of the pcc-ik command-line tool: one JSON request line in,
// one JSON answer line out, never an exception (bad input is an "invalid"
// line). Shared by pcc-ik and the fuzzer (fuzz/fuzz_cli_config.cpp).
#pragma once

#include <pcc/actuators.hpp>
#include <pcc/solver.hpp>

#include <cstddef>
#include <istream>
#include <string>

namespace pcc::cli {

enum class Command { kFk, kSolve, kSolveAll, kActuate };

// Input lines are bounded: a JSON request is a few hundred bytes.
constexpr std::size_t kMaxLineBytes = 1 << 20;

enum class LineRead { kLine, kTooLong, kBinary, kEnd };

// One line without its '\n'. A line over kMaxLineBytes is read to its end but
// not kept (kTooLong); a NUL byte means the input is not text (kBinary).
LineRead read_line(std::istream& in, std::string* line);

// The answer to request line `line_no` (kLine or kTooLong): a JSON object as
// one line of text, whose numbers are all finite. `solver` and `held` (the
// configuration the next solve starts from) are for kSolve, `actuators` (may be
// null) for kSolve (the answer's actuator values) and kActuate. Sets
// *invalid when the answer is {"status": "invalid", ...}.
std::string answer_line(Command command, const std::string& line, LineRead kind, long line_no, const Solver* solver,
                        const ActuatorModel* actuators, Configuration* held, bool* invalid);

}  // namespace pcc::cli
