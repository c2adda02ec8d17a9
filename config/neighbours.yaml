# Neighbour starts (planning/neighbours.py, docs/neighbours.md): a request with no identical
# solution in the library starts from the nearest solved problem of the same robot, task and
# friction model, and enters the ladder late, instead of climbing it from random seeds.
#
# Distance: d = sqrt(sum over the parameters of (difference / scale)^2). A parameter with no
# scale here must be equal (text and yes/no parameters always), else the solution is no
# neighbour. A neighbour with d <= max_distance is started from directly; one with
# d <= reach is approached in steps of at most max_distance, each step solved and recorded
# in the library (so the library grows along the path).
max_distance: 1.0
reach: 4.0
scales:
  mu: 1.0                 # the friction coefficient: 0.2 <-> 1.0 (0.8) is started from
                          # directly. Through a step at 0.6 (the scale 0.5 before) the
                          # plan took 1.5-4.5x as long in 8 of 8, and its J was lower in
                          # only 3 (2026-12-24, biped 2 m/s N = 100 and monopod hop N = 50,
                          # two neighbours each way; bench/findings.md "mu steps")
  nodes: 50               # N: a neighbour of another N is interpolated in time
  final_eps: 0.0          # 0: must be equal
  speed: 0.5              # m/s (steady state, acceleration, deceleration, turn, hop)
  turn_deg: 15.0          # deg
  heading_deg: 15.0       # deg (the monopod hop's direction)
  horizon: 0.25           # s
  swing_height: 0.05      # m
  distance: 0.25          # m (the monopod hop)
  flight_time: 0.05       # s
# A request between two solutions starts from both, side by side (one solver process each):
# the nearest, and the nearest on the request's other side within this distance (0: the
# nearest only).
other_side: 2.0
# Of the two starts, the answer kept: "first", the first that verifies (the other is ended
# then), or "lowest", the lower J once both have answered. Chosen from the leave-one-out over
# Table 6.1 and the steady states between the presets (2026-12-24, biped 2 m/s, N = 100,
# docs/benchmarks.md "Two starts side by side"): "first" median 44 s per turn (27-164 s),
# J within 5 % of the random-seed optimum or lower in 6 of 8; "lowest" median 75 s (38-301
# s), the same 6 of 8, and the 1.5 m/s gait waited 743 s for its second start.
keep: first
# Where the robot is its own mirror image and the task has a mirrored parameter (a turn's
# angle, the hop's heading), each solution is also a neighbour as its mirror image (a right
# turn's mirror is a left turn), at its distance plus this (0: no mirrored neighbours). The
# mirror satisfies the dynamics, contact and friction but starts and ends at the mirror of
# the apex (docs/neighbours.md, "Mirror images"). Table 6.1 at N = 100 from the mirror of
# the opposite turn (2026-12-25): J above the start from a same-side neighbour 1.0 away in
# all 6 turns that have one (1.20-2.61x the random-seed optimum, one infeasible); the 90 deg
# turns, whose same-side neighbour is 2.0 away, right 90 answered (197 s, J 1.27x; none
# before), left 90 61 s, J 1.27x (164 s, 1.57x). Monopod hop N = 50 along -45 deg from the
# +45 deg one's mirrored solver point, 2 seeds x 2 mu: 1.3-19.8 s, J 0.84-1.00x (out of
# reach before). bench/findings.md "2026-12-25: mirrored neighbours"
mirror: 1.5
# How the ladder is entered from the neighbour: the schedule's J_torque stages from
# enter_eps down to the request's final eps, the first with config/solver.yaml's
# stage_options.neighbour. Chosen from the measurements in docs/benchmarks.md.
enter_eps: 1.0e-4
# A neighbour that was recorded with its solver point (the planner keeps one beside each
# solution it records) of the request's layout (same robot, task, friction model and N) is
# written from that point, every variable as it was; else from its samples. Its multipliers
# go with it only when this says so: they made each iteration dearer and won J in 3 of 6
# cases (2026-12-24, one probe each: biped 45 -> 52.5 deg turn N = 100, 213 -> 296
# iterations, 35 -> 62 s, J 82.78 -> 77.94; monopod hop N = 50 seeds 0/1, mu 1.0 -> 0.2 and
# 0.2 -> 1.0: 19-47 s -> 27-94 s, J the same 1.0 -> 0.2, 1.26 -> 0.65 and 1.24 -> 0.69
# 0.2 -> 1.0). docs/benchmarks.md "Neighbour starts".
multipliers: false
