# Ladder and solver defaults for traj_gen.optimize (read by planning/planner.py).
# Units: eps in the thesis's units (N*m contact, N*m/s friction, N flight bound); times in s.
ladder:
  eps_start: 1000.0          # first stage (J_initialize)
  factor: 10.0               # eps divided by this per stage
  final_eps: 1.0e-4          # overridden by the request's final_eps
  torque_switch_eps: 1.0     # J_time while eps > this, then J_torque with the time cap
  time_cap_factor: 2.0       # (3.39): sum h <= factor * duration of the previous stage
  time_cap_from: previous    # T_max: the previous stage's duration (3.39 literally) or
                             # time_stage, the last J_time stage's, held (docs/formulation.md)
  tol: 1.0e-6                # Ipopt tol (thesis Chapter 4); intermediate stages: stage_options
  mu_strategy: adaptive      # monopod N=50 stage 0: 32/32 iterations (seeds 0/1) vs monotone's
                             # 94/347; biped N=30: 128 vs 234. It degenerates on the biped at
                             # N=100 (741 vs 510): fallback_options, slow_start_factor below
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
  ipopt_extra:
    mumps_pivtolmax: 1.0e-6  # = mumps_pivtol: Ipopt may not raise MUMPS's pivot tolerance
                             # (to sqrt, up to 0.1, for the rest of the solve: every
                             # factorization dearer, 18 s per iteration once). Monopod N=50,
                             # 4 cases x 2 seeds, and the biped N=100: bench/findings.md,
                             # 2026-12-18 (the pivot tolerance capped); docs/formulation.md
  print_level: 0
  stage_time_limit: null     # s per stage solve (null: only the request's time_limit applies)
  timing_statistics: false   # true: StageStats.linear_algebra_time (Ipopt's timers, a few % cost)
  # Paces and graces below are the solving thread's CPU seconds (not wall: the path would
  # depend on the machine's load; optimize/ladder.py, bench/findings.md 2026-12-20).
  slow_warm_factor: 4.0      # a warm-multiplier solve whose pace is > 4x the median s/iteration
  slow_warm_grace: 40.0      # of the plan's earlier stages, judged after 40 s, is dropped for the
  slow_warm_window: 10       # cold retry; its pace: the median of its last 10 iterations (null:
                             # its mean since the start); factor null: off. 4, not 10: biped 45 deg
                             # turn N=100, seeds 0/1: 1961 -> 1204 s and 1150 -> 766 s (same
                             # optima; findings 2026-12-18). The window: the same turns 1204 ->
                             # 977 s and 766 -> 601 s (same optima), monopod pyramid mu 1.0
                             # seed 2 109 -> 57 s; 40 s, not 20: at 20 the steady state's seed
                             # 1 lost its optimum (J 10.13 -> 14.39), at 40 it kept it (428 ->
                             # 370 s). Monopod N=50 4 cases x 2 seeds and the steady state's
                             # seed 0: no trip, unchanged. bench/findings.md, 2026-12-18
  stage_options:             # raw Ipopt options per kind of stage (docs/formulation.md)
    time:                    # tol: an intermediate stage only hands the next one its start:
      tol: 1.0e-4            # monopod N=50, seeds 0/1: 833 -> 497 and 974 -> 556 iterations
      mu_strategy: monotone  # the warm J_time stages. Biped N=100, stage 2 of the 2 m/s gait
                             # from one start, seeds 0/1, 300 s cap: adaptive ran out (98-100 %
                             # degenerate), mu_max 1 or 1e-2 too; monotone solved in 240/368
                             # iterations (59/270 s). Monopod N=50, 4 cases x 2 seeds: ladder
                             # median 37.1 -> 35.5 s, sum -13 %, worst 113 -> 64 s (pyramid
                             # mu 0.2 slower on both seeds). bench/findings.md, 2026-12-17
    torque: {tol: 1.0e-4}    # same rule as time: monopod N=50, same optima
    final: {tol: 1.0e-6}     # the last stage is solved to the thesis's tol
    neighbour:               # the first stage from a solved neighbour (config/neighbours.yaml):
      mu_init: 1.0e-4        # its point is a solution of a nearby problem at the same eps, so
      bound_push: 1.0e-6     # start the barrier low and leave the point where it is. Monopod
      bound_frac: 1.0e-6     # N = 20, mu 0.2 -> 0.3 / 1.0: 72 / 424 iterations against 78 /
      warm_start_init_point: "yes"  # max_iter (1500) cold; biped 45 -> 52.5 deg turn,
      warm_start_bound_push: 1.0e-6  # N = 100: 345 iterations, J 82.84. 2026-12-24,
      warm_start_slack_bound_push: 1.0e-6  # docs/benchmarks.md "Neighbour starts"
      mu_max: 1.0e-2         # the adaptive barrier may not climb back above 1e-2 (it reached
                             # 28 from a mu 1.0 hop at mu 0.2). Monopod N=50, 8 cases of
                             # 2 seeds: 2557 -> 2139 iterations, median 299 -> 239, J equal in
                             # 6, +7.7 % and +0.6 % in 2; biped steady 1.5 / 3 m/s N=100: 197
                             # -> 127 and 149 -> 143, J -0.4 % and equal. Adaptive only: the
                             # turn's neighbour stage is made adaptive (tasks.turn). Findings,
                             # 2026-12-24
  fallback_options:          # the retry of a failed first solve (cold, same start)
    initialize: {mu_strategy: monotone}  # biped N=100 stage 0, seed 0: 510 iterations, where
                             # adaptive drove mu to 1e5 and took 741 iterations of 1.3-1.8 s
  rescue_options:            # a third solve (cold, same start) when the retry failed or crawled;
    torque: {mu_strategy: monotone}  # the retry is then pace-guarded like a warm solve. Turn
                             # 45 deg, gait seed 1, stage 4 from one start (240 s caps, other
                             # jobs running): the cold adaptive retry crawled (98 it, 2.5 s/it,
                             # lg(mu) 4.6), cold monotone solved (283 it, 126 s); with the pivot
                             # tolerance at 1e-10 as well it ran out (983 it, steps 7e-4). The
                             # 90 deg turn's stage 6 retry ended max_iter (2026-12-18, the
                             # pooled reference). bench/findings.md, 2026-12-18 (the rescue)
  slow_start_factor: 3.0     # stage 0 is stopped for that retry when its mean s/iteration after
  slow_start_grace: 30.0     # its first 10 exceeds 3x theirs (judged after 30 s); null: off
  trace_iterations: true     # StageStats.profile: where the iterations went (no measurable cost)
