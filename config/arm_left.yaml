# pcc-ik example: the left arm of a pair on one LCM bus (config/arm_right.yaml
# is the right one). Two pcc-ikd run side by side on the same lcm_url; each
# has its own channels (prefix LEFT_), answers only its own targets, and does
# not take the other for a second instance of itself. The robot is the
# default one (config/default.yaml). SI units: metres, radians.
robot:
  segments:                 # base to tip
    - {length_min: 0.08, length_max: 0.16, length_nominal: 0.12, theta_max: 3.14159}
    - {length_min: 0.08, length_max: 0.16, length_nominal: 0.12, theta_max: 3.14159}
    - {length_min: 0.06, length_max: 0.12, length_nominal: 0.09, theta_max: 3.14159}
  initial: straight
solver:
  weights: {bending: 1.0, length: 1.0}
daemon:
  rate_hz: 1000
  lcm_url: ""               # both arms: the same bus (LCM's default, or $LCM_DEFAULT_URL)
  channels:
    target: LEFT_TARGET
    configuration: LEFT_CONFIGURATION
    status: LEFT_STATUS
    actuators: LEFT_ACTUATORS
    actuator_state: LEFT_ACTUATOR_STATE
    command: LEFT_COMMAND
  status_rate_hz: 10
  motion:
    max_bending_rate: 10.0   # [rad/s]
    max_length_rate: 0.5     # [m/s]
    max_bending_accel: 200.0 # [rad/s^2] per segment: 0 to 10 rad/s in 50 ms (a trapezoid, docs/actuators.md)
    max_length_accel: 10.0   # [m/s^2] per segment
    max_goal_distance: 25.0  # [J]
