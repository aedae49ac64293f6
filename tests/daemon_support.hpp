// In-process daemon harness: one LCM instance (memq:// or a private udpm://
// port), the daemon on it, and a recorder of what it publishes. Everything is
// driven from the test thread: publish, pump(), tick().
#pragma once

#include <lcm/lcm-cpp.hpp>

#include <memory>
#include <optional>
#include <vector>

#include "daemon.hpp"
#include "solver_support.hpp"

namespace pcc::test {

// The bundled configuration without its daemon.motion caps (the tick logic
// answers a target on its own tick; the motion tests set the caps they test)
// and with a solve budget of a second, not half a period: the budget is wall
// time, and this VM preempts threads for milliseconds now and then, which
// would make logic tests flaky. The budget tests set their own.
inline Config default_config(const std::string& url) {
  Config c = load_config_file(std::string(PCC_SOURCE_DIR) + "/config/default.yaml");
  c.daemon.lcm_url = url;
  c.daemon.motion = MotionLimits{};
  c.daemon.solve_budget_fraction = c.daemon.rate_hz;  // x period = 1 s
  return c;
}

// Raw subscriptions, decoded here (as the daemon does): a payload that does not
// decode is simply not recorded.
template <typename T>
bool decode_into(const lcm::ReceiveBuffer* rbuf, std::vector<T>* out) {
  T m;
  if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return false;
  out->push_back(m);
  return true;
}

/// A target as the bytes of a pcc.target_pose_t (stamped utime [us] and seq).
inline std::vector<std::uint8_t> encode_target(const TargetPose& t, std::int64_t seq, std::int64_t utime) {
  target_pose_t m;
  m.utime = utime;
  m.seq = seq;
  for (int i = 0; i < 3; ++i) m.position[i] = t.p_BT(i);
  m.orientation[0] = t.q_BT.w();
  m.orientation[1] = t.q_BT.x();
  m.orientation[2] = t.q_BT.y();
  m.orientation[3] = t.q_BT.z();
  std::vector<std::uint8_t> buf(m.getEncodedSize());
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  return buf;
}

struct Recorder {
  std::vector<configuration_t> configs;
  std::vector<status_t> statuses;
  void on_config(const lcm::ReceiveBuffer* rbuf, const std::string&) { decode_into(rbuf, &configs); }
  void on_status(const lcm::ReceiveBuffer* rbuf, const std::string&) { decode_into(rbuf, &statuses); }
};

struct Harness {
  explicit Harness(const std::string& url, Config cfg_in = Config{}, bool use_default = true)
      : cfg(use_default ? default_config(url) : cfg_in), lcm(url) {
    daemon = std::make_unique<Daemon>(cfg, lcm);
    lcm.subscribe(cfg.daemon.channel_configuration, &Recorder::on_config, &rec);
    lcm.subscribe(cfg.daemon.channel_status, &Recorder::on_status, &rec);
  }
  void pump(int wait_ms = 0) {
    while (lcm.handleTimeout(wait_ms) > 0) wait_ms = 0;
  }
  // Stamped now, or with the given utime [us] (any int64, INT64_MIN included).
  void send(const TargetPose& t, std::int64_t seq, std::optional<std::int64_t> utime = std::nullopt) {
    const std::vector<std::uint8_t> buf = encode_target(t, seq, utime ? *utime : wall_utime());
    lcm.publish(cfg.daemon.channel_target, buf.data(), static_cast<unsigned>(buf.size()));
  }
  // One tick now (the deadline is "now": lateness 0).
  const configuration_t& tick(std::int64_t now_ns = 0) {
    daemon->tick(now_ns ? now_ns : monotonic_ns(), 0);
    pump();
    return daemon->last_published();
  }
  Config cfg;
  lcm::LCM lcm;
  std::unique_ptr<Daemon> daemon;
  Recorder rec;
};

inline Configuration configuration_of(const configuration_t& m) {
  Configuration q;
  for (int i = 0; i < 3; ++i) q[i] = SegmentParams{m.theta[i], m.phi[i], m.length[i]};
  return q;
}

}  // namespace pcc::test