# Per robot and per task, merged over the ladder (robots.<robot>.ladder, then
# tasks.<task>.ladder): a setting measured to help one and hurt another lives here.
tasks:
  steady-state:
    seeding:                 # stages 0-2 on N/4 nodes, then feasibility at eps 10 and the
      coarse: {divisor: 4, until_eps: 10.0, fine_ladder: continue}  # torque stages on N.
                             # Biped 2 m/s N=100 (with the pivtol cap), seeds 0/1: 261/457 s,
                             # verified, J 10.2/10.1; before: 1201 s (J 16.8) and a failure.
                             # bench/findings.md, 2026-12-18 (a coarse start)
  monopod-hop:
    seeding:                 # same; N=50, 4 cases x 2 seeds: median 44.0 -> 36.2 s, sum -24 %,
      coarse: {divisor: 4, until_eps: 10.0, fine_ladder: continue}  # 16/16 verified
  acceleration:
    seeding:                 # from rest into the apex's gait (optimize/seeding.py, ramp "in")
      strategy: gait         # with L-BFGS, as the turn: N=100 stage 0, seed 0: 35 iterations
      ladder:                # (6 s) against the line's 716 (299 s; grid run of 2026-12-18)
        stage_options:
          initialize: {hessian_approximation: limited-memory}
    ladder:
      stage_options:         # warm monotone torque stages, as the turn: seed 0 from the ramp
        torque:              # solved in 619 s (1499 it, verified); with the adaptive update its
          mu_strategy: monotone  # stage 7 crawled and failed at max_iter (1772 s), as the line
                             # seed's stage 6 had (1446 s). bench/findings.md, 2026-12-19
  turn:
    seeding:
      strategy: gait         # the apex's own gait, repeated and turned (optimize/seeding.py).
                             # Biped 45 deg N=100, stage 0, seeds 0/1: 63/111 iterations (13/21
                             # s) against the random line's 847/1042 (195/256 s); the whole
                             # ladder of seed 0: J 79.5 against 125.6. Findings, 2026-12-18
      ladder:                # with the gait seed only (not on its fallback to the line):
        stage_options:       # L-BFGS, one factorization per iteration, no inertia correction.
          initialize: {hessian_approximation: limited-memory}  # N=100 stage 0, gait seeds
                             # 0/1: 63/111 iterations against the exact Hessian's 396/378. From
                             # the line, N=24, seed 0 stuck in stage 3. Findings, 2026-12-18
    ladder:
      stage_options:         # the turn's stage 0 degenerates under adaptive: biped N=24 from
        initialize:          # the apex, seed 0: 534 iterations in 240 s vs monotone's 596 in
          mu_strategy: monotone  # 104 s; seed 1: > 180 s vs 340 in 57 s (findings 2026-12-16)
        torque:              # warm monotone (mu from warm_extra's 1e-4): 45 deg N=100, seeds
          mu_strategy: monotone  # 0/1: 572 -> 456 s (1510 -> 1343 it, J 79.5 -> 78.2) and
                             # 750 -> 510 s (2032 -> 1451 it, J 246.7 -> 86.0). Not global: on
                             # the monopod N=50, 4 cases x 2 seeds, median 42.8 -> 66.8 s,
                             # iterations +22 %. bench/findings.md, 2026-12-19
        neighbour:           # but the stage from a solved neighbour adaptive (under the
          mu_strategy: adaptive  # neighbour cap mu_max 1e-2). Leave-one-out turns N=100, 5
                             # cases: wall 724 -> 496 s (median 105 -> 82 s), final-solve
                             # iterations lower in 3 (left 90 444 -> 169), higher in 2; J lower
                             # in 2 (-26 %, -6 %), within 0.4 % in 3. Findings, 2026-12-24
      fallback_options:      # The steady state (146/49 vs 436/203 iterations) and deceleration
        initialize: {mu_strategy: adaptive, hessian_approximation: exact}  # (200 vs 390) keep
                             # adaptive; acceleration is even (408 vs 432). bench/findings.md,
                             # 2026-12-16 (stage 0's mu strategy per task). N = 100: adaptive
                             # wasted 186/258 s before its monotone retry solved (767/1482 it)
