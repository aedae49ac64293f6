#include <pcc/config.hpp>

#include <yaml-cpp/yaml.h>

#include <arpa/inet.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <tuple>
#include <fstream>
#include <sstream>
#include <vector>

namespace pcc {
namespace {

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const YAML::Node& at, const std::string& path, const std::string& what) const {
    std::ostringstream os;
    os << source_;
    if (at.IsDefined() && at.Mark().line >= 0) os << ":" << at.Mark().line + 1;
    os << ": " << (path.empty() ? "" : "'" + path + "' ") << what;
    throw ConfigError(os.str());
  }

  void expect_map(const YAML::Node& n, const std::string& path) const {
    if (!n.IsMap()) fail(n, path, "must be a mapping");
  }

  void only_keys(const YAML::Node& n, const std::string& path, std::initializer_list<const char*> allowed) const {
    only_keys(n, path, std::vector<const char*>(allowed));
  }
  void only_keys(const YAML::Node& n, const std::string& path, const std::vector<const char*>& allowed) const {
    std::vector<std::string> seen;
    for (const auto& kv : n) {
      // `? {a: 1}` makes a mapping a key: there is no name to check or report.
      if (!kv.first.IsScalar()) fail(kv.first, path, "has a key that is not a plain name");
      const std::string key = kv.first.Scalar();
      // yaml-cpp keeps duplicate keys silently; one of them would be ignored.
      if (std::find(seen.begin(), seen.end(), key) != seen.end())
        fail(kv.first, join(path, key), "appears twice");
      seen.push_back(key);
      bool ok = false;
      for (const char* a : allowed) ok = ok || key == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        fail(kv.first, join(path, key), "is not a known key (expected one of: " + list + ")");
      }
    }
  }

  YAML::Node require(const YAML::Node& n, const std::string& path, const char* key) const {
    const YAML::Node v = n[key];
    if (!v.IsDefined() || v.IsNull()) fail(n, join(path, key), "is missing");
    return v;
  }

  double number(const YAML::Node& n, const std::string& path) const {
    if (!n.IsScalar()) fail(n, path, "must be a number");
    double v;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, path, "must be a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) fail(n, path, "must be finite, got '" + n.Scalar() + "'");
    return v;
  }

  bool boolean(const YAML::Node& n, const std::string& path) const {
    bool v = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) fail(n, path, "must be true or false");
    return v;
  }

  int integer(const YAML::Node& n, const std::string& path) const {
    if (!n.IsScalar()) fail(n, path, "must be an integer");
    try {
      return n.as<int>();
    } catch (const YAML::Exception&) {
      fail(n, path, "must be an integer, got '" + n.Scalar() + "'");
    }
  }

  /// One key of a section, spelled once: its name and how its value is read
  /// (given the node and the key path). A null value is read like any other
  /// (a number key refuses it), unless the key is optional().
  struct Key {
    const char* name;
    std::function<void(const YAML::Node&, const std::string&)> read;
  };
  /// The mapping `n` at `path` (absent or null: nothing to read): every key
  /// must be in the table (unknown, misspelt and duplicate keys are refused
  /// with the list), and each one present is read by its entry; a nested
  /// section's entry calls section() again, which takes null as absent.
  void section(const YAML::Node& n, const std::string& path, const std::vector<Key>& keys) const {
    if (!n.IsDefined() || n.IsNull()) return;
    expect_map(n, path);
    std::vector<const char*> names;
    for (const Key& k : keys) names.push_back(k.name);
    only_keys(n, path, names);
    for (const Key& k : keys) {
      const YAML::Node v = n[k.name];
      if (v.IsDefined()) k.read(v, join(path, k.name));
    }
  }
  /// The same key with a null value taken as absent (the default stays).
  static Key optional(Key k) {
    auto read = std::move(k.read);
    k.read = [read](const YAML::Node& v, const std::string& path) {
      if (!v.IsNull()) read(v, path);
    };
    return k;
  }
  /// A number within (lo, hi] (or [lo, hi] when lo_closed), in `unit`.
  Key bounded(const char* name, double* field, double lo, double hi, const char* unit, bool lo_closed = false,
              const char* note = "") const {
    return {name, [=](const YAML::Node& v, const std::string& path) {
              *field = number(v, path);
              if (!((lo_closed ? *field >= lo : *field > lo) && *field <= hi))
                fail(v, path, "= " + fmt(*field) + (*unit ? std::string(" ") + unit : "") + " is outside " +
                                  (lo_closed ? "[" : "(") + fmt(lo) + ", " + fmt(hi) + "]" + note);
            }};
  }
  Key text(const char* name, std::string* field) const {
    return {name, [=](const YAML::Node& v, const std::string& path) {
              if (!v.IsScalar()) fail(v, path, "must be a string");
              *field = v.Scalar();
            }};
  }
  Key flag(const char* name, bool* field) const {
    return {name, [=](const YAML::Node& v, const std::string& path) { *field = boolean(v, path); }};
  }
  Key real(const char* name, double* field) const {
    return {name, [=](const YAML::Node& v, const std::string& path) { *field = number(v, path); }};
  }
  Key whole(const char* name, int* field) const {
    return {name, [=](const YAML::Node& v, const std::string& path) { *field = integer(v, path); }};
  }

  static std::string fmt(double v) {
    std::ostringstream os;
    os.precision(10);
    os << v;
    return os.str();
  }
  static std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }
  static std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

 private:
  std::string source_;
};

