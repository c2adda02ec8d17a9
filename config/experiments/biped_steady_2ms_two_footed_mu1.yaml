# Thesis 5.1.1 at 2 m/s as biped_steady_2ms, plus our minimum load per foot (not in the thesis):
# each foot carries at least 30 % of m g T inside its Figure 5.2 window. The thesis's conditions
# also admit a hop on one foot, and that is what its optimum is here
# (docs/results/chapter5-6.md); this preset is the two-footed run beside it.
name: biped_steady_2ms_two_footed_mu1
thesis: {section: "5.1.1 / 5.2.1", reference: steady_2.0}
task: steady-state
robot: biped
target_speed: 2.0          # m/s
N: 100                     # thesis: N = 100
T: 1.0                     # s, expected time
friction: cone
mu: 1.0                    # Chapter 4's sticky surface
seeds: [0, 1, 2, 3, 4]
final_eps: 1.0e-4
backend: auto
params:
  swing_height: 0.05       # m, (5.2)
  min_foot_impulse_share: 0.3   # of m g T per foot and window (optimize/impulse.py)
