# A test of why the mu 1.0 right turns overshoot 32-49 deg against the thesis's 16.23-24.65
# (issue: "the 60 deg overshoot"): every steady gait swings its trunk yaw one way, to the right,
# between apexes, and the gait these turns start and end at (biped_steady_2ms_two_footed_mu1
# seed 2, J 5.23) by 42.8 deg. The right turns' overshoot peaks 0.065-0.165 s before their
# end in 14 of 18 seeds, where that gait's swing peaks (0.14 s before its apex). The same 45 deg right turn as
# biped_turn_right45_2ms_mu1, from the apex of that preset's seed 3 (J 7.80, both feet loaded),
# whose swing is 10.7 deg. If the overshoot is the gait's own swing, it is smaller from here.
# apex_from is read relative to the working directory: run it from the repository's root.
name: biped_turn_right45_2ms_mu1_small_yaw_apex
thesis: {section: "6.3.1, Table 6.1", reference: turn_45_2.0}
task: turn
turn_angle: 45           # deg, + right / - left
robot: biped
target_speed: 2.0          # m/s
N: 100                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 1.0                    # as biped_turn_right45_2ms_mu1
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params:
  final_velocity: rotated  # exact join with the rotated gait; "heading" = (6.2) literally
  apex_from: docs/results/chapter5-6_runs/biped_steady_2ms_two_footed_mu1/seed_3.npz