std::string num(double v) { return Reader::fmt(v); }

SegmentLimits parse_limits(const Reader& rd, const YAML::Node& n, const std::string& path) {
  rd.expect_map(n, path);
  rd.only_keys(n, path, {"length_min", "length_max", "length_nominal", "theta_max"});
  SegmentLimits l;
  l.length_min = rd.number(rd.require(n, path, "length_min"), path + ".length_min");
  l.length_max = rd.number(rd.require(n, path, "length_max"), path + ".length_max");
  l.length_nominal = rd.number(rd.require(n, path, "length_nominal"), path + ".length_nominal");
  l.theta_max = rd.number(rd.require(n, path, "theta_max"), path + ".theta_max");
  // Bounds that no continuum robot leaves: they catch wrong units (mm for m) and nonsense (1e308).
  if (!(l.length_min >= RobotLimits::kMinLength_m))
    rd.fail(n["length_min"], path + ".length_min",
            "= " + num(l.length_min) + " m must be at least " + num(RobotLimits::kMinLength_m) + " m");
  if (!(l.length_max <= RobotLimits::kMaxLength_m))
    rd.fail(n["length_max"], path + ".length_max",
            "= " + num(l.length_max) + " m is above " + num(RobotLimits::kMaxLength_m) + " m");
  if (l.length_min > l.length_max)
    rd.fail(n["length_max"], path + ".length_max",
            "= " + num(l.length_max) + " m is less than length_min = " + num(l.length_min) + " m");
  if (!(l.length_nominal >= l.length_min && l.length_nominal <= l.length_max))
    rd.fail(n["length_nominal"], path + ".length_nominal",
            "= " + num(l.length_nominal) + " m is outside [length_min, length_max] = [" + num(l.length_min) + ", " +
                num(l.length_max) + "] m");
  if (!(l.theta_max >= RobotLimits::kMinThetaMax_rad && l.theta_max < 2.0 * M_PI))
    rd.fail(n["theta_max"], path + ".theta_max",
            "= " + num(l.theta_max) + " rad is outside [" + num(RobotLimits::kMinThetaMax_rad) + ", 2 pi)");
  return l;
}

SegmentParams parse_segment(const Reader& rd, const YAML::Node& n, const std::string& path, const SegmentLimits& l) {
  rd.expect_map(n, path);
  rd.only_keys(n, path, {"theta", "phi", "length"});
  SegmentParams q;
  q.theta = rd.number(rd.require(n, path, "theta"), path + ".theta");
  q.phi = wrap_to_pi(rd.number(rd.require(n, path, "phi"), path + ".phi"));
  q.length = rd.number(rd.require(n, path, "length"), path + ".length");
  if (!(q.theta >= 0.0 && q.theta <= l.theta_max))
    rd.fail(n["theta"], path + ".theta", "= " + num(q.theta) + " rad is outside [0, theta_max = " + num(l.theta_max) + "]");
  if (!(q.length >= l.length_min && q.length <= l.length_max))
    rd.fail(n["length"], path + ".length",
            "= " + num(q.length) + " m is outside [" + num(l.length_min) + ", " + num(l.length_max) + "] m");
  if (q.theta == 0.0) q.phi = 0.0;
  return q;
}

Config parse_config_checked(const std::string& text, const std::string& source);

