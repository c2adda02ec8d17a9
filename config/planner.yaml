# Parameters of planner_node and stitcher_node (ROS 2 parameter-file format).
#   planner_node --ros-args --params-file config/planner.yaml
# Every parameter is declared by the node with the default shown here; docs/ros.md explains them.
planner:
  ros__parameters:
    # Folder of the trajectory library (one MCAP file per solution, found again by request id).
    library_folder: "~/.local/share/traj_gen/library"
    # Serve a repeated identical request (same task parameters and seeds) from its file.
    use_library: true
    # Wall-time limit of one request when the request says 0, s.
    time_limit: 600.0
    # Default solver options, used where the request leaves a field empty or zero.
    backend: "auto"             # auto | casadi | pounce | ipopt
    final_eps: 0.0              # 0 = the core's default (1e-4)
    seeds: [0, 1, 2]            # initial-guess seeds tried in order
    max_seed_attempts: 5
    # Overrides of the solver settings (ladder, seeding, verify) as a YAML mapping; "" = none.
    solver_overrides_yaml: ""
    # Default node counts N per task when the request says 0 (0 = the task's own default).
    default_nodes:
      monopod_hop: 0
    # Play TF, wrenches and markers in real time after each solution (for rviz2 / Foxglove).
    animate: true
    # Requests that may wait behind the running solve (FIFO); one more is refused ("queue full").
    max_queue: 4
    # Where a solve starts: auto = from the nearest solved neighbour in the library when one
    # is within reach (config/neighbours.yaml, docs/neighbours.md), else the request's random
    # seeds; random = always the seeds; neighbour = only from a neighbour.
    seeding: "auto"

stitcher:
  ros__parameters:
    library_folder: "~/.local/share/traj_gen/library"
    join_tolerance: 0.001       # max abs state jump at a join, SI units
    animate: true
    # Requests that may wait behind the running stitch; one more is refused ("queue full").
    max_queue: 4
