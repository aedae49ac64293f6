#include <pcc/config.hpp>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <vector>
#include <fstream>
#include <sstream>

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
    std::vector<std::string> seen;
    for (const auto& kv : n) {
      const std::string key = kv.first.as<std::string>();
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

  int integer(const YAML::Node& n, const std::string& path) const {
    if (!n.IsScalar()) fail(n, path, "must be an integer");
    try {
      return n.as<int>();
    } catch (const YAML::Exception&) {
      fail(n, path, "must be an integer, got '" + n.Scalar() + "'");
    }
  }

  static std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }
  static std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

 private:
  std::string source_;
};

std::string num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

SegmentLimits parse_limits(const Reader& rd, const YAML::Node& n, const std::string& path) {
  rd.expect_map(n, path);
  rd.only_keys(n, path, {"length_min", "length_max", "length_nominal", "theta_max"});
  SegmentLimits l;
  l.length_min = rd.number(rd.require(n, path, "length_min"), path + ".length_min");
  l.length_max = rd.number(rd.require(n, path, "length_max"), path + ".length_max");
  l.length_nominal = rd.number(rd.require(n, path, "length_nominal"), path + ".length_nominal");
  l.theta_max = rd.number(rd.require(n, path, "theta_max"), path + ".theta_max");
  if (!(l.length_min > 0.0)) rd.fail(n["length_min"], path + ".length_min", "= " + num(l.length_min) + " m must be > 0");
  if (l.length_min > l.length_max)
    rd.fail(n["length_max"], path + ".length_max",
            "= " + num(l.length_max) + " m is less than length_min = " + num(l.length_min) + " m");
  if (!(l.length_nominal >= l.length_min && l.length_nominal <= l.length_max))
    rd.fail(n["length_nominal"], path + ".length_nominal",
            "= " + num(l.length_nominal) + " m is outside [length_min, length_max] = [" + num(l.length_min) + ", " +
                num(l.length_max) + "] m");
  if (!(l.theta_max > 0.0 && l.theta_max < 2.0 * M_PI))
    rd.fail(n["theta_max"], path + ".theta_max", "= " + num(l.theta_max) + " rad is outside (0, 2 pi)");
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

}  // namespace