// actuators: {kind, angle_unit, groups: [{segment, radius, angles, names, displacement | length}]}
ActuatorModel parse_actuators(const Reader& rd, const YAML::Node& n, const RobotModel& robot) {
  rd.expect_map(n, "actuators");
  rd.only_keys(n, "actuators", {"kind", "angle_unit", "groups"});
  auto word = [&](const char* key, std::initializer_list<const char*> allowed) {
    const YAML::Node v = rd.require(n, "actuators", key);
    const std::string path = std::string("actuators.") + key;
    if (!v.IsScalar()) rd.fail(v, path, "must be a word");
    std::string list;
    for (const char* a : allowed) {
      if (v.Scalar() == a) return v.Scalar();
      list += std::string(list.empty() ? "" : " or ") + a;
    }
    rd.fail(v, path, "must be " + list + ", got '" + bounded_text(v.Scalar()) + "'");
  };
  const bool tendon = word("kind", {"tendon", "chamber"}) == "tendon";
  const double to_rad = word("angle_unit", {"degrees", "radians"}) == "degrees" ? M_PI / 180.0 : 1.0;
  const YAML::Node groups = rd.require(n, "actuators", "groups");
  if (!groups.IsSequence() || groups.size() == 0) rd.fail(groups, "actuators.groups", "must be a non-empty list");
  ActuatorModel m;
  std::vector<std::string> names;
  for (std::size_t gi = 0; gi < groups.size(); ++gi) {
    const YAML::Node g = groups[gi];
    const std::string path = Reader::index("actuators.groups", gi);
    rd.expect_map(g, path);
    rd.only_keys(g, path, {"segment", "radius", "angles", "names", "displacement", "length"});
    const YAML::Node segn = rd.require(g, path, "segment");
    const int seg = rd.integer(segn, path + ".segment");
    if (seg < 1 || seg > kNumSegments) rd.fail(segn, path + ".segment", "= " + std::to_string(seg) + " must be 1, 2 or 3");
    const int first = tendon ? 0 : seg - 1, last = seg - 1, crossed = last - first + 1;
    // radius [m]: one number for every segment crossed, or one per segment crossed (base to tip)
    std::array<double, kNumSegments> radius{};
    const YAML::Node rn = rd.require(g, path, "radius");
    if (rn.IsSequence()) {
      if (static_cast<int>(rn.size()) != crossed)
        rd.fail(rn, path + ".radius", "lists " + std::to_string(rn.size()) + " radii for the " + std::to_string(crossed) +
                                          " segment(s) this group crosses");
      for (int i = 0; i < crossed; ++i) radius[first + i] = rd.number(rn[i], Reader::index(path + ".radius", i));
    } else {
      const double r = rd.number(rn, path + ".radius");
      for (int i = first; i <= last; ++i) radius[i] = r;
    }
    for (int i = first; i <= last; ++i) {
      if (!(radius[i] > 0.0 && radius[i] <= 1.0)) rd.fail(rn, path + ".radius", "= " + num(radius[i]) + " m must be in (0, 1] m");
      // The offset-line map holds while kappa r < 1; the largest curvature
      // within the limits is theta_max / length_min.
      const SegmentLimits& l = robot.segments[i];
      const double kr = radius[i] * l.theta_max / l.length_min;
      if (!(kr < 1.0))
        rd.fail(rn, path + ".radius",
                "= " + num(radius[i]) + " m in segment " + std::to_string(i + 1) + ": at its largest curvature " +
                    "(theta_max / length_min = " + num(l.theta_max / l.length_min) + " 1/m) kappa r = " + num(kr) +
                    " >= 1, where an offset line has no length (lower theta_max or the radius, or raise length_min)");
    }
    const YAML::Node an = rd.require(g, path, "angles");
    if (!an.IsSequence() || an.size() == 0) rd.fail(an, path + ".angles", "must be a non-empty list, one angle per actuator");
    const YAML::Node nn = g["names"];
    if (nn.IsDefined() && (!nn.IsSequence() || nn.size() != an.size()))
      rd.fail(nn, path + ".names", "must list one name per angle (" + std::to_string(an.size()) + ")");
    Actuator span;  // the segments every actuator of the group crosses
    span.first_segment = first, span.last_segment = last;
    const double nominal = actuator_straight_length(span, robot);  // a length limit minus this is a displacement
    double dmin = -INFINITY, dmax = INFINITY;
    const bool has_disp = g["displacement"].IsDefined(), has_len = g["length"].IsDefined();
    if (has_disp && has_len) rd.fail(g, path, "gives both displacement and length limits: give one");
    if (has_disp || has_len) {
      const char* key = has_disp ? "displacement" : "length";
      const YAML::Node lim = g[key];
      const std::string lpath = path + "." + key;
      rd.expect_map(lim, lpath);
      rd.only_keys(lim, lpath, {"min", "max"});
      dmin = rd.number(rd.require(lim, lpath, "min"), lpath + ".min");
      dmax = rd.number(rd.require(lim, lpath, "max"), lpath + ".max");
      if (!(dmin < dmax)) rd.fail(lim, lpath, "min = " + num(dmin) + " m must be below max = " + num(dmax) + " m");
      if (has_len) dmin -= nominal, dmax -= nominal;  // kept as displacements
      if (!(dmin <= 0.0 && dmax >= 0.0))
        rd.fail(lim, lpath, "excludes the straight robot at nominal lengths (displacement 0): the limits cannot hold there");
    }
    for (std::size_t k = 0; k < an.size(); ++k) {
      if (m.count >= kMaxActuators)
        rd.fail(an, path + ".angles", "more than " + std::to_string(kMaxActuators) + " actuators in all");
      Actuator& a = m.actuators[m.count++];
      a.kind = tendon ? ActuatorKind::kTendon : ActuatorKind::kChamber;
      a.first_segment = first;
      a.last_segment = last;
      a.radius = radius;
      const double angle = rd.number(an[k], Reader::index(path + ".angles", k)) * to_rad;
      for (int i = first; i <= last; ++i) a.angle[i] = angle;
      a.displacement_min = dmin;
      a.displacement_max = dmax;
      std::string name = nn.IsDefined() ? (nn[k].IsScalar() ? nn[k].Scalar() : std::string())
                                        : std::string(tendon ? "t" : "c") + std::to_string(seg) + "." + std::to_string(k + 1);
      if (name.empty() || name.size() >= a.name.size())
        rd.fail(nn.IsDefined() ? nn[k] : an[k], Reader::index(path + ".names", k), "must be a name of 1 to 31 characters");
      // status_t.actuator_names joins them with commas, and drivers map by name.
      if (!std::all_of(name.begin(), name.end(), [](char c) {
            return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
          }))
        rd.fail(nn[k], Reader::index(path + ".names", k),
                "'" + bounded_text(name, 40) + "' must be an identifier (letters, digits, '.', '_', '-')");
      if (std::find(names.begin(), names.end(), name) != names.end())
        rd.fail(nn.IsDefined() ? nn[k] : an[k], Reader::index(path + ".names", k), "'" + name + "' is used twice");
      names.push_back(name);
      std::copy(name.begin(), name.end(), a.name.begin());
    }
  }
  return m;
}
constexpr std::size_t kMaxConfigBytes = 1 << 20;  // [bytes]

}  // namespace

