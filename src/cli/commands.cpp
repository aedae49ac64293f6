#include "commands.hpp"

#include <cstdio>

#include <pcc/config.hpp>
#include <pcc/kinematics.hpp>

#include <cmath>
#include <vector>

#include "json_io.hpp"

namespace pcc::cli {
namespace {

constexpr std::size_t kMaxSegments = 64;

nlohmann::json fk_line(const std::string& line) {
  nlohmann::json in;
  try {
    in = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception& e) {  // parse errors and number overflow
    throw InputError(std::string("malformed JSON: ") + bounded_text(e.what(), 200));
  }
  if (!in.is_object()) throw InputError("each line must be a JSON object");
  reject_unknown_keys(in, {"segments"}, "line");
  if (!in.contains("segments")) throw InputError("missing key 'line.segments'");
  const std::vector<SegmentParams> q = parse_segments(in["segments"], "segments", kMaxSegments);
  std::vector<Frame> tips(q.size() + 1);
  forward_kinematics(q.data(), static_cast<int>(q.size()), tips.data());
  nlohmann::json tips_json = nlohmann::json::array();
  for (std::size_t i = 1; i < tips.size(); ++i) tips_json.push_back(to_json(tips[i].p));
  return {{"position", to_json(tips.back().p)},
          {"orientation", quaternion_wxyz(tips.back().R)},
          {"tips", tips_json}};
}

Vec3 parse_vec3(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end()) throw InputError(std::string("missing key 'line.") + key + "'");
  if (!it->is_array() || it->size() != 3) throw InputError(std::string("'") + key + "' must be [x, y, z] in m");
  Vec3 v;
  for (int i = 0; i < 3; ++i) {
    if (!(*it)[i].is_number()) throw InputError(std::string("'") + key + "' must hold numbers");
    v(i) = (*it)[i].get<double>();
  }
  return v;
}

nlohmann::json configuration_json(const Configuration& q) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& s : q) a.push_back(to_json(s));
  return a;
}

// One solve line; `held` is the configuration the next line starts from.
nlohmann::json actuators_json(const ActuatorModel& m, const RobotModel& robot, const Configuration& q) {
  ActuatorValues v;
  actuator_forward(m, robot, q, &v);
  nlohmann::json names = nlohmann::json::array(), lengths = nlohmann::json::array(), disp = nlohmann::json::array();
  for (int j = 0; j < v.count; ++j) {
    names.push_back(m.actuators[j].name.data());
    lengths.push_back(v.length[j]);
    disp.push_back(v.displacement[j]);
  }
  return {{"names", names}, {"lengths", lengths}, {"displacements", disp},
          {"within_limits", first_actuator_beyond_limits(m, v) < 0}};
}

// actuate: {"segments": [3 x {theta, phi, length}]} -> the actuators' lengths
// and displacements; {"lengths": [one per actuator]} -> the configuration.
nlohmann::json actuate_line(const std::string& line, const RobotModel& robot, const ActuatorModel& m) {
  nlohmann::json in;
  try {
    in = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("malformed JSON: ") + bounded_text(e.what(), 200));
  }
  if (!in.is_object()) throw InputError("each line must be a JSON object");
  reject_unknown_keys(in, {"segments", "lengths"}, "line");
  if (in.contains("segments") == in.contains("lengths"))
    throw InputError("give either 'segments' (to map to actuators) or 'lengths' (to map back)");
  if (in.contains("segments")) {
    const auto segs = parse_segments(in["segments"], "segments", 3);
    if (segs.size() != 3) throw InputError("'segments' must hold exactly 3 segments");
    Configuration q;
    std::copy(segs.begin(), segs.end(), q.begin());
    return actuators_json(m, robot, q);
  }
  const auto& l = in["lengths"];
  if (!l.is_array() || static_cast<int>(l.size()) != m.count)
    throw InputError("'lengths' must list " + std::to_string(m.count) + " lengths [m], one per actuator in the "
                     "configuration's order");
  std::vector<double> lengths;
  for (std::size_t j = 0; j < l.size(); ++j) {
    if (!l[j].is_number() || !std::isfinite(l[j].get<double>()))
      throw InputError("'lengths[" + std::to_string(j) + "]' must be a finite number, got " + describe(l[j]));
    lengths.push_back(l[j].get<double>());
  }
  const ActuatorInverse inv = actuator_inverse(m, lengths);
  nlohmann::json out = {{"status", to_string(inv.status)}};
  if (inv.status == ActuatorInverseStatus::kOk) {
    out["segments"] = configuration_json(inv.configuration);
    out["residual"] = inv.residual_m;
    // Lengths can solve the linear map yet describe no robot: a segment of
    // length <= 0, or bent beyond what a segment can bend.
    auto g = [](double x) {
      char b[32];
      std::snprintf(b, sizeof b, "%.6g", x);
      return std::string(b);
    };
    for (int i = 0; i < kNumSegments; ++i) {
      const SegmentParams& q = inv.configuration[i];
      const SegmentLimits& lim = robot.segments[i];
      std::string why;
      if (!(q.length > 0.0))
        why = "segment " + std::to_string(i + 1) + " would have length " + g(q.length) + " m <= 0";
      else if (q.theta > lim.theta_max + 1e-12)
        why = "segment " + std::to_string(i + 1) + " would bend " + g(q.theta) + " rad, beyond theta_max " + g(lim.theta_max) +
              " rad";
      if (!why.empty()) {
        out["status"] = "not_physical";
        out["error"] = "these lengths map to no physical configuration: " + why;
        break;
      }
    }
  }
  return out;
}