seeding:
  strategy: consistent       # uniform (thesis literal) | consistent (straight line) | gait (the
                             # apex's gait; the turn, above): docs/formulation.md, "Seeding"
  rate_range: 1.0            # |dq| range of the uniform strategy (SI per s)
  coarse: {divisor: 0}       # the coarse start (optimize/coarse_start.py): off unless a task
                             # below measured it to pay
verify:                      # tolerances of optimize/verify.py
  dynamics: 1.0e-4           # BW (BW*m for rotational rows)
  momentum: 0.1              # BW*hM per node: the limit of the reported momentum balance (a
                             # measure of the mesh, not a check: N = 8-24 has 1-4). Full-size
                             # runs <= 0.05; biped right 90 seed 2 0.78 (4 % of its impulse
                             # from the quadrature), left 30 seed 2 0.27 (optimize/verify.py)
  collocation: 1.0e-5
  compl_rtol: 1.0e-3
  compl_atol: 1.0e-5           # N*m: a 1e-8 m gap error times 10 BW
  cone: 1.0e-5
  direction: 1.0e-4
  foot_height: 1.0e-6
  motor: 1.0e-6
  bounds: 1.0e-6
processes:                   # how a request's seeds run (planning/seed_processes.py;
                             # docs/formulation.md, "Seeds side by side")
  seed_workers: 0            # seeds solved side by side, one process each; 0 = one per core,
                             # never more than the seeds to try; 1 = one after another. Behind
                             # neighbour starts the seeds share the same processes: a core no
                             # start needs begins them at once (docs/neighbours.md)
  solver_process: auto       # auto: in a child process when there are seeds to run side by
                             # side, a time limit or a stop (it can then be ended at once, and
                             # a solver crash leaves the caller up); always; never: in the
                             # caller's process, the time limit and a stop looked at between
                             # Ipopt iterations only
  keep_solvers: true         # a solver process that answered waits for the next solve with
                             # the problems it built (one a core at most): the next request of
                             # the same layout skips the build; false: a new process each time