std::string bounded_text(const std::string& text, std::size_t max_chars) {
  if (text.size() <= max_chars) return text;
  return text.substr(0, max_chars) + "... (" + std::to_string(text.size()) + " bytes)";
}

Config parse_config(const std::string& text, const std::string& source) {
  try {
    return parse_config_checked(text, source);
  } catch (const YAML::Exception& e) {  // a conversion that no check above foresaw: still a clear error
    throw ConfigError(source + ": " + bounded_text(e.what()));
  }
}

namespace {
Config parse_config_checked(const std::string& text, const std::string& source) {
  const Reader rd(source);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": not valid YAML: " + e.what());
  }
  Config cfg;
  if (!root.IsDefined() || root.IsNull()) throw ConfigError(source + ": the file is empty (a 'robot' section is required)");
  rd.expect_map(root, "");
  rd.only_keys(root, "", {"robot", "solver", "daemon", "actuators"});

  const YAML::Node robot = rd.require(root, "", "robot");
  rd.expect_map(robot, "robot");
  rd.only_keys(robot, "robot", {"segments", "initial"});
  const YAML::Node segs = rd.require(robot, "robot", "segments");
  if (!segs.IsSequence() || segs.size() != kNumSegments)
    rd.fail(segs, "robot.segments", "must be a list of exactly 3 segments (base to tip)");
  for (std::size_t i = 0; i < kNumSegments; ++i)
    cfg.robot.segments[i] = parse_limits(rd, segs[i], Reader::index("robot.segments", i));

  cfg.robot.initial = straight_configuration(cfg.robot);
  const YAML::Node init = robot["initial"];
  if (init.IsDefined() && !init.IsNull()) {
    if (init.IsScalar()) {
      if (init.Scalar() == "measured")
        cfg.initial_measured = true;
      else if (init.Scalar() != "straight")
        rd.fail(init, "robot.initial",
                "must be 'straight', 'measured' or a list of 3 {theta, phi, length}, got '" + bounded_text(init.Scalar()) +
                    "'");
    } else if (init.IsSequence() && init.size() == kNumSegments) {
      for (std::size_t i = 0; i < kNumSegments; ++i)
        cfg.robot.initial[i] = parse_segment(rd, init[i], Reader::index("robot.initial", i), cfg.robot.segments[i]);
    } else {
      rd.fail(init, "robot.initial", "must be 'straight', 'measured' or a list of 3 {theta, phi, length}");
    }
  }

  double budget_us = 0.0;
  rd.section(root["solver"], "solver", {
      {"weights", [&](const YAML::Node& v, const std::string& path) {
         // J mixes the two: a ratio beyond 1e12 leaves one term below the other's rounding.
         rd.section(v, path, {rd.bounded("bending", &cfg.solver.weights.bending, RobotLimits::kMinWeight,
                                         RobotLimits::kMaxWeight, "", true),
                              rd.bounded("length", &cfg.solver.weights.length, RobotLimits::kMinWeight,
                                         RobotLimits::kMaxWeight, "", true)});
       }},
      Reader::optional({"max_iterations", [&](const YAML::Node& v, const std::string& path) {
         cfg.solver.max_iterations = rd.integer(v, path);
         if (cfg.solver.max_iterations < 1 || cfg.solver.max_iterations > 1000)
           rd.fail(v, path, "= " + std::to_string(cfg.solver.max_iterations) + " is outside [1, 1000]");
       }}),
      // The bound on one solve's work over all its phases; a search it cuts
      // ends search_stopped (SEARCH_STOPPED), which names this key.
      Reader::optional({"max_total_iterations", [&](const YAML::Node& v, const std::string& path) {
         cfg.solver.max_total_iterations = rd.integer(v, path);
         if (cfg.solver.max_total_iterations < 1 || cfg.solver.max_total_iterations > RobotLimits::kMaxTotalIterations)
           rd.fail(v, path, "= " + std::to_string(cfg.solver.max_total_iterations) + " is outside [1, " +
                                std::to_string(RobotLimits::kMaxTotalIterations) + "]");
       }}),
      Reader::optional(rd.bounded("budget_us", &budget_us, 0.0, 1e7, "us", true, " (0: no budget of its own)")),
      // solver.posture: {weight, configuration}: the pull toward a preferred pose.
      Reader::optional({"posture", [&](const YAML::Node& v, const std::string& path) {
         rd.expect_map(v, path);
         rd.require(v, path, "weight");  // a posture section without its weight is a mistake, not "off"
         rd.section(v, path, {
             rd.bounded("weight", &cfg.solver.posture.weight, 0.0, 1.0, "", true, " (0: off)"),
             Reader::optional({"configuration", [&](const YAML::Node& c, const std::string& cpath) {
                Configuration q = straight_configuration(cfg.robot);
                if (c.IsSequence() && c.size() == kNumSegments) {
                  for (std::size_t i = 0; i < kNumSegments; ++i)
                    q[i] = parse_segment(rd, c[i], Reader::index(cpath, i), cfg.robot.segments[i]);
                } else if (!(c.IsScalar() && c.Scalar() == "straight")) {
                  rd.fail(c, cpath, "must be 'straight' or a list of 3 {theta, phi, length}");
                }
                cfg.solver.posture.configuration = q;
              }}),
         });
       }}),
  });
  cfg.solver.time_budget_ns = static_cast<std::int64_t>(budget_us * 1e3);
  const YAML::Node act = root["actuators"];
  if (act.IsDefined() && !act.IsNull()) cfg.actuators = parse_actuators(rd, act, cfg.robot);
  const YAML::Node daemon = root["daemon"];
  if (daemon.IsDefined() && !daemon.IsNull()) {
    DaemonConfig& d = cfg.daemon;
    // Each key once: its name, its field, its range and unit. The ranges of
    // the top-level numbers are validate_daemon_config's (the command line's
    // overrides are checked by it too).
    rd.section(daemon, "daemon", {
        rd.real("rate_hz", &d.rate_hz),
        Reader::optional(rd.text("lcm_url", &d.lcm_url)),
        rd.real("status_rate_hz", &d.status_rate_hz),
        rd.real("target_timeout_s", &d.target_timeout_s),
        rd.flag("local_only", &d.local_only),
        rd.flag("require_enable", &d.require_enable),
        rd.real("solve_budget_fraction", &d.solve_budget_fraction),
        rd.flag("search_beyond_budget", &d.search_beyond_budget),
        {"tick_phase", [&](const YAML::Node& v, const std::string& path) {
           const std::string mode = v.IsScalar() ? v.Scalar() : std::string();
           if (!v.IsScalar()) rd.fail(v, path, "must be a string");
           if (mode != "free" && mode != "follow_targets")
             rd.fail(v, path, "must be free or follow_targets, got '" + bounded_text(mode) + "'");
           d.tick_phase = mode == "free" ? TickPhase::kFree : TickPhase::kFollowTargets;
         }},
        rd.real("tick_phase_margin_us", &d.tick_phase_margin_us),
        {"channels", [&](const YAML::Node& v, const std::string& path) {
           rd.section(v, path, {rd.text("target", &d.channel_target),
                                rd.text("configuration", &d.channel_configuration),
                                rd.text("status", &d.channel_status), rd.text("actuators", &d.channel_actuators),
                                rd.text("actuator_state", &d.channel_actuator_state),
                                rd.text("command", &d.channel_command),
                                rd.text("configuration_target", &d.channel_configuration_target)});
         }},
        {"motion", [&](const YAML::Node& v, const std::string& path) {
           const char* no_cap = " (omit it: no cap)";
           rd.section(v, path, {rd.bounded("max_bending_rate", &d.motion.max_bending_rate, 0.0, 1e6, "rad/s", false, no_cap),
                                rd.bounded("max_length_rate", &d.motion.max_length_rate, 0.0, 1e6, "m/s", false, no_cap),
                                rd.bounded("max_actuator_rate", &d.motion.max_actuator_rate, 0.0, 1e6, "m/s", false, no_cap),
                                rd.bounded("max_goal_distance", &d.motion.max_goal_distance, 0.0, 1e6, "", false, no_cap),
                                rd.bounded("max_bending_accel", &d.motion.max_bending_accel, 0.0, 1e9, "rad/s^2", false, no_cap),
                                rd.bounded("max_length_accel", &d.motion.max_length_accel, 0.0, 1e9, "m/s^2", false, no_cap),
                                rd.bounded("max_actuator_accel", &d.motion.max_actuator_accel, 0.0, 1e9, "m/s^2", false, no_cap)});
         }},
        {"measured", [&](const YAML::Node& v, const std::string& path) {
           rd.section(v, path, {rd.bounded("timeout_s", &d.measured.timeout_s, 0.0, 60.0, "s"),
                                rd.bounded("max_residual", &d.measured.max_residual, 0.0, 0.1, "m"),
                                rd.bounded("max_tracking_error", &d.measured.max_tracking_error, 0.0, 1.0, "m")});
         }},
        {"realtime", [&](const YAML::Node& v, const std::string& path) {
           rd.section(v, path, {rd.whole("priority", &d.realtime_priority), rd.flag("lock_memory", &d.realtime_lock_memory),
                                rd.whole("cpu", &d.realtime_cpu)});
         }},
    });
    try {
      validate_daemon_config(d);
    } catch (const ConfigError& e) {
      throw ConfigError(source + ": " + e.what());
    }
  }
  if (cfg.actuators.count > 0 && !cfg.initial_measured) {
    ActuatorValues v;
    actuator_forward(cfg.actuators, cfg.robot, cfg.robot.initial, &v);
    const int j = first_actuator_beyond_limits(cfg.actuators, v);
    if (j >= 0) {
      const Actuator& a = cfg.actuators.actuators[j];
      const bool low = v.displacement[j] < a.displacement_min;
      rd.fail(robot["initial"], "robot.initial",
              "puts " + std::string(a.name.data()) + " at displacement " + num(v.displacement[j]) + " m, beyond its " +
                  (low ? "min " : "max ") + num(low ? a.displacement_min : a.displacement_max) +
                  " m: every command from the first tick would be outside the actuator limits");
    }
  }
  {
    // A cap so small that the robot could not cross its range in a day is a
    // mistake (units?), not a cap: the daemon would say MOVING for ever.
    double bend_range = 0.0, length_range = 0.0;
    for (const SegmentLimits& l : cfg.robot.segments)
      bend_range = std::max(bend_range, 2.0 * l.theta_max), length_range = std::max(length_range, l.length_max - l.length_min);
    const double day_s = 86400.0;
    const MotionLimits& mo = cfg.daemon.motion;
    const std::tuple<const char*, double, double, const char*> caps[] = {
        {"max_bending_rate", mo.max_bending_rate, bend_range / day_s, "rad/s"},
        {"max_length_rate", mo.max_length_rate, length_range / day_s, "m/s"},
        {"max_actuator_rate", mo.max_actuator_rate, length_range / day_s, "m/s"},
        // From rest across the range in a day: a = 4 range / day^2.
        {"max_bending_accel", mo.max_bending_accel, 4.0 * bend_range / (day_s * day_s), "rad/s^2"},
        {"max_length_accel", mo.max_length_accel, 4.0 * length_range / (day_s * day_s), "m/s^2"},
        {"max_actuator_accel", mo.max_actuator_accel, 4.0 * length_range / (day_s * day_s), "m/s^2"}};
    for (const auto& [key, value, least, unit] : caps)
      if (value > 0.0 && value < least)
        rd.fail(root["daemon"]["motion"][key], std::string("daemon.motion.") + key,
                "= " + num(value) + " " + unit + " would take more than a day to cross the robot's range (at least " +
                    num(least) + " " + unit + "; omit the key for no cap)");
  }
  if (cfg.initial_measured && cfg.actuators.count == 0)
    rd.fail(robot["initial"], "robot.initial",
            "= measured needs an `actuators:` section (the drivers' lengths are mapped to a configuration)");
  if (cfg.initial_measured && actuator_inverse_status(cfg.actuators) != ActuatorInverseStatus::kOk)
    rd.fail(robot["initial"], "robot.initial",
            std::string("= measured needs actuators that determine every segment (3 or more at non-collinear "
                        "angles per segment): ") + to_string(actuator_inverse_status(cfg.actuators)));
  for (const auto& [key, value] : {std::pair<const char*, double>{"max_actuator_rate", cfg.daemon.motion.max_actuator_rate},
                                   {"max_actuator_accel", cfg.daemon.motion.max_actuator_accel}})
    if (value > 0.0 && cfg.actuators.count == 0)
      rd.fail(root["daemon"]["motion"][key], std::string("daemon.motion.") + key,
              "needs an `actuators:` section (there are no actuators to cap)");
  return cfg;
}
}  // namespace

