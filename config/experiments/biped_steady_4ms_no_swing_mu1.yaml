# Thesis 5.1.1 at 4.0 m/s without the swing-foot constraint (5.2) on Chapter 4's sticky surface
# (mu 1.0), our reading of Chapters 5-6 (docs/tasks.md). tasks/steady_state.py
name: biped_steady_4ms_no_swing_mu1
thesis: {section: "5.1.1 / 5.2.1", reference: steady_4.0}
task: steady-state
robot: biped
target_speed: 4.0          # m/s
N: 150                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 1.0                    # Chapter 4's sticky surface: our reading of Ch. 5-6 (docs/tasks.md)
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params:
  swing_height: 0.0        # m: (5.2) off, Figure 5.4's right column (thesis 5.2.1: walks at 0.5, 1 m/s)
