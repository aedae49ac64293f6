// FK, one minimal-change solve and one LCM message, against an installed pcc-ik.
// Usage: consumer CONFIG.yaml   (e.g. <prefix>/share/pcc-ik/config/default.yaml)
#include <pcc/config.hpp>
#include <pcc/kinematics.hpp>
#include <pcc/solver.hpp>
#include <pcc/target_pose_t.hpp>

#include <cstdio>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2) return std::fprintf(stderr, "usage: consumer CONFIG.yaml\n"), 2;
  const pcc::Config config = pcc::load_config_file(argv[1]);
  const pcc::Configuration bent{{{0.4, 0.3, 0.12}, {0.7, -1.2, 0.11}, {0.5, 2.0, 0.09}}};  // theta [rad], phi [rad], L [m]
  const pcc::Frame tip = pcc::forward_kinematics(bent).back();                              // R_BT, p_BT
  const pcc::Solver solver(config.robot, config.solver);
  const pcc::SolveResult r = solver.solve({tip.p, Eigen::Quaterniond(tip.R)}, config.robot.initial);
  pcc::target_pose_t msg{};  // what a client publishes on PCC_TARGET
  msg.utime = 1;
  for (int i = 0; i < 3; ++i) msg.position[i] = tip.p(i);
  std::vector<char> buf(msg.getEncodedSize());
  msg.encode(buf.data(), 0, static_cast<int>(buf.size()));
  pcc::target_pose_t back{};
  const bool decoded = back.decode(buf.data(), 0, static_cast<int>(buf.size())) == static_cast<int>(buf.size());
  std::printf("tip %.6f %.6f %.6f m; solve %s, position error %.2e m; target_pose_t %zu bytes, decoded %s\n",
              tip.p.x(), tip.p.y(), tip.p.z(), pcc::to_string(r.status), r.position_error, buf.size(),
              decoded && back.position[2] == msg.position[2] ? "ok" : "FAILED");
  return r.status == pcc::SolveStatus::kOk && r.position_error <= 1e-9 && decoded ? 0 : 1;
}
