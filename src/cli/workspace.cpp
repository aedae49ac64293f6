#include "workspace.hpp"

#include <pcc/batch.hpp>
#include <pcc/config.hpp>

#include <nlohmann/json.hpp>
#include <sys/stat.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcc::cli {
namespace {

const char* kWorkspaceUsage =
    "usage: pcc-ik workspace --config FILE --lower X,Y,Z --upper X,Y,Z --counts NX,NY,NZ\n"
    "                        [--orientations K] [--seed S] [--threads T] --output DIR.zarr\n"
    "\n"
    "A workspace map over a box grid of tip positions (m, base frame): for each grid point, how many of\n"
    "K orientations uniform on SO(3) (seeded; the same as pcc_ik.random_orientations(K, S)) the robot\n"
    "reaches exactly within every limit, solved from robot.initial without a time budget, and the least\n"
    "J among them. Written as a Zarr (v3) group: reached (int32), reachable_share, least_cost (NaN where\n"
    "none) of shape (NX, NY, NZ), positions (NX, NY, NZ, 3) and orientations (K, 4); the same numbers as\n"
    "pcc_ik.workspace(config, pcc_ik.box_grid(lower, upper, counts), K, S).\n"
    "\n"
    "  --config FILE        robot, solver and actuators (YAML; required)\n"
    "  --lower, --upper     the box's corners [m]; --counts: grid points per axis (1: the lower value)\n"
    "  --orientations K     orientations per point (default 64)\n"
    "  --seed S             their seed (default 0)\n"
    "  --threads T          solver threads (default 1)\n"
    "  --output DIR.zarr    the store to write; must not exist\n"
    "  -h, --help           this help\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::vector<double> numbers(const std::string& text, const std::string& option) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(x))
      throw UsageError(option + " takes three numbers X,Y,Z, got '" + text + "'");
    v.push_back(x);
  }
  if (v.size() != 3) throw UsageError(option + " takes three numbers X,Y,Z, got '" + text + "'");
  return v;
}

long integer(const std::string& text, const std::string& option, long lo, long hi) {
  std::size_t used = 0;
  long v = 0;
  try {
    v = std::stol(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || v < lo || v > hi)
    throw UsageError(option + " takes an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" +
                     text + "'");
  return v;
}

// A Zarr v3 store, uncompressed (the `bytes` codec alone), one chunk per array.
class ZarrWriter {
 public:
  explicit ZarrWriter(std::string root) : root_(std::move(root)) {}

  void group(const nlohmann::json& attributes) const {
    make_dir(root_);
    write_text(root_ + "/zarr.json",
               nlohmann::json{{"zarr_format", 3}, {"node_type", "group"}, {"attributes", attributes}}.dump(2));
  }

  template <typename T>
  void array(const std::string& name, const std::vector<std::size_t>& shape, const char* data_type,
             const nlohmann::json& fill, const std::vector<T>& values, const std::vector<std::string>& dims) const {
    const std::string dir = root_ + "/" + name;
    make_dir(dir);
    nlohmann::json meta = {
        {"zarr_format", 3},
        {"node_type", "array"},
        {"shape", shape},
        {"data_type", data_type},
        {"chunk_grid", {{"name", "regular"}, {"configuration", {{"chunk_shape", shape}}}}},
        {"chunk_key_encoding", {{"name", "default"}, {"configuration", {{"separator", "/"}}}}},
        {"fill_value", fill},
        {"codecs", nlohmann::json::array({{{"name", "bytes"}, {"configuration", {{"endian", "little"}}}}})},
        {"attributes", nlohmann::json::object()},
        {"dimension_names", dims}};
    write_text(dir + "/zarr.json", meta.dump(2));
    // The one chunk's key: c/0/0/... (one 0 per dimension).
    std::string chunk = dir + "/c";
    make_dir(chunk);
    for (std::size_t d = 0; d + 1 < shape.size(); ++d) make_dir(chunk += "/0");
    write_bytes(chunk + "/0", values.data(), values.size() * sizeof(T));  // x86-64: little-endian in memory
  }

 private:
  static void make_dir(const std::string& path) {
    if (mkdir(path.c_str(), 0755) != 0 && errno != EEXIST)
      throw std::runtime_error("cannot create '" + path + "': " + std::strerror(errno));
  }
  static void write_bytes(const std::string& path, const void* data, std::size_t n) {
    std::ofstream f(path, std::ios::binary);
    f.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
    f.close();
    if (!f) throw std::runtime_error("cannot write '" + path + "'");
  }
  static void write_text(const std::string& path, const std::string& text) {
    write_bytes(path, text.data(), text.size());
  }
  std::string root_;
};

}  // namespace

