# Thesis 5.1.2, (5.5): from q_rest at rest at the origin to the apex of the 2.0 m/s gait.
# Prerequisite: the steady-state gait at 2.0 m/s (solved once, or found in a sibling folder).
name: biped_accel_2ms
thesis: {section: "5.1.2 / 5.2.2", reference: acceleration}
task: acceleration
robot: biped
target_speed: 2.0          # m/s
N: 100                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 0.2                    # not stated for Ch. 5-6; 0.2 = Chapter 4's slippery surface
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params: {}