Config parse_config(const std::string& text, const std::string& source) {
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
  rd.only_keys(root, "", {"robot", "solver", "daemon"});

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
      if (init.Scalar() != "straight")
        rd.fail(init, "robot.initial", "must be 'straight' or a list of 3 {theta, phi, length}, got '" + init.Scalar() + "'");
    } else if (init.IsSequence() && init.size() == kNumSegments) {
      for (std::size_t i = 0; i < kNumSegments; ++i)
        cfg.robot.initial[i] = parse_segment(rd, init[i], Reader::index("robot.initial", i), cfg.robot.segments[i]);
    } else {
      rd.fail(init, "robot.initial", "must be 'straight' or a list of 3 {theta, phi, length}");
    }
  }

  const YAML::Node solver = root["solver"];
  if (solver.IsDefined() && !solver.IsNull()) {
    rd.expect_map(solver, "solver");
    rd.only_keys(solver, "solver", {"weights", "max_iterations"});
    const YAML::Node w = solver["weights"];
    if (w.IsDefined() && !w.IsNull()) {
      rd.expect_map(w, "solver.weights");
      rd.only_keys(w, "solver.weights", {"bending", "length"});
      if (w["bending"].IsDefined()) cfg.solver.weights.bending = rd.number(w["bending"], "solver.weights.bending");
      if (w["length"].IsDefined()) cfg.solver.weights.length = rd.number(w["length"], "solver.weights.length");
      if (!(cfg.solver.weights.bending > 0.0))
        rd.fail(w["bending"], "solver.weights.bending", "= " + num(cfg.solver.weights.bending) + " must be > 0");
      if (!(cfg.solver.weights.length > 0.0))
        rd.fail(w["length"], "solver.weights.length", "= " + num(cfg.solver.weights.length) + " must be > 0");
    }
    const YAML::Node it = solver["max_iterations"];
    if (it.IsDefined() && !it.IsNull()) {
      cfg.solver.max_iterations = rd.integer(it, "solver.max_iterations");
      if (cfg.solver.max_iterations < 1 || cfg.solver.max_iterations > 1000)
        rd.fail(it, "solver.max_iterations", "= " + std::to_string(cfg.solver.max_iterations) + " is outside [1, 1000]");
    }
  }
  const YAML::Node daemon = root["daemon"];
  if (daemon.IsDefined() && !daemon.IsNull()) {
    rd.expect_map(daemon, "daemon");
    rd.only_keys(daemon, "daemon",
                 {"rate_hz", "lcm_url", "channels", "status_rate_hz", "target_timeout_s", "realtime"});
    DaemonConfig& d = cfg.daemon;
    auto text = [&](const YAML::Node& n, const std::string& path) {
      if (!n.IsScalar()) rd.fail(n, path, "must be a string");
      return n.Scalar();
    };
    if (daemon["rate_hz"].IsDefined()) d.rate_hz = rd.number(daemon["rate_hz"], "daemon.rate_hz");
    if (daemon["lcm_url"].IsDefined() && !daemon["lcm_url"].IsNull()) d.lcm_url = text(daemon["lcm_url"], "daemon.lcm_url");
    if (daemon["status_rate_hz"].IsDefined())
      d.status_rate_hz = rd.number(daemon["status_rate_hz"], "daemon.status_rate_hz");
    if (daemon["target_timeout_s"].IsDefined())
      d.target_timeout_s = rd.number(daemon["target_timeout_s"], "daemon.target_timeout_s");
    const YAML::Node ch = daemon["channels"];
    if (ch.IsDefined() && !ch.IsNull()) {
      rd.expect_map(ch, "daemon.channels");
      rd.only_keys(ch, "daemon.channels", {"target", "configuration", "status"});
      if (ch["target"].IsDefined()) d.channel_target = text(ch["target"], "daemon.channels.target");
      if (ch["configuration"].IsDefined())
        d.channel_configuration = text(ch["configuration"], "daemon.channels.configuration");
      if (ch["status"].IsDefined()) d.channel_status = text(ch["status"], "daemon.channels.status");
    }
    const YAML::Node rt = daemon["realtime"];
    if (rt.IsDefined() && !rt.IsNull()) {
      rd.expect_map(rt, "daemon.realtime");
      rd.only_keys(rt, "daemon.realtime", {"priority", "lock_memory", "cpu"});
      if (rt["priority"].IsDefined()) d.realtime_priority = rd.integer(rt["priority"], "daemon.realtime.priority");
      if (rt["cpu"].IsDefined()) d.realtime_cpu = rd.integer(rt["cpu"], "daemon.realtime.cpu");
      if (rt["lock_memory"].IsDefined()) {
        try {
          d.realtime_lock_memory = rt["lock_memory"].as<bool>();
        } catch (const YAML::Exception&) {
          rd.fail(rt["lock_memory"], "daemon.realtime.lock_memory", "must be true or false");
        }
      }
    }
    try {
      validate_daemon_config(d);
    } catch (const ConfigError& e) {
      throw ConfigError(source + ": " + e.what());
    }
  }
  return cfg;
}

void validate_daemon_config(const DaemonConfig& d) {
  auto bad = [](const std::string& what) { throw ConfigError(what); };
  if (!(d.rate_hz > 0.0 && d.rate_hz <= 20000.0)) bad("'daemon.rate_hz' = " + num(d.rate_hz) + " Hz is outside (0, 20000]");
  if (!(d.status_rate_hz > 0.0 && d.status_rate_hz <= d.rate_hz))
    bad("'daemon.status_rate_hz' = " + num(d.status_rate_hz) + " Hz is outside (0, rate_hz = " + num(d.rate_hz) + "]");
  if (!(d.target_timeout_s > 0.0 && d.target_timeout_s <= 3600.0))
    bad("'daemon.target_timeout_s' = " + num(d.target_timeout_s) + " s is outside (0, 3600]");
  if (d.realtime_priority < 0 || d.realtime_priority > 99)
    bad("'daemon.realtime.priority' = " + std::to_string(d.realtime_priority) + " is outside [0, 99] (0 = not requested)");
  if (d.realtime_cpu < -1) bad("'daemon.realtime.cpu' = " + std::to_string(d.realtime_cpu) + " must be -1 or a CPU index");
  for (const std::string* c : {&d.channel_target, &d.channel_configuration, &d.channel_status})
    if (c->empty() || c->size() > 63) bad("'daemon.channels' names must be 1 to 63 characters");
  if (d.channel_target == d.channel_configuration || d.channel_target == d.channel_status ||
      d.channel_configuration == d.channel_status)
    bad("'daemon.channels' must be three different channels");
}

Config load_config_file(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw ConfigError(path + ": cannot open the configuration file");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_config(ss.str(), path);
}

}  // namespace pcc
