// Encodes one pcc.target_pose_t, configuration_t, status_t and actuator_command_t with
// seeded random field values into DIR/<type>.bin, and writes the values as
// name=value lines (doubles as IEEE-754 bits in hex) into DIR/<type>.txt, for
// the Java decode check (tests/java/check_types.sh).
//   lcm_encode_samples DIR SEED
#include <pcc/actuator_command_t.hpp>
#include <pcc/actuator_state_t.hpp>
#include <pcc/command_t.hpp>
#include <pcc/configuration_target_t.hpp>
#include <pcc/configuration_t.hpp>
#include <pcc/status_t.hpp>
#include <pcc/target_pose_t.hpp>

#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

namespace {

std::mt19937_64 rng;
std::int64_t any_int() { return static_cast<std::int64_t>(rng()); }
double any_double() { return std::uniform_real_distribution<double>(-1e3, 1e3)(rng); }

struct Lines {
  std::string text;
  template <typename T>
  void put(const std::string& name, T v) {
    if constexpr (std::is_integral_v<T>) {
      text += name + "=" + std::to_string(static_cast<std::int64_t>(v)) + "\n";
      return;
    }
    std::uint64_t bits;
    const double d = static_cast<double>(v);
    std::memcpy(&bits, &d, sizeof bits);
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016" PRIx64, bits);
    text += name + "=" + hex + "\n";
  }
  void put(const std::string& name, const std::string& v) { text += name + "=" + v + "\n"; }
};

template <typename Msg>
void write(const std::string& dir, const char* type, const Msg& msg, const Lines& lines) {
  std::vector<char> buf(msg.getEncodedSize());
  msg.encode(buf.data(), 0, static_cast<int>(buf.size()));
  std::ofstream(dir + "/" + type + ".bin", std::ios::binary).write(buf.data(), static_cast<std::streamsize>(buf.size()));
  std::ofstream(dir + "/" + type + ".txt") << lines.text;
}

#define PUT(field) (lines.put(#field, (m.field = decltype(m.field)(next<decltype(m.field)>()))))

template <typename T>
T next() {
  if constexpr (std::is_floating_point_v<T>) return any_double();
  else return static_cast<T>(any_int());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) return std::fprintf(stderr, "usage: lcm_encode_samples DIR SEED\n"), 2;
  const std::string dir = argv[1];
  rng.seed(std::stoull(argv[2]));
  {
    pcc::target_pose_t m{};
    Lines lines;
    PUT(utime); PUT(seq);
    for (int i = 0; i < 3; ++i) lines.put("position[" + std::to_string(i) + "]", m.position[i] = any_double());
    for (int i = 0; i < 4; ++i) lines.put("orientation[" + std::to_string(i) + "]", m.orientation[i] = any_double());
    write(dir, "target_pose_t", m, lines);
  }
  {
    pcc::configuration_t m{};
    Lines lines;
    PUT(utime); PUT(tick); PUT(target_seq); PUT(target_utime); PUT(target_receive_utime); PUT(solve_start_utime);
    PUT(status);
    for (int i = 0; i < 3; ++i) lines.put("theta[" + std::to_string(i) + "]", m.theta[i] = any_double());
    for (int i = 0; i < 3; ++i) lines.put("phi[" + std::to_string(i) + "]", m.phi[i] = any_double());
    for (int i = 0; i < 3; ++i) lines.put("length[" + std::to_string(i) + "]", m.length[i] = any_double());
    PUT(position_error); PUT(orientation_error); PUT(solve_ns); PUT(instance_id); PUT(certificate);
    for (int i = 0; i < 3; ++i) lines.put("bending_rate_x[" + std::to_string(i) + "]", m.bending_rate_x[i] = any_double());
    for (int i = 0; i < 3; ++i) lines.put("bending_rate_y[" + std::to_string(i) + "]", m.bending_rate_y[i] = any_double());
    for (int i = 0; i < 3; ++i) lines.put("length_rate[" + std::to_string(i) + "]", m.length_rate[i] = any_double());
    write(dir, "configuration_t", m, lines);
  }
  {
    pcc::status_t m{};
    Lines lines;
    PUT(utime); PUT(uptime_us); PUT(ticks); PUT(missed_ticks); PUT(targets_received); PUT(targets_rejected);
    PUT(targets_unreachable); PUT(decode_failures); PUT(rate_hz); PUT(jitter_p50_us); PUT(jitter_p99_us);
    PUT(jitter_max_us); PUT(solve_p50_us); PUT(solve_p99_us); PUT(solve_max_us);
    m.last_error = "seed " + std::string(argv[2]) + ": unreachable";
    lines.put("last_error", m.last_error);
    PUT(instance_id);
    m.instance = "host:" + std::string(argv[2]) + ":1";
    lines.put("instance", m.instance);
    PUT(targets_out_of_order); PUT(solves_over_budget); PUT(foreign_messages); PUT(foreign_instance_id);
    PUT(targets_too_far);
    m.actuator_names = "t1.1,t1.2";
    lines.put("actuator_names", m.actuator_names);
    PUT(mode);
    m.fault = "seed " + std::string(argv[2]) + ": ESTOP received";
    lines.put("fault", m.fault);
    PUT(mode_transitions); PUT(commands_received); PUT(actuator_states_received); PUT(reloads); PUT(reload_failures);
    write(dir, "status_t", m, lines);
  }
  {
    pcc::actuator_command_t m{};
    Lines lines;
    PUT(utime); PUT(tick); PUT(target_seq); PUT(status); PUT(instance_id);
    m.count = 1 + static_cast<int>(rng() % 9);
    lines.put("count", m.count);
    for (int i = 0; i < m.count; ++i) m.length.push_back(any_double()), lines.put("length[" + std::to_string(i) + "]", m.length.back());
    for (int i = 0; i < m.count; ++i)
      m.displacement.push_back(any_double()), lines.put("displacement[" + std::to_string(i) + "]", m.displacement.back());
    for (int i = 0; i < m.count; ++i)
      m.velocity.push_back(any_double()), lines.put("velocity[" + std::to_string(i) + "]", m.velocity.back());
    write(dir, "actuator_command_t", m, lines);
  }
  {
    pcc::actuator_state_t m{};
    Lines lines;
    PUT(utime); PUT(seq);
    m.count = 1 + static_cast<int>(rng() % 24);
    lines.put("count", m.count);
    for (int i = 0; i < m.count; ++i) m.length.push_back(any_double()), lines.put("length[" + std::to_string(i) + "]", m.length.back());
    write(dir, "actuator_state_t", m, lines);
  }
  {
    pcc::command_t m{};
    Lines lines;
    PUT(utime); PUT(seq); PUT(command);
    write(dir, "command_t", m, lines);
  }
  {
    pcc::configuration_target_t m{};
    Lines lines;
    PUT(utime); PUT(seq);
    for (int i = 0; i < 3; ++i) lines.put("theta[" + std::to_string(i) + "]", m.theta[i] = any_double());
    for (int i = 0; i < 3; ++i) lines.put("phi[" + std::to_string(i) + "]", m.phi[i] = any_double());
    for (int i = 0; i < 3; ++i) lines.put("length[" + std::to_string(i) + "]", m.length[i] = any_double());
    write(dir, "configuration_target_t", m, lines);
  }
  return 0;
}
