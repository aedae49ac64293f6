// pcc_ik._core: the nanobind module over the C++ library (the same pcc_solver
// and pcc_config targets as pcc-ik and pcc-ikd). Arrays arrive here already
// checked and C-contiguous float64 (pcc_ik/__init__.py does that, with the
// messages); this layer converts, calls the library and wraps the outputs.
// Batch calls release the GIL and run on threads of the library's own.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <pcc/actuators.hpp>
#include <pcc/batch.hpp>
#include <pcc/config.hpp>
#include <pcc/kinematics.hpp>
#include <pcc/solver.hpp>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using In = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
template <typename T>
using Out = nb::ndarray<nb::numpy, T>;

// A new NumPy array that owns its buffer.
template <typename T>
Out<T> new_array(std::initializer_list<std::size_t> shape, T** data) {
  std::size_t n = 1;
  for (std::size_t s : shape) n *= s;
  T* buf = new T[n > 0 ? n : 1]();
  nb::capsule owner(buf, [](void* p) noexcept { delete[] static_cast<T*>(p); });
  *data = buf;
  return Out<T>(buf, shape, owner);
}

// A configuration loaded from YAML, with its text kept so that it pickles
// (Dask sends it to the workers) by re-parsing: no state but the file.
struct LoadedConfig {
  pcc::Config config;
  std::string yaml_text;
  std::string source;
};

LoadedConfig parse(const std::string& text, const std::string& source) {
  try {
    return LoadedConfig{pcc::parse_config(text, source), text, source};
  } catch (const pcc::ConfigError& e) {
    throw nb::value_error(e.what());
  }
}

LoadedConfig load(const std::string& path) {
  pcc::Config cfg;
  try {
    cfg = pcc::load_config_file(path);  // the C++ tools' checks and messages
  } catch (const pcc::ConfigError& e) {
    throw nb::value_error(e.what());
  }
  std::ifstream f(path, std::ios::binary);
  std::ostringstream text;
  text << f.rdbuf();
  return LoadedConfig{std::move(cfg), text.str(), path};
}

pcc::Configuration configuration_at(const double* q) {
  pcc::Configuration c;
  for (int s = 0; s < pcc::kNumSegments; ++s) c[s] = {q[3 * s], q[3 * s + 1], q[3 * s + 2]};
  return c;
}

Out<double> configuration_array(const pcc::Configuration& c) {
  double* d;
  Out<double> a = new_array<double>({3, 3}, &d);
  for (int s = 0; s < 3; ++s) d[3 * s] = c[s].theta, d[3 * s + 1] = c[s].phi, d[3 * s + 2] = c[s].length;
  return a;
}

Out<double> vec3_array(const pcc::Vec3& v) {
  double* d;
  Out<double> a = new_array<double>({3}, &d);
  for (int i = 0; i < 3; ++i) d[i] = v[i];
  return a;
}

pcc::Frame frame_at(const double* R_rowmajor, const double* p) {
  pcc::Frame f;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) f.R(r, c) = R_rowmajor[3 * r + c];
  f.p = pcc::Vec3(p[0], p[1], p[2]);
  return f;
}

// The CLI's quaternion of a rotation (pcc::canonical_quaternion), as (w, x, y, z).
void quaternion_wxyz(const pcc::Mat3& R, double* q) {
  const Eigen::Quaterniond e = pcc::canonical_quaternion(R);
  q[0] = e.w(), q[1] = e.x(), q[2] = e.y(), q[3] = e.z();
}

nb::object limit_dict(const pcc::LimitRef& l, const pcc::ActuatorModel& actuators) {
  if (l.kind == pcc::LimitRef::Kind::kNone) return nb::none();
  nb::dict d;
  d["limit"] = pcc::to_string(l.kind);
  if (l.kind == pcc::LimitRef::Kind::kActuatorMin || l.kind == pcc::LimitRef::Kind::kActuatorMax)
    d["actuator"] = std::string(actuators.actuators[l.index].name.data());
  else
    d["segment"] = l.index + 1;  // 1-based, as the CLI says it
  return d;
}

