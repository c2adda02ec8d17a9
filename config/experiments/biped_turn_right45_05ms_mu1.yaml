# Table 6.1's 45 deg right turn at 0.5 m/s on the sticky surface (mu 1.0), our reading of
# Chapters 5-6 (docs/tasks.md), from the apex of the two-footed 0.5 m/s gait at mu 1.0. Positive
# turn_angle = right turn (tasks/turn.py).
name: biped_turn_right45_05ms_mu1
thesis: {section: "6.3.1, Table 6.1", reference: turn_45_0.5}
task: turn
turn_angle: 45           # deg, + right / - left
robot: biped
target_speed: 0.5          # m/s
N: 100                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 1.0                    # Chapter 4's sticky surface: our reading of Ch. 5-6 (docs/tasks.md)
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params:
  final_velocity: rotated  # exact join with the rotated gait; "heading" = (6.2) literally
prerequisite:              # the gait whose apex it starts or ends at: the two-footed one
  extras: {horizon: 1.0, min_foot_impulse_share: 0.3}