void validate_daemon_config(const DaemonConfig& d) {
  using L = DaemonLimits;
  auto bad = [](const std::string& what) { throw ConfigError(what); };
  if (!(d.rate_hz >= L::kMinRateHz && d.rate_hz <= L::kMaxRateHz))
    bad("'daemon.rate_hz' = " + num(d.rate_hz) + " Hz is outside [" + num(L::kMinRateHz) + ", " + num(L::kMaxRateHz) +
        "]");
  if (!(d.status_rate_hz >= d.rate_hz * L::kMinStatusRatio && d.status_rate_hz <= d.rate_hz))
    bad("'daemon.status_rate_hz' = " + num(d.status_rate_hz) + " Hz is outside [rate_hz / 1e6, rate_hz] = [" +
        num(d.rate_hz * L::kMinStatusRatio) + ", " + num(d.rate_hz) + "]");
  const double min_timeout_s = L::kMinTimeoutPeriods / d.rate_hz;
  if (!(d.target_timeout_s >= min_timeout_s && d.target_timeout_s <= L::kMaxTimeoutS))
    bad("'daemon.target_timeout_s' = " + num(d.target_timeout_s) + " s is outside [2 periods, " +
        num(L::kMaxTimeoutS) + "] = [" + num(min_timeout_s) + ", " + num(L::kMaxTimeoutS) + "] s");
  if (!(d.solve_budget_fraction > 0.0 && d.solve_budget_fraction <= 0.9))
    bad("'daemon.solve_budget_fraction' = " + num(d.solve_budget_fraction) +
        " is outside (0, 0.9] (the rest of the period is for decoding, publishing and the timer)");
  if (!(d.tick_phase_margin_us >= 0.0 && d.tick_phase_margin_us <= 0.5e6 / d.rate_hz))
    bad("'daemon.tick_phase_margin_us' = " + num(d.tick_phase_margin_us) + " us is outside [0, half a period = " +
        num(0.5e6 / d.rate_hz) + " us]");
  if (d.realtime_priority < 0 || d.realtime_priority > 99)
    bad("'daemon.realtime.priority' = " + std::to_string(d.realtime_priority) + " is outside [0, 99] (0 = not requested)");
  if (d.realtime_cpu < -1 || d.realtime_cpu > 4095)
    bad("'daemon.realtime.cpu' = " + std::to_string(d.realtime_cpu) + " must be -1 or a CPU index below 4096");
  const std::pair<const char*, const std::string*> channels[] = {
      {"target", &d.channel_target}, {"configuration", &d.channel_configuration}, {"status", &d.channel_status},
      {"actuators", &d.channel_actuators}, {"actuator_state", &d.channel_actuator_state},
      {"command", &d.channel_command}, {"configuration_target", &d.channel_configuration_target}};
  for (const auto& [key, c] : channels) {
    // LCM subscribes by regular expression: literal names only, so that a
    // channel means exactly that channel ('.' is escaped when subscribing).
    const bool literal = std::all_of(c->begin(), c->end(), [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.' || ch == '/';
    });
    if (c->empty() || c->size() > L::kMaxChannelLength || !literal)
      bad(std::string("'daemon.channels.") + key + "' = '" + bounded_text(*c) +
          "' must be 1 to 63 characters of A-Z, a-z, 0-9, '_', '-', '.', '/' (a channel name, not a pattern)");
  }
  constexpr int kChannels = sizeof channels / sizeof channels[0];
  for (int i = 0; i < kChannels; ++i)
    for (int j = i + 1; j < kChannels; ++j)
      if (*channels[i].second == *channels[j].second)
        bad("'daemon.channels' must be seven different channels ('" + *channels[i].second + "' is both " +
            channels[i].first + " and " + channels[j].first + ")");
  if (!d.lcm_url.empty()) {
    LcmUrl u;
    try {
      u = parse_lcm_url(d.lcm_url);
    } catch (const ConfigError& e) {
      bad(std::string("'daemon.lcm_url': ") + e.what());
    }
    if (u.ttl > 0 && d.local_only)
      bad("'daemon.lcm_url' = '" + d.lcm_url + "' has ttl=" + std::to_string(u.ttl) +
          ": traffic would leave this host; set daemon.local_only: false to allow it");
  }
}