// One solve's answer, named as the CLI's answer line names it.
struct SolveAnswer {
  std::string status;
  int status_code = 0;
  Out<double> configuration;
  std::optional<double> cost, position_error, orientation_error;
  int iterations = 0;
  std::int64_t solve_ns = 0;
  nb::dict certificate;
  std::optional<std::string> error;
  nb::object binding, blocking;
};

SolveAnswer wrap(const pcc::SolveResult& r, const pcc::ActuatorModel& actuators) {
  SolveAnswer out;
  out.status = pcc::to_string(r.status);
  out.status_code = static_cast<int>(r.status);
  out.configuration = configuration_array(r.configuration);
  if (r.status == pcc::SolveStatus::kOk) {
    out.cost = r.cost, out.position_error = r.position_error, out.orientation_error = r.orientation_error;
  } else {
    out.error = std::string(r.reason);
  }
  out.iterations = r.iterations;
  out.solve_ns = r.solve_ns;
  const pcc::Certificate& c = r.certificate;
  out.certificate["kkt"] = c.kkt;
  out.certificate["minimal"] = c.minimal;
  out.certificate["stationarity"] = std::isfinite(c.stationarity) ? nb::cast(c.stationarity) : nb::none();
  out.certificate["active_limits"] = c.active_limits;
  out.certificate["global_stage"] = c.global_stage;
  out.certificate["candidates"] = c.candidates;
  out.binding = limit_dict(r.binding, actuators);
  out.blocking = limit_dict(r.blocking, actuators);
  return out;
}

