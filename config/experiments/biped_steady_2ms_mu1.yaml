# Thesis 5.1.1 at 2 m/s on Chapter 4's sticky surface (mu 1.0), the surface where Table 6.1's
# durations are possible (docs/results/chapter5-6.md). (5.1)-(5.4), (5.2). tasks/steady_state.py
name: biped_steady_2ms_mu1
thesis: {section: "5.1.1 / 5.2.1", reference: steady_2.0}
task: steady-state
robot: biped
target_speed: 2.0          # m/s
N: 100                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 1.0                    # Chapter 4's sticky surface: our reading of Ch. 5-6 (docs/tasks.md)
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params:
  swing_height: 0.05       # m, (5.2); 0 = off (the walking gaits of Figure 5.4, right)
