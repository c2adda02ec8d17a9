# The 45 deg right turn at 4.0 m/s of Table 6.2 on Chapter 4's sticky surface (mu 1.0), from
# the same 4.0 m/s apex (mu 0.2 gait): at mu 0.2 no such turn fits the preset's horizon
# (biped_turn_right45_4ms). Positive turn_angle = right turn = psi decreasing
# (traj_gen/tasks/turn.py). Prerequisite: the 4.0 m/s gait.
name: biped_turn_right45_4ms_mu1_apex_mu02
thesis: {section: "6.3.1, Table 6.1", reference: turn_45_4.0}
task: turn
turn_angle: 45           # deg, + right / - left
robot: biped
target_speed: 4.0          # m/s
N: 150                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time; at mu 1.0 the friction budget is
                           # T_min = 2 m v sin(22.5 deg) / (mu m g) = 0.31 s
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 1.0                    # Chapter 4's sticky surface (the thesis states no mu for Ch. 5-6;
                           # the other presets take 0.2). docs/results/chapter5-6.md: why
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params:
  final_velocity: rotated  # exact join with the rotated gait; "heading" = (6.2) literally