pcc::TargetPose target_of(const double* p, const double* q) {
  pcc::TargetPose t;
  t.p_BT = pcc::Vec3(p[0], p[1], p[2]);
  t.q_BT = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  return t;
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() =
      "The C++ kinematics and solver of pcc-ik (Li, Myszka and Murray, IEEE RA-L 9(3), 2024). Use the pcc_ik "
      "package, which checks arrays and names its errors; this module takes C-contiguous float64 arrays.";

  nb::class_<pcc::SegmentLimits>(m, "SegmentLimits", "Limits of one segment [m, rad] (robot.segments[i]).")
      .def_ro("length_min", &pcc::SegmentLimits::length_min, "[m]")
      .def_ro("length_max", &pcc::SegmentLimits::length_max, "[m]")
      .def_ro("length_nominal", &pcc::SegmentLimits::length_nominal, "[m]")
      .def_ro("theta_max", &pcc::SegmentLimits::theta_max, "[rad]")
      .def("__repr__", [](const pcc::SegmentLimits& s) {
        std::ostringstream o;
        o << "SegmentLimits(length_min=" << s.length_min << ", length_max=" << s.length_max
          << ", length_nominal=" << s.length_nominal << ", theta_max=" << s.theta_max << ")";
        return o.str();
      });

  nb::class_<pcc::RobotModel>(m, "Robot", "The robot section: segment limits (base to tip) and robot.initial.")
      .def_prop_ro("segments", [](const pcc::RobotModel& r) {
        return std::vector<pcc::SegmentLimits>(r.segments.begin(), r.segments.end());
      })
      .def_prop_ro("initial", [](const pcc::RobotModel& r) { return configuration_array(r.initial); },
                   nb::rv_policy::automatic, "robot.initial as a (3, 3) array, one row (theta [rad], phi [rad], length [m]) per segment")
      .def_prop_ro("inextensible", [](const pcc::RobotModel& r) {
        for (const auto& s : r.segments)
          if (s.length_min != s.length_max) return false;
        return true;
      }, "Whether every segment's length is fixed (solve_all applies)");

  nb::class_<pcc::SolverOptions>(m, "SolverOptions", "The solver section.")
      .def_prop_ro("weight_bending", [](const pcc::SolverOptions& o) { return o.weights.bending; }, "[1/rad^2]")
      .def_prop_ro("weight_length", [](const pcc::SolverOptions& o) { return o.weights.length; }, "[-]")
      .def_ro("max_iterations", &pcc::SolverOptions::max_iterations)
      .def_ro("max_total_iterations", &pcc::SolverOptions::max_total_iterations)
      .def_prop_ro("budget_us", [](const pcc::SolverOptions& o) { return double(o.time_budget_ns) * 1e-3; },
                   "solver.budget_us [us]; 0: none")
      .def_ro("family_samples", &pcc::SolverOptions::family_samples)
      .def_prop_ro("posture_weight", [](const pcc::SolverOptions& o) { return o.posture.weight; },
                   "solver.posture.weight [-]; 0: off (pure least change)")
      .def_prop_ro("posture_configuration", [](const pcc::SolverOptions& o) -> std::optional<Out<double>> {
        if (!o.posture.configuration) return std::nullopt;
        return configuration_array(*o.posture.configuration);
      }, nb::rv_policy::automatic, "solver.posture.configuration as a (3, 3) array (theta [rad], phi [rad], length [m]), or None: straight at nominal lengths");

  nb::class_<pcc::ActuatorModel>(m, "Actuators", "The actuators section (count 0 when absent).")
      .def_ro("count", &pcc::ActuatorModel::count)
      .def_prop_ro("names", [](const pcc::ActuatorModel& a) {
        std::vector<std::string> v;
        for (int i = 0; i < a.count; ++i) v.emplace_back(a.actuators[i].name.data());
        return v;
      })
      .def_prop_ro("kinds", [](const pcc::ActuatorModel& a) {
        std::vector<std::string> v;
        for (int i = 0; i < a.count; ++i)
          v.emplace_back(a.actuators[i].kind == pcc::ActuatorKind::kTendon ? "tendon" : "chamber");
        return v;
      })
      .def_prop_ro("displacement_min", [](const pcc::ActuatorModel& a) {
        std::vector<double> v;
        for (int i = 0; i < a.count; ++i) v.push_back(a.actuators[i].displacement_min);
        return v;
      }, "[m] per actuator (-inf: none)")
      .def_prop_ro("displacement_max", [](const pcc::ActuatorModel& a) {
        std::vector<double> v;
        for (int i = 0; i < a.count; ++i) v.push_back(a.actuators[i].displacement_max);
        return v;
      }, "[m] per actuator (inf: none)");

  nb::class_<LoadedConfig>(m, "Config", "A validated pcc-ik configuration (the YAML of pcc-ik and pcc-ikd).")
      .def_prop_ro("robot", [](const LoadedConfig& c) { return c.config.robot; })
      .def_prop_ro("solver", [](const LoadedConfig& c) { return c.config.solver; })
      .def_prop_ro("actuators", [](const LoadedConfig& c) { return c.config.actuators; })
      .def_ro("source", &LoadedConfig::source, "The file it was read from")
      .def_ro("yaml_text", &LoadedConfig::yaml_text, "The YAML it was parsed from")
      .def("__getstate__", [](const LoadedConfig& c) { return std::make_tuple(c.yaml_text, c.source); })
      .def("__setstate__", [](LoadedConfig& c, const std::tuple<std::string, std::string>& s) {
        new (&c) LoadedConfig(parse(std::get<0>(s), std::get<1>(s)));
      })
      .def("__repr__", [](const LoadedConfig& c) { return "pcc_ik.Config('" + c.source + "')"; });

  m.def("load_config", &load, "path"_a,
        "Reads and validates a YAML configuration; ValueError names the key path and the value.");
  m.def("parse_config", &parse, "yaml_text"_a, "source"_a = "<config>",
        "Parses and validates YAML text; ValueError names the key path and the value.");

  m.def("status_name", [](int code) -> std::string {
    if (code < 0 || code > static_cast<int>(pcc::SolveStatus::kInternalError))
      throw nb::value_error(("no solve status has the code " + std::to_string(code)).c_str());
    return pcc::to_string(static_cast<pcc::SolveStatus>(code));
  }, "code"_a, "The CLI's word for a status code of solve_batch (0 is 'ok').");

  nb::class_<SolveAnswer>(m, "SolveResult", "One solve, named as `pcc-ik solve` names its answer.")
      .def_ro("status", &SolveAnswer::status, "'ok', 'out_of_reach', 'no_solution_in_limits', 'invalid', ...")
      .def_ro("status_code", &SolveAnswer::status_code)
      .def_ro("configuration", &SolveAnswer::configuration, nb::rv_policy::automatic,
              "(3, 3): one row (theta [rad], phi [rad], length [m]) per segment; the start when not 'ok'")
      .def_ro("cost", &SolveAnswer::cost, "J against the start; None when not 'ok'")
      .def_ro("position_error", &SolveAnswer::position_error, "[m] by FK; None when not 'ok'")
      .def_ro("orientation_error", &SolveAnswer::orientation_error, "[rad] by FK; None when not 'ok'")
      .def_ro("iterations", &SolveAnswer::iterations)
      .def_ro("solve_ns", &SolveAnswer::solve_ns, "[ns]")
      .def_ro("certificate", &SolveAnswer::certificate, "What the solver verified (kkt, minimal, ...)")
      .def_ro("error", &SolveAnswer::error, "Why, when not 'ok'")
      .def_ro("binding", &SolveAnswer::binding, "The limit the answer sits on, or None")
      .def_ro("blocking", &SolveAnswer::blocking, "The limit that leaves no solution, or None")
      .def("__repr__", [](const SolveAnswer& r) { return "SolveResult(status='" + r.status + "')"; });

  nb::class_<pcc::Solver>(m, "_Solver")
      .def("__init__", [](pcc::Solver* s, const LoadedConfig& c) {
        new (s) pcc::Solver(c.config.robot, c.config.solver, c.config.actuators);
      }, "config"_a)
      .def("_solve", [](const pcc::Solver& s, In p, In q, In prev) {
        const pcc::SolveResult r = s.solve(target_of(p.data(), q.data()), configuration_at(prev.data()));
        return wrap(r, s.actuators());
      })
      .def("_solve_all", [](const pcc::Solver& s, In p, In q, In prev) {
        const pcc::AllSolutions a = s.solve_all(target_of(p.data(), q.data()), configuration_at(prev.data()));
        nb::list sols;
        for (int k = 0; k < a.count; ++k) {
          nb::dict d;
          d["configuration"] = configuration_array(a.configuration[k]);
          d["cost"] = a.cost[k];
          d["within_limits"] = a.within_limits[k];
          sols.append(d);
        }
        nb::dict out;
        out["status"] = pcc::to_string(a.status);
        out["solutions"] = sols;
        out["best"] = a.best >= 0 ? nb::cast(a.best) : nb::none();
        out["error"] = a.status == pcc::SolveStatus::kOk ? nb::none() : nb::cast(std::string(a.reason));
        return out;
      })
      .def("_solve_batch", [](const pcc::Solver& s, In p, In q, In prev, int start, int threads) {
        const std::size_t n = p.shape(0);
        std::uint8_t* st;
        double *cfg, *cost;
        std::int64_t* ns;
        auto a_status = new_array<std::uint8_t>({n}, &st);
        auto a_cfg = new_array<double>({n, 3, 3}, &cfg);
        auto a_cost = new_array<double>({n}, &cost);
        auto a_ns = new_array<std::int64_t>({n}, &ns);
        pcc::BatchInput in;
        in.count = static_cast<int>(n);
        in.position_m = p.data(), in.orientation_wxyz = q.data(), in.previous = prev.data();
        in.start = static_cast<pcc::BatchStart>(start);
        {
          nb::gil_scoped_release release;
          pcc::solve_batch(s, in, pcc::BatchOutput{st, cfg, cost, ns}, threads);
        }
        return nb::make_tuple(a_status, a_cfg, a_cost, a_ns);
      })
      .def("_workspace", [](const pcc::Solver& s, In p, In q, In start, int threads) {
        const std::size_t n = p.shape(0);
        std::int32_t* reached;
        double* least;
        auto a_reached = new_array<std::int32_t>({n}, &reached);
        auto a_least = new_array<double>({n}, &least);
        {
          nb::gil_scoped_release release;  // workspace_map drops the solver's time budget itself
          pcc::workspace_map(s, static_cast<int>(n), p.data(), static_cast<int>(q.shape(0)), q.data(),
                             configuration_at(start.data()), threads, reached, least);
        }
        return nb::make_tuple(a_reached, a_least);
      })
      .def("cost", [](const pcc::Solver& s, In q, In prev) {
        return s.cost(configuration_at(q.data()), configuration_at(prev.data()));
      });

  m.def("_fk", [](In theta, In phi, In length) {
    const std::size_t n = theta.shape(0);
    double *pos, *quat, *rot, *tips;
    auto a_pos = new_array<double>({n, 3}, &pos);
    auto a_quat = new_array<double>({n, 4}, &quat);
    auto a_rot = new_array<double>({n, 3, 3}, &rot);
    auto a_tips = new_array<double>({n, 3, 3}, &tips);
    {
      nb::gil_scoped_release release;
      for (std::size_t i = 0; i < n; ++i) {
        pcc::Configuration q;
        for (int s = 0; s < 3; ++s) q[s] = {theta.data()[3 * i + s], phi.data()[3 * i + s], length.data()[3 * i + s]};
        const auto frames = pcc::forward_kinematics(q);  // Eqs. (6), (8)
        const pcc::Frame& end = frames.back();
        for (int k = 0; k < 3; ++k) pos[3 * i + k] = end.p[k];
        quaternion_wxyz(end.R, quat + 4 * i);
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) rot[9 * i + 3 * r + c] = end.R(r, c);
        for (int s = 0; s < 3; ++s)
          for (int k = 0; k < 3; ++k) tips[9 * i + 3 * s + k] = frames[s + 1].p[k];
      }
    }
    return nb::make_tuple(a_pos, a_quat, a_rot, a_tips);
  });

  m.def("_actuator_forward", [](const LoadedConfig& c, In q) {
    const std::size_t n = q.shape(0), a = static_cast<std::size_t>(c.config.actuators.count);
    double *len, *disp;
    auto a_len = new_array<double>({n, a}, &len);
    auto a_disp = new_array<double>({n, a}, &disp);
    for (std::size_t i = 0; i < n; ++i) {
      pcc::ActuatorValues v;
      pcc::actuator_forward(c.config.actuators, c.config.robot, configuration_at(q.data() + 9 * i), &v);
      for (std::size_t k = 0; k < a; ++k) len[a * i + k] = v.length[k], disp[a * i + k] = v.displacement[k];
    }
    return nb::make_tuple(a_len, a_disp);
  });

  m.def("_actuator_inverse", [](const LoadedConfig& c, In lengths) {
    const std::vector<double> l(lengths.data(), lengths.data() + lengths.shape(0));
    const pcc::ActuatorInverse inv = pcc::actuator_inverse(c.config.actuators, l);
    return nb::make_tuple(std::string(pcc::to_string(inv.status)), configuration_array(inv.configuration),
                          inv.residual_m);
  });

  m.def("_tip_sphere", [](In Ra, In pa, In Rb, In pb) {
    const pcc::TipSphere t = pcc::tip_sphere(frame_at(Ra.data(), pa.data()), frame_at(Rb.data(), pb.data()));
    return nb::make_tuple(std::string(pcc::to_string(t.status)), vec3_array(t.center), t.radius,
                          vec3_array(t.plane_normal));
  });

  m.def("_tip_circle", [](In Ra, In pa, In Rb, In pb) {
    const pcc::TipCircle t = pcc::tip_circle(frame_at(Ra.data(), pa.data()), frame_at(Rb.data(), pb.data()));
    return nb::make_tuple(std::string(pcc::to_string(t.status)), vec3_array(t.center), vec3_array(t.normal),
                          t.radius);
  });

  m.def("_box_grid", [](In lower, In upper, int nx, int ny, int nz) {
    double* p;
    auto a = new_array<double>({std::size_t(nx) * std::size_t(ny) * std::size_t(nz), 3}, &p);
    const int counts[3] = {nx, ny, nz};
    pcc::box_grid(lower.data(), upper.data(), counts, p);
    return a;
  });

  m.def("_random_orientations", [](int count, std::uint64_t seed) {
    double* q;
    auto a = new_array<double>({static_cast<std::size_t>(count), 4}, &q);
    pcc::random_orientations(seed, count, q);
    return a;
  });
}
