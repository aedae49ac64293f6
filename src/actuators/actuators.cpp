#include <pcc/actuators.hpp>

#include <Eigen/SVD>
#include <cmath>

namespace pcc {

double actuator_length(const Actuator& a, const Configuration& q) noexcept {
  double l = 0.0;
  for (int i = a.first_segment; i <= a.last_segment; ++i) {
    const Vec2 b = to_bending(q[i]).b;
    l += q[i].length - a.radius[i] * (b.x() * std::cos(a.angle[i]) + b.y() * std::sin(a.angle[i]));
  }
  return l;
}

double actuator_straight_length(const Actuator& a, const RobotModel& robot) noexcept {
  double l = 0.0;
  for (int i = a.first_segment; i <= a.last_segment; ++i) l += robot.segments[i].length_nominal;
  return l;
}

void actuator_forward(const ActuatorModel& model, const RobotModel& robot, const Configuration& q,
                      ActuatorValues* out) noexcept {
  out->count = model.count;
  for (int j = 0; j < model.count; ++j) {
    const Actuator& a = model.actuators[j];
    out->length[j] = actuator_length(a, q);
    out->displacement[j] = out->length[j] - actuator_straight_length(a, robot);
  }
}

int first_actuator_beyond_limits(const ActuatorModel& model, const ActuatorValues& v) noexcept {
  for (int j = 0; j < v.count; ++j) {
    const Actuator& a = model.actuators[j];
    if (v.displacement[j] < a.displacement_min - kActuatorLimitSlack_m ||
        v.displacement[j] > a.displacement_max + kActuatorLimitSlack_m)
      return j;
  }
  return -1;
}

Eigen::Matrix<double, 1, 9> actuator_row(const Actuator& a) noexcept {
  Eigen::Matrix<double, 1, 9> row = Eigen::Matrix<double, 1, 9>::Zero();
  for (int i = a.first_segment; i <= a.last_segment; ++i) {
    row(3 * i) = -a.radius[i] * std::cos(a.angle[i]);
    row(3 * i + 1) = -a.radius[i] * std::sin(a.angle[i]);
    row(3 * i + 2) = 1.0;
  }
  return row;
}

const char* to_string(ActuatorInverseStatus s) {
  switch (s) {
    case ActuatorInverseStatus::kOk: return "ok";
    case ActuatorInverseStatus::kTooFew: return "too_few";
    case ActuatorInverseStatus::kDegenerate: return "degenerate";
  }
  return "unknown";
}

ActuatorInverse actuator_inverse(const ActuatorModel& model, const std::vector<double>& lengths_m) {
  ActuatorInverse out;
  if (static_cast<int>(lengths_m.size()) != model.count || model.count < 9) return out;  // kTooFew
  Eigen::MatrixXd A(model.count, 9);
  Eigen::VectorXd l(model.count);
  for (int j = 0; j < model.count; ++j) {
    A.row(j) = actuator_row(model.actuators[j]);
    l(j) = lengths_m[j];
  }
  // Each row is scaled like a length; the columns b (rad, times a radius) and
  // L differ by the radius, so rank is judged on column-normalised A.
  Eigen::VectorXd scale = A.colwise().norm().transpose();
  for (int c = 0; c < 9; ++c)
    if (scale(c) == 0.0) {
      out.status = ActuatorInverseStatus::kDegenerate;  // a segment no actuator crosses
      return out;
    }
  const Eigen::MatrixXd An = A * scale.cwiseInverse().asDiagonal();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(An, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (!(sv(8) > 1e-9 * sv(0))) {
    out.status = ActuatorInverseStatus::kDegenerate;  // collinear angles: a bending direction is not seen
    return out;
  }
  const Eigen::Matrix<double, 9, 1> x = scale.cwiseInverse().asDiagonal() * svd.solve(l);
  for (int i = 0; i < kNumSegments; ++i) {
    BendingCoords c;
    c.b = x.segment<2>(3 * i);
    c.length = x(3 * i + 2);
    out.configuration[i] = from_bending(c);
  }
  out.residual_m = std::sqrt((A * x - l).squaredNorm() / model.count);
  out.status = ActuatorInverseStatus::kOk;
  return out;
}

}  // namespace pcc
