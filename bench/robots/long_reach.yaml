# A study robot for bench/study_false_refusals (not a product config): long,
# slender segments that bend less, the middle one inextensible (a mixed robot).
robot:
  segments:
    - {length_min: 0.20, length_max: 0.32, length_nominal: 0.26, theta_max: 2.0}
    - {length_min: 0.25, length_max: 0.25, length_nominal: 0.25, theta_max: 1.6}
    - {length_min: 0.10, length_max: 0.22, length_nominal: 0.16, theta_max: 2.4}