LcmUrl parse_lcm_url(const std::string& url) {
  LcmUrl u;
  const std::size_t sep = url.find("://");
  if (sep == std::string::npos) throw ConfigError("'" + bounded_text(url) + "' is not an LCM URL (provider://address?options)");
  u.provider = url.substr(0, sep);
  if (u.provider == "memq") {
    if (url.size() != sep + 3) throw ConfigError("'" + bounded_text(url) + "': memq takes no address or options (memq://)");
    return u;
  }
  if (u.provider != "udpm")
    throw ConfigError("provider '" + bounded_text(u.provider) + "' in '" + bounded_text(url) +
                      "' is not accepted: pcc-ikd talks udpm:// (or memq:// for tests)");
  const std::string rest = url.substr(sep + 3);
  const std::size_t q = rest.find('?');
  const std::string address = rest.substr(0, q);
  const std::size_t colon = address.rfind(':');
  u.group = address.substr(0, colon);
  in_addr a{};
  if (colon == std::string::npos || inet_pton(AF_INET, u.group.c_str(), &a) != 1 ||
      (ntohl(a.s_addr) >> 28) != 0xE)  // 224.0.0.0/4
    throw ConfigError("'" + bounded_text(url) + "': udpm needs an IPv4 multicast group and a port (udpm://239.255.76.67:7667)");
  const std::string port = address.substr(colon + 1);
  if (port.empty() || port.size() > 5 || !std::all_of(port.begin(), port.end(), ::isdigit) || std::stoi(port) < 1 ||
      std::stoi(port) > 65535)
    throw ConfigError("'" + bounded_text(url) + "': the port must be 1 to 65535");
  u.port = std::stoi(port);
  std::string options = q == std::string::npos ? "" : rest.substr(q + 1);
  while (!options.empty()) {
    const std::size_t amp = options.find('&');
    const std::string kv = options.substr(0, amp);
    options = amp == std::string::npos ? "" : options.substr(amp + 1);
    const std::size_t eq = kv.find('=');
    const std::string key = kv.substr(0, eq), value = eq == std::string::npos ? "" : kv.substr(eq + 1);
    const bool digits = !value.empty() && value.size() <= 9 && std::all_of(value.begin(), value.end(), ::isdigit);
    if (key == "ttl" && digits && std::stoi(value) <= 255) {
      u.ttl = std::stoi(value);
    } else if (key == "recv_buf_size" && digits) {
      // LCM's receive buffer [bytes]
    } else {
      throw ConfigError("'" + bounded_text(url) + "': option '" + bounded_text(kv) +
                        "' is not accepted (ttl=0..255, recv_buf_size=BYTES)");
    }
  }
  return u;
}

