# The fixed benchmark of traj_gen (bench/run.py). Edit here, not in the code.
#
# Every (case, backend, seed) runs in its own fresh process. Caps (most seeds that "fail" run
# out of time at a per-stage wall-time cap rather than fail to converge, so the caps are
# stated in every result and in docs/benchmarks.md):
#   stage_s  per-stage Ipopt wall cap (LadderConfig.stage_time_limit: the max_wall_time of
#            each solve); a stage that hits it fails the seed
#   run_s    the request's time_limit: the planner's deadline for build + ladder + verification
#   hard_s   the process is killed after this (covers imports, prerequisite loading, a hang)
# backends: "all" = the embedded default (casadi) plus every other installed backend
# (available_backends(): pounce, and the ipopt executable when present).

full:
  backends: all
  derive: [monopod, biped]          # SymPy derivation into an empty TRAJ_GEN_CACHE, per robot
  build:                            # model-build timings per robot and N (repeats = processes)
    - {robot: monopod, task: monopod-hop, nodes: 50, frictions: [cone, pyramid], repeats: 3}
    - {robot: biped, task: steady-state, target_speed: 2.0, nodes: 100, frictions: [cone],
       repeats: 3}
  caps:
    monopod: {stage_s: 300, run_s: 900, hard_s: 1200}
    biped: {stage_s: 1800, run_s: 3600, hard_s: 4200}  # stage 0 of the 2 m/s gait took 1261 s once
  cases:
    # Biped cases first: they are the long pole (35-45 min per seed at N = 100 with casadi),
    # and the turn's phase waits for them. Casadi only, and the seeds a 3-hour run allows:
    # the steady state's seed 0 (which also gives the turn its apex) and two turn seeds.
    # pounce did not finish a monopod ladder within 900 s (casadi: 91-209 s), so a biped
    # pounce seed would be hours; the backend comparison is the monopod's cone mu 0.2, seeds 0-1.
    - {name: biped-steady-2ms, caps: biped, backends: [casadi],
       request: {robot: biped, task: steady-state, target_speed: 2.0, friction: cone, mu: 0.2,
                 nodes: 100, final_eps: 1.0e-4, extras: {horizon: 1.0, swing_height: 0.05}},
       seeds: [0, 1]}
    # Prerequisite (the 2 m/s gait's apex) resolved through traj_gen.experiments.runner: first from a
    # successful biped-steady-2ms run of this benchmark, else solved once in its own process
    # (not counted in the turn's times).
    - {name: biped-turn-right45-2ms, caps: biped, backends: [casadi],
       request: {robot: biped, task: turn, target_speed: 2.0, turn_angle: 45.0, friction: cone,
                 mu: 0.2, nodes: 100, final_eps: 1.0e-4,
                 extras: {horizon: 1.0, final_velocity: rotated}},
       seeds: [0, 1]}
    - {name: monopod-hop-cone-mu0.2, group: monopod-hop-mu0.2, caps: monopod,
       request: {robot: monopod, task: monopod-hop, friction: cone, mu: 0.2, nodes: 50,
                 final_eps: 1.0e-4}, seeds: [0, 1, 2, 3, 4], backend_seeds: {pounce: [0, 1]}}
    - {name: monopod-hop-pyramid-mu0.2, group: monopod-hop-mu0.2, caps: monopod,
       request: {robot: monopod, task: monopod-hop, friction: pyramid, mu: 0.2, nodes: 50,
                 final_eps: 1.0e-4}, seeds: [0, 1, 2, 3, 4], backend_seeds: {pounce: []}}
    # mu = 1.0: three seeds (time budget); pounce only on the first case (see above).
    - {name: monopod-hop-cone-mu1.0, group: monopod-hop-mu1.0, caps: monopod,
       request: {robot: monopod, task: monopod-hop, friction: cone, mu: 1.0, nodes: 50,
                 final_eps: 1.0e-4}, seeds: [0, 1, 2], backend_seeds: {pounce: []}}
    - {name: monopod-hop-pyramid-mu1.0, group: monopod-hop-mu1.0, caps: monopod,
       request: {robot: monopod, task: monopod-hop, friction: pyramid, mu: 1.0, nodes: 50,
                 final_eps: 1.0e-4}, seeds: [0, 1, 2], backend_seeds: {pounce: []}}
  # py-spy samples (native frames too) the first casadi seed of this case, the slowest one, in
  # its own timed run; "slowest" instead adds an extra sampled run of whichever case was slowest
  profile: biped-turn-right45-2ms

quick:                              # checks the harness, not the package: tiny N, eps 1e-2
  backends: [casadi, pounce]
  derive: [monopod]
  build:
    - {robot: monopod, task: monopod-hop, nodes: 12, frictions: [cone], repeats: 1}
  caps:
    quick: {stage_s: 60, run_s: 90, hard_s: 120}
  cases:
    - {name: quick-monopod-hop-cone-mu0.2, group: quick-monopod-hop-mu0.2, caps: quick,
       request: {robot: monopod, task: monopod-hop, friction: cone, mu: 0.2, nodes: 12,
                 final_eps: 1.0e-2}, seeds: [0]}
    - {name: quick-monopod-hop-pyramid-mu0.2, group: quick-monopod-hop-mu0.2, caps: quick,
       backends: [casadi], request: {robot: monopod, task: monopod-hop, friction: pyramid,
                                     mu: 0.2, nodes: 12, final_eps: 1.0e-2}, seeds: [0]}
  profile: quick-monopod-hop-cone-mu0.2

# The performance targets. bench/benchmark_page.py puts the measurement and the distance
# beside each; nothing in the harness is tuned to them.
targets:
  monopod_hop_median_s: 20.0        # full ladder to 1e-4, median over successful seeds
  turn_median_s: 300.0              # biped 45 deg right turn, 2 m/s, N = 100, full ladder
  steady_median_s: 240.0            # biped 2 m/s steady state, N = 100, full ladder
  biped_build_s: 5.0                # biped N = 100 to a ready solver (10 s until 2026-12-18)
  speedup_vs_legacy: 6.0            # config/solver.yaml against bench/settings/legacy.yaml, biped
  monopod_success: 0.8              # success from random seeds
  biped_success: 0.5
