# Thesis 6.3.1, Table 6.1: rapid right turn of 45 deg at 4.0 m/s, (6.1)-(6.2): apex of the
# steady-state gait to the same apex with system and path heading turned. Positive turn_angle
# = right turn = psi decreasing (traj_gen/tasks/turn.py). Prerequisite: the 4.0 m/s gait.
name: biped_turn_right45_4ms
thesis: {section: "6.3.1, Table 6.1", reference: turn_45_4.0}
task: turn
turn_angle: 45           # deg, + right / - left
robot: biped
target_speed: 4.0          # m/s
N: 150                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time. At mu 0.2 no 4 m/s turn of 45 deg can last
                           # under T_min = 2 m v sin(22.5 deg) / (mu m g) = 1.56 s (the friction
                           # budget, docs/analysis.md); steps end at 2 T / N. Stage 0 did not
                           # converge at T = 1 or 2 s (bench/findings.md, 2026-12-19); T also
                           # sets the steady-state prerequisite's horizon, so it stays the
                           # thesis's 1 s
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 0.2                    # not stated for Ch. 5-6; 0.2 = Chapter 4's slippery surface
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params:
  final_velocity: rotated  # exact join with the rotated gait; "heading" = (6.2) literally
