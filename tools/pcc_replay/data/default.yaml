# pcc-ik default robot: a three-segment extensible continuum arm (e.g. a
# tendon-driven or pneumatic arm of about 0.33 m). SI units: metres, radians.
robot:
  segments:                 # base to tip
    - {length_min: 0.08, length_max: 0.16, length_nominal: 0.12, theta_max: 3.14159}
    - {length_min: 0.08, length_max: 0.16, length_nominal: 0.12, theta_max: 3.14159}
    - {length_min: 0.06, length_max: 0.12, length_nominal: 0.09, theta_max: 3.14159}
  initial: straight         # or a list of 3 {theta, phi, length}
solver:
  # J = sum_i bending * |b_i - b'_i|^2 + length * ((L_i - L'_i) / length_nominal_i)^2
  weights: {bending: 1.0, length: 1.0}
  # Plus weight * J(q; configuration): a pull toward a preferred pose, so that a
  # periodic target path gives a periodic configuration path instead of pure
  # least change wandering onto the limits (docs/design.md). At 1 kHz the pull
  # settles in about 1 / weight = 50 solves; weight 0 turns it off.
  posture: {weight: 0.02, configuration: straight}   # straight: at nominal lengths
daemon:                     # every key may be omitted (defaults shown)
  rate_hz: 1000
  lcm_url: ""               # "" = LCM's default ($LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
  channels: {target: PCC_TARGET, configuration: PCC_CONFIGURATION, status: PCC_STATUS}
  status_rate_hz: 10
  target_timeout_s: 0.25     # [s] age since arrival, or transit delay beyond the sender's clock offset
  solve_budget_fraction: 0.5 # a solve on the tick may take this fraction of the period
  search_beyond_budget: true # one the budget cuts short goes on off the tick, SEARCHING meanwhile (false: its best answer so far, else BUDGET_EXCEEDED)
  local_only: true           # refuse a udpm group not routed through loopback (LCM has no authentication)
  motion:                    # optional; without it there are no caps (the start-up line says so)
    max_bending_rate: 10.0   # [rad/s] per segment, on the bending vector: 10 mrad a tick at 1 kHz
    max_length_rate: 0.5     # [m/s] per segment
    max_bending_accel: 200.0 # [rad/s^2] per segment: 0 to 10 rad/s in 50 ms (a trapezoid, docs/actuators.md)
    max_length_accel: 10.0   # [m/s^2] per segment
    max_goal_distance: 25.0  # [J] a target farther than this is refused (wrong frame or units), not slewed to
  realtime: {priority: 0, lock_memory: false, cpu: -1}   # 0 / false / -1: not requested
