# A study robot for bench/study_false_refusals (not a product config): the
# default robot with segments 1 and 2 inextensible at their nominal length, a
# mixed robot with a one-dimensional solution set per target. Its corner
# targets within the limits need up to about 2 000 iterations (ctest
# false_refusals_two_fixed_shipped_cap runs it at the shipped cap).
robot:
  segments:
    - {length_min: 0.12, length_max: 0.12, length_nominal: 0.12, theta_max: 3.14159}
    - {length_min: 0.12, length_max: 0.12, length_nominal: 0.12, theta_max: 3.14159}
    - {length_min: 0.06, length_max: 0.12, length_nominal: 0.09, theta_max: 3.14159}
