# A study robot for bench/study_false_refusals (not a product config): short
# segments that curl past a half-turn at the tip, a stiff base segment, and
# every length fixed (an inextensible robot: isolated solutions).
robot:
  segments:
    - {length_min: 0.05, length_max: 0.05, length_nominal: 0.05, theta_max: 1.0}
    - {length_min: 0.04, length_max: 0.04, length_nominal: 0.04, theta_max: 3.0}
    - {length_min: 0.03, length_max: 0.03, length_nominal: 0.03, theta_max: 3.14159}
