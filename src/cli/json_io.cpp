#include "json_io.hpp"

#include <cmath>

#include <pcc/config.hpp>

namespace pcc::cli {

std::string describe(const nlohmann::json& j) {
  // Never dump() a container: it recurses (70 000 nested '[' overflow the
  // stack) and can be megabytes long. Strings may hold bytes that are not UTF-8.
  switch (j.type()) {
    case nlohmann::json::value_t::array: return "an array of " + std::to_string(j.size());
    case nlohmann::json::value_t::object: return "an object";
    case nlohmann::json::value_t::string:
      return "a string \"" + bounded_text(j.get_ref<const std::string&>(), 40) + "\"";
    default: return j.dump();  // null, true, false
  }
}

std::string dump_line(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

bool all_numbers_finite(const nlohmann::json& j) {
  // Only on results this tool built (a few levels deep), never on input.
  if (j.is_number_float()) return std::isfinite(j.get<double>());
  if (j.is_array() || j.is_object())
    for (const auto& v : j)
      if (!all_numbers_finite(v)) return false;
  return true;
}

void reject_unknown_keys(const nlohmann::json& j, std::initializer_list<const char*> allowed, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      throw InputError("unknown key '" + where + "." + bounded_text(it.key(), 40) + "' (expected: " + list + ")");
    }
  }
}

double require_number(const nlohmann::json& j, const char* key, const std::string& where) {
  const auto it = j.find(key);
  if (it == j.end()) throw InputError("missing key '" + where + "." + key + "'");
  if (!it->is_number()) throw InputError("'" + where + "." + key + "' must be a number, got " + describe(*it));
  const double v = it->get<double>();
  if (!std::isfinite(v)) throw InputError("'" + where + "." + key + "' is not finite");
  return v;
}

SegmentParams parse_segment(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw InputError("'" + where + "' must be an object {theta, phi, length}");
  reject_unknown_keys(j, {"theta", "phi", "length"}, where);
  SegmentParams q;
  q.theta = require_number(j, "theta", where);
  q.phi = require_number(j, "phi", where);
  q.length = require_number(j, "length", where);
  if (!(q.theta >= 0.0 && q.theta < 2.0 * M_PI))
    throw InputError("'" + where + ".theta' = " + std::to_string(q.theta) + " rad is outside [0, 2 pi)");
  if (!(q.length > 0.0)) throw InputError("'" + where + ".length' = " + std::to_string(q.length) + " m must be > 0");
  return q;
}

std::vector<SegmentParams> parse_segments(const nlohmann::json& j, const std::string& where, std::size_t max_segments) {
  if (!j.is_array() || j.empty()) throw InputError("'" + where + "' must be a non-empty array of segments");
  if (j.size() > max_segments)
    throw InputError("'" + where + "' has " + std::to_string(j.size()) + " segments, at most " +
                     std::to_string(max_segments) + " are supported");
  std::vector<SegmentParams> out;
  out.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) out.push_back(parse_segment(j[i], where + "[" + std::to_string(i) + "]"));
  return out;
}

nlohmann::json to_json(const SegmentParams& q) { return {{"theta", q.theta}, {"phi", q.phi}, {"length", q.length}}; }

nlohmann::json to_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

nlohmann::json quaternion_wxyz(const Mat3& R) {
  const Eigen::Quaterniond q = canonical_quaternion(R);
  return nlohmann::json::array({q.w(), q.x(), q.y(), q.z()});
}

}  // namespace pcc::cli