int run_workspace(const std::vector<std::string>& args) {
  std::string config_path, output;
  std::vector<double> lower, upper;
  long counts[3] = {0, 0, 0}, orientations = 64, threads = 1;
  std::uint64_t seed = 0;
  try {
    bool have_counts = false;
    for (std::size_t i = 1; i < args.size(); ++i) {
      const std::string& a = args[i];
      if (a == "-h" || a == "--help") {
        std::cout << kWorkspaceUsage;
        return 0;
      }
      if (i + 1 >= args.size()) throw UsageError("unknown or incomplete option '" + a + "'");
      const std::string& v = args[++i];
      if (a == "--config") config_path = v;
      else if (a == "--output") output = v;
      else if (a == "--lower") lower = numbers(v, a);
      else if (a == "--upper") upper = numbers(v, a);
      else if (a == "--orientations") orientations = integer(v, a, 1, 1 << 20);
      else if (a == "--threads") threads = integer(v, a, 1, 1024);
      else if (a == "--seed") seed = static_cast<std::uint64_t>(integer(v, a, 0, 1L << 62));
      else if (a == "--counts") {
        const std::vector<double> c = numbers(v, a);
        for (int k = 0; k < 3; ++k) {
          if (c[k] != std::floor(c[k]) || c[k] < 1 || c[k] > 4096)
            throw UsageError("--counts takes three integers in [1, 4096], got '" + v + "'");
          counts[k] = static_cast<long>(c[k]);
        }
        have_counts = true;
      } else {
        throw UsageError("unknown or incomplete option '" + a + "'");
      }
    }
    if (config_path.empty()) throw UsageError("needs --config FILE (see config/default.yaml)");
    if (lower.empty() || upper.empty() || !have_counts) throw UsageError("needs --lower, --upper and --counts");
    if (output.empty()) throw UsageError("needs --output DIR.zarr");
    for (int k = 0; k < 3; ++k)
      if (upper[k] < lower[k]) throw UsageError("--upper must not be below --lower on any axis");
  } catch (const UsageError& e) {
    std::cerr << "pcc-ik workspace: " << e.what() << "\n" << kWorkspaceUsage;
    return 2;
  }
  struct stat st {};
  if (stat(output.c_str(), &st) == 0) {
    std::cerr << "pcc-ik workspace: '" << output << "' exists; remove it or name another store\n";
    return 1;
  }
  pcc::Config config;
  try {
    config = pcc::load_config_file(config_path);
  } catch (const pcc::ConfigError& e) {
    std::cerr << "pcc-ik: " << e.what() << "\n";
    return 1;
  }
  const pcc::Solver solver(config.robot, config.solver, config.actuators);  // workspace_map drops the budget

  const int c3[3] = {int(counts[0]), int(counts[1]), int(counts[2])};
  const std::size_t n = std::size_t(counts[0]) * std::size_t(counts[1]) * std::size_t(counts[2]);
  const std::size_t k = std::size_t(orientations);
  std::vector<double> positions(3 * n), quats(4 * k), least(n), share(n);
  std::vector<std::int32_t> reached(n);
  pcc::box_grid(lower.data(), upper.data(), c3, positions.data());
  pcc::random_orientations(seed, int(k), quats.data());
  const auto t0 = std::chrono::steady_clock::now();
  pcc::workspace_map(solver, int(n), positions.data(), int(k), quats.data(), config.robot.initial, int(threads),
                     reached.data(), least.data());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  long total = 0;
  for (std::size_t i = 0; i < n; ++i) share[i] = double(reached[i]) / double(k), total += reached[i];

  try {
    const ZarrWriter z(output);
    z.group({{"config", config_path},
             {"lower_m", lower},
             {"upper_m", upper},
             {"counts", {counts[0], counts[1], counts[2]}},
             {"orientations", orientations},
             {"seed", seed},
             {"start", "robot.initial"},
             {"units", {{"positions", "m"}, {"least_cost", "J (the solver's cost)"}}}});
    const std::vector<std::size_t> grid = {std::size_t(counts[0]), std::size_t(counts[1]), std::size_t(counts[2])};
    const std::vector<std::string> xyz = {"x", "y", "z"};
    z.array("reached", grid, "int32", 0, reached, xyz);
    z.array("reachable_share", grid, "float64", "NaN", share, xyz);
    z.array("least_cost", grid, "float64", "NaN", least, xyz);
    z.array("positions", {grid[0], grid[1], grid[2], 3}, "float64", "NaN", positions, {"x", "y", "z", "axis"});
    z.array("orientations", {k, 4}, "float64", "NaN", quats, {"orientation", "wxyz"});
  } catch (const std::exception& e) {
    std::cerr << "pcc-ik workspace: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "pcc-ik workspace: " << n << " positions x " << k << " orientations in " << seconds << " s ("
            << threads << " thread(s)); " << total << " of " << n * k << " poses reached; wrote " << output << "\n";
  return 0;
}

}  // namespace pcc::cli