std::string resolve_lcm_url(const std::string& configured, const char** source) {
  if (!configured.empty()) return *source = "configured", configured;
  if (const char* env = std::getenv("LCM_DEFAULT_URL"); env && *env) return *source = "LCM_DEFAULT_URL", env;
  return *source = "LCM's default", "udpm://239.255.76.67:7667?ttl=0";  // liblcm 1.5.3's built-in default
}

Config load_config_file(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0)
    throw ConfigError(path + ": cannot open the configuration file: " + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw ConfigError(path + ": is a directory, not a configuration file");
  if (!S_ISREG(st.st_mode) && !S_ISFIFO(st.st_mode))
    throw ConfigError(path + ": is not a regular file (a device?); give a YAML file");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ConfigError(path + ": cannot open the configuration file");
  // Bounded: a configuration is a few kB; a FIFO or a huge file must not exhaust memory.
  std::string text(kMaxConfigBytes + 1, '\0');
  f.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(f.gcount()));
  if (text.size() > kMaxConfigBytes)
    throw ConfigError(path + ": is larger than " + std::to_string(kMaxConfigBytes / 1024) + " KiB; not a configuration file");
  if (text.find('\0') != std::string::npos) throw ConfigError(path + ": holds NUL bytes; not a YAML text file");
  return parse_config(text, path);
}

}  // namespace pcc
