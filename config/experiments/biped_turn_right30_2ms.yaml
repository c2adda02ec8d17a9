# Thesis 6.3.2, Table 6.2: rapid right turn of 30 deg at 2.0 m/s, (6.1)-(6.2): apex of the
# steady-state gait to the same apex with system and path heading turned. Positive turn_angle
# = right turn = psi decreasing (traj_gen/tasks/turn.py). Prerequisite: the 2.0 m/s gait.
name: biped_turn_right30_2ms
thesis: {section: "6.3.2, Table 6.2", reference: turn_30_2.0}
task: turn
turn_angle: 30           # deg, + right / - left
robot: biped
target_speed: 2.0          # m/s
N: 100                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 0.2                    # not stated for Ch. 5-6; 0.2 = Chapter 4's slippery surface
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params:
  final_velocity: rotated  # exact join with the rotated gait; "heading" = (6.2) literally
