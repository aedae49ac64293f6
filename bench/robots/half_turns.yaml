# A study robot for bench/study_false_refusals (not a product config): three
# inextensible 0.1 m segments that each bend up to a half-turn (theta_max
# 3.14159 rad). Two of them at or near theta_max in nearly one plane close a
# loop (tip 1 near the tip): in-limit roots that the seeds of the
# inextensible enumeration rarely come near (docs/benchmarks.md, tenth
# session).
robot:
  segments:
    - {length_min: 0.1, length_max: 0.1, length_nominal: 0.1, theta_max: 3.14159}
    - {length_min: 0.1, length_max: 0.1, length_nominal: 0.1, theta_max: 3.14159}
    - {length_min: 0.1, length_max: 0.1, length_nominal: 0.1, theta_max: 3.14159}