nlohmann::json solve_line(const std::string& line, const Solver& solver, Configuration* held, bool all) {
  nlohmann::json in;
  try {
    in = nlohmann::json::parse(line);
    if (!in.is_object()) throw InputError("each line must be a JSON object");
    // seq, time_s and configuration: the fields of `pcc-replay generate` streams.
    reject_unknown_keys(in, {"position", "orientation", "previous", "seq", "time_s", "configuration"},
                                  "line");
    TargetPose target;
    target.p_BT = parse_vec3(in, "position");
    const auto o = in.find("orientation");
    if (o == in.end()) throw InputError("missing key 'line.orientation'");
    if (!o->is_array() || o->size() != 4) throw InputError("'orientation' must be a quaternion [w, x, y, z]");
    for (int i = 0; i < 4; ++i)
      if (!(*o)[i].is_number()) throw InputError("'orientation' must hold numbers");
    target.q_BT = Eigen::Quaterniond((*o)[0].get<double>(), (*o)[1].get<double>(), (*o)[2].get<double>(),
                                     (*o)[3].get<double>());
    Configuration previous = *held;
    if (const auto p = in.find("previous"); p != in.end()) {
      if (!p->is_object()) throw InputError("'previous' must be {\"segments\": [...]}");
      reject_unknown_keys(*p, {"segments"}, "previous");
      if (!p->contains("segments")) throw InputError("missing key 'previous.segments'");
      const auto segs = parse_segments((*p)["segments"], "previous.segments", 3);
      if (segs.size() != 3) throw InputError("'previous.segments' must hold exactly 3 segments");
      std::copy(segs.begin(), segs.end(), previous.begin());
    }
    if (all) {
      const AllSolutions s = solver.solve_all(target, previous);
      nlohmann::json out = {{"status", to_string(s.status)}, {"count", s.count}};
      nlohmann::json list = nlohmann::json::array();
      for (int k = 0; k < s.count; ++k)
        list.push_back({{"segments", configuration_json(s.configuration[k])},
                        {"cost", s.cost[k]},
                        {"within_limits", s.within_limits[k]}});
      out["solutions"] = list;  // ordered as found; "best" indexes the least-J one within limits
      out["best"] = s.best >= 0 ? nlohmann::json(s.best) : nlohmann::json(nullptr);
      if (s.status != SolveStatus::kOk) out["error"] = s.reason;
      if (s.best >= 0) *held = s.configuration[s.best];
      return out;
    }
    const SolveResult r = solver.solve(target, previous);
    const Certificate& c = r.certificate;
    nlohmann::json out = {{"status", to_string(r.status)},
                          {"segments", configuration_json(r.configuration)},
                          {"position_error", r.position_error},
                          {"orientation_error", r.orientation_error},
                          {"cost", r.cost},
                          {"iterations", r.iterations},
                          {"solve_ns", r.solve_ns},
                          {"certificate",
                           {{"kkt", c.kkt},
                            {"minimal", c.minimal},
                            {"stationarity", std::isfinite(c.stationarity) ? nlohmann::json(c.stationarity) : nullptr},
                            {"active_limits", c.active_limits},
                            {"global_stage", c.global_stage},
                            {"candidates", c.candidates}}}};
    auto limit_json = [&](const LimitRef& l) {
      const bool actuator = l.kind == LimitRef::Kind::kActuatorMin || l.kind == LimitRef::Kind::kActuatorMax;
      nlohmann::json j = {{"limit", to_string(l.kind)}};
      if (actuator) j["actuator"] = solver.actuators().actuators[l.index].name.data();
      else j["segment"] = l.index + 1;
      return j;
    };
    if (r.binding.kind != LimitRef::Kind::kNone) out["binding"] = limit_json(r.binding);
    if (r.blocking.kind != LimitRef::Kind::kNone) out["blocking"] = limit_json(r.blocking);
    for (const char* echo : {"seq", "time_s"})
      if (const auto e = in.find(echo); e != in.end()) {
        if (!e->is_number()) throw InputError(std::string("'line.") + echo + "' must be a number");
        out[echo] = *e;
      }
    if (r.status != SolveStatus::kOk) {
      out["error"] = r.reason;
      out["position_error"] = nullptr;  // no answer for this target: the held configuration is repeated
      out["orientation_error"] = nullptr;
      out["cost"] = nullptr;
    }
    *held = r.configuration;
    return out;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("malformed JSON: ") + bounded_text(e.what(), 200));
  }
}

}  // namespace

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

std::string answer_line(Command command, const std::string& line, LineRead kind, long line_no, const Solver* solver,
                        const ActuatorModel* actuators, Configuration* held, bool* invalid) {
  nlohmann::json result;
  *invalid = false;
  try {
    if (kind == LineRead::kTooLong) throw InputError("longer than " + std::to_string(kMaxLineBytes >> 20) + " MiB: skipped");
    if (command == Command::kFk) {
      result = fk_line(line);
    } else if (command == Command::kActuate) {
      result = actuate_line(line, solver->model(), *actuators);
    } else {
      result = solve_line(line, *solver, held, command == Command::kSolveAll);
      if (actuators && actuators->count > 0 && command == Command::kSolve) result["actuators"] = actuators_json(*actuators, solver->model(), *held);
    }
    if (!all_numbers_finite(result))  // never an answer with a non-finite number in it
      throw InputError("the result is not finite (the input is too large to compute with)");
  } catch (const std::exception& e) {
    *invalid = true;
    result = {{"status", "invalid"}, {"error", "line " + std::to_string(line_no) + ": " + bounded_text(e.what(), 300)}};
    if (command == Command::kSolve || command == Command::kSolveAll)
      result["segments"] = configuration_json(*held);  // held unchanged
  }
  *invalid = *invalid || result.value("status", "") == "invalid";  // the solver's own "invalid" too
  return dump_line(result);
}

}  // namespace pcc::cli
