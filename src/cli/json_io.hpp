// JSON-lines helpers of the pcc-ik command-line tool. Parsing errors are
// reported as exceptions carrying a message that names the offending field; the
// caller turns them into {"status": "invalid", "error": ...} lines.
#pragma once

#include <nlohmann/json.hpp>
#include <pcc/types.hpp>

#include <stdexcept>
#include <string>
#include <vector>

namespace pcc::cli {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// What a bad value is, for an error message: its type, and scalars cut short.
std::string describe(const nlohmann::json& j);

// One output line: invalid UTF-8 in any string is replaced, never thrown.
std::string dump_line(const nlohmann::json& j);

// Whether every floating-point number in a result is finite.
bool all_numbers_finite(const nlohmann::json& j);

// A finite number at j[key] (key path `where` for messages).
double require_number(const nlohmann::json& j, const char* key, const std::string& where);

// {"theta": rad, "phi": rad, "length": m}: theta in [0, 2 pi), length > 0, no other keys.
SegmentParams parse_segment(const nlohmann::json& j, const std::string& where);

// A list of segments; max_segments bounds its size.
std::vector<SegmentParams> parse_segments(const nlohmann::json& j, const std::string& where, std::size_t max_segments);

// Rejects keys of object j that are not in `allowed`.
void reject_unknown_keys(const nlohmann::json& j, std::initializer_list<const char*> allowed, const std::string& where);

nlohmann::json to_json(const SegmentParams& q);
nlohmann::json to_json(const Vec3& v);
nlohmann::json quaternion_wxyz(const Mat3& R);

}  // namespace pcc::cli
