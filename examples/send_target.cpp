// Publish one target pose to pcc-ikd and print its answer: a client to copy.
// Built against the installed package (examples/consumer/CMakeLists.txt):
//   send_target [LCM_URL] [--enable]   (default: LCM's default URL, as pcc-ikd uses)
// --enable: if the daemon says DISABLED (daemon.require_enable), send ENABLE
// first, as the operator would (the .deb's /etc config requires it).
#include <lcm/lcm-cpp.hpp>
#include <pcc/command_t.hpp>
#include <pcc/configuration_t.hpp>
#include <pcc/kinematics.hpp>
#include <pcc/target_pose_t.hpp>

#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  std::string url;
  bool enable = false;
  for (int i = 1; i < argc; ++i) (std::string(argv[i]) == "--enable" ? enable = true : (url = argv[i], false));
  lcm::LCM lcm(url);
  if (!lcm.good()) return std::fprintf(stderr, "send_target: cannot open LCM\n"), 1;
  // A reachable pose: the tip of a bent configuration (theta [rad], phi [rad], L [m]).
  const pcc::Frame tip = pcc::forward_kinematics(std::array<pcc::SegmentParams, 3>{{{0.3, 0.5, 0.12}, {0.4, -1.0, 0.12}, {0.2, 2.0, 0.09}}}).back();
  const Eigen::Quaterniond q_BT(tip.R);
  pcc::target_pose_t target{};
  target.seq = 1;
  for (int i = 0; i < 3; ++i) target.position[i] = tip.p(i);
  target.orientation[0] = q_BT.w(), target.orientation[1] = q_BT.x(), target.orientation[2] = q_BT.y(),
  target.orientation[3] = q_BT.z();

  bool answered = false, disabled = false, enable_sent = false;
  pcc::configuration_t answer;
  std::int64_t pinned = 0;  // the instance_id of the daemon we listen to (LCM has no authentication)
  auto on_answer = [&](const lcm::ReceiveBuffer*, const std::string&, const pcc::configuration_t* m) {
    if (pinned == 0) pinned = m->instance_id;  // the first daemon heard
    if (m->instance_id != pinned) return std::fprintf(stderr, "send_target: ignoring another publisher\n"), void();
    disabled = m->status == pcc::configuration_t::DISABLED;
    // The answer to our target (not an older one), once solved (not SEARCHING) and a slew within
    // daemon.motion's caps has arrived (not MOVING).
    if (m->target_seq == target.seq && m->status != pcc::configuration_t::MOVING &&
        m->status != pcc::configuration_t::SEARCHING)
      answer = *m, answered = true;
  };
  lcm.subscribe<pcc::configuration_t>("PCC_CONFIGURATION", on_answer);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!answered && std::chrono::steady_clock::now() < deadline) {
    target.utime = std::chrono::duration_cast<std::chrono::microseconds>(
                       std::chrono::system_clock::now().time_since_epoch()).count();  // [us since the epoch]
    if (disabled && enable && !enable_sent) {
      pcc::command_t cmd{};
      cmd.utime = target.utime, cmd.seq = 1, cmd.command = pcc::command_t::ENABLE;
      lcm.publish("PCC_COMMAND", &cmd);
      enable_sent = true;
      std::fprintf(stderr, "send_target: the daemon is DISABLED: sent ENABLE\n");
    }
    lcm.publish("PCC_TARGET", &target);
    lcm.handleTimeout(100);
  }
  if (!answered)
    return std::fprintf(stderr, "send_target: no final answer from pcc-ikd within 5 s%s\n",
                        disabled && !enable ? " (it is DISABLED: daemon.require_enable; --enable sends ENABLE)" : ""),
           1;
  std::printf("status %d (0 = OK), position error %.2e m, from pcc-ikd instance %lld\n", answer.status,
              answer.position_error, static_cast<long long>(answer.instance_id));
  for (int i = 0; i < 3; ++i)
    std::printf("segment %d: theta %.6f rad, phi %.6f rad, length %.6f m\n", i + 1, answer.theta[i], answer.phi[i],
                answer.length[i]);
  return answer.status == pcc::configuration_t::OK ? 0 : 1;
}
