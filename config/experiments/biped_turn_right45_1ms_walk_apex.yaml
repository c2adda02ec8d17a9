# A test of why the 0.5 and 1 m/s turns are 2-4x more airborne than the thesis's (issue: "the
# low-speed air time"): the same 45 deg right turn as biped_turn_right45_1ms, from the apex
# of the 1 m/s gait without (5.2) whose optimum walks (biped_steady_1ms_no_swing seed 0;
# Figure 5.4's table) instead of the running gait with (5.2). If the air time follows the
# gait, the turn from the walk is the less airborne one.
name: biped_turn_right45_1ms_walk_apex
thesis: {section: "6.3.1, Table 6.1", reference: turn_45_1.0}
task: turn
turn_angle: 45           # deg, + right / - left
robot: biped
target_speed: 1.0          # m/s
N: 100                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 0.2                    # as biped_turn_right45_1ms
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params:
  final_velocity: rotated  # exact join with the rotated gait; "heading" = (6.2) literally
prerequisite:              # the gait whose apex the turn starts from: without (5.2), whose
  extras: {swing_height: 0.0}  # optimum (seed 0) walks
