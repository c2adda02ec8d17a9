# Section 6.3.3's left turn of 60 deg at 2.0 m/s on Chapter 4's sticky surface (mu 1.0), the
# surface where the thesis's turn durations are possible (docs/results/chapter5-6.md: at mu 0.2
# no apex-to-apex turn can be shorter than |J_xy| / (mu m g)). It starts from the apex of the
# two-footed 2.0 m/s gait at mu 1.0 (biped_steady_2ms_two_footed_mu1): the seeds of the thesis's
# own formulation hop on one foot there (docs/results/chapter5-6.md). Positive turn_angle =
# right turn (tasks/turn.py).
name: biped_turn_left60_2ms_mu1
thesis: {section: "6.3.3", reference: turn_left_2.0}
task: turn
turn_angle: -60           # deg, + right / - left
robot: biped
target_speed: 2.0          # m/s
N: 100                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 1.0                    # Chapter 4's sticky surface: our reading of Ch. 5-6
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params:
  final_velocity: rotated  # exact join with the rotated gait; "heading" = (6.2) literally
prerequisite:              # the gait whose apex the turn starts from: the two-footed one
  extras: {horizon: 1.0, min_foot_impulse_share: 0.3}
