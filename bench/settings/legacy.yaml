# The ladder of config/solver.yaml at cc319b8 (2026-12-12), before the solve-speed work:
# bench/run.py --settings legacy runs the cases with it, beside config/solver.yaml.
ladder:
  eps_start: 1000.0          # first stage (J_initialize)
  factor: 10.0               # eps divided by this per stage
  final_eps: 1.0e-4          # overridden by the request's final_eps
  torque_switch_eps: 1.0     # J_time while eps > this, then J_torque with the time cap
  time_cap_factor: 2.0       # (3.39): sum h <= factor * duration of the previous stage
  tol: 1.0e-6                # Ipopt tol (thesis Chapter 4)
  mu_strategy: adaptive      # monopod N=50 stage 0: 32 iterations vs monotone's 94-347
  max_iter_first: 3000
  max_iter: 1500
  feasibility_tol: 1.0e-6    # stage success rule: max violation at an acceptable/max_iter point
  warm_multipliers:          # pass the previous stage's multipliers (measured, formulation.md)
    initialize: false
    time: true
    torque: true
  warm_extra:                # Ipopt options used with multiplier warm starts
    warm_start_bound_push: 1.0e-6   # 1e-9 made factorizations 3-7x slower: formulation.md
    warm_start_mult_bound_push: 1.0e-6
    mu_init: 1.0e-4
  ipopt_extra: {}
  print_level: 0
  stage_time_limit: null     # s per stage solve (null: only the request's time_limit applies)
  timing_statistics: false   # true: StageStats.linear_algebra_time (Ipopt's timers, a few % cost)
  slow_warm_factor: 10.0     # a warm-multiplier solve whose mean s/iteration is > 10x the previous
  slow_warm_grace: 60.0      # stage's, judged after 60 s, is dropped for the cold retry; null: off
  slow_warm_window: null     # the mean since the start (cc319b8 had no window)
# cc319b8 had no coarse start: the variant turns off the one config/solver.yaml's tasks ask for
# (bench/worker.py reads seeding.coarse from here; no section = off).
seeding:
  coarse: {divisor: 0}
