# Thesis Section 4.2: the monopod hop 45 deg off the x axis (traj_gen/tasks/monopod_hop.py).
# `traj-gen plan monopod-hop` starts from these values; command-line options override them.
request:
  robot: monopod
  friction: cone             # cone | pyramid
  mu: 0.2                    # slippery (thesis also runs 1.0)
  nodes: 50                  # N
  final_eps: 1.0e-4
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  max_seed_attempts: 10
  target_speed: 1.0          # m/s along the heading at t = 0
  backend: auto
task:
  horizon: 0.5               # s, T of (3.32)
  heading_deg: 45.0
  contact_window: [0.4, 0.6] # fractions of N: nodes 20..30 of 50
  contact_force_bw: 1.0      # lambda_z >= 1 BW in the window
  # The added requirement (docs/formulation.md, "The hop requirement"):
  flight_time: 0.12          # s, each flight phase lasts at least this long
  hard_flight: true          # lambda_z = 0 on flight nodes (false: lambda_z <= eps, thesis)
  apex_clearance: 0.0        # m, foot height at the start (optional)
