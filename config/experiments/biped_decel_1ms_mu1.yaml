# Thesis 5.1.2: Deceleration to rest from the apex of the two-footed 1.0 m/s gait, on the sticky
# surface (mu 1.0), our reading of Chapters 5-6 (docs/tasks.md).
name: biped_decel_1ms_mu1
thesis: {section: "5.1.2 / 5.2.2", reference: deceleration}
task: deceleration
robot: biped
target_speed: 1.0          # m/s
N: 100                   # thesis: N = 100 (150 at 4 m/s)
T: 1.0                     # s, expected time
friction: cone             # the thesis's novel cone (Chapter 4)
mu: 1.0                    # Chapter 4's sticky surface: our reading of Ch. 5-6 (docs/tasks.md)
seeds: [0, 1, 2, 3, 4]     # thesis: 5 trajectories per experiment
final_eps: 1.0e-4          # thesis: eps <= 1e-4 for every Chapter 5-6 trajectory
backend: auto
params: {}
prerequisite:              # the gait whose apex it starts or ends at: the two-footed one
  extras: {horizon: 1.0, min_foot_impulse_share: 0.3}
