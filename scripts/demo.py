"""`make demo`: start the planner, plan a monopod hop through ~/plan, receive it, summarise.

Runs planner_node in this process (a MultiThreadedExecutor in a thread, as `planner_node`
would), calls its ~/plan service with the embedded default solver, receives the solution on
~/joint_trajectory (transient local) and prints where the MCAP recording is and a summary.
The library goes to $TRAJ_GEN_LIBRARY or build/demo_library (a repeated run is served from it;
pass --fresh to solve again).
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=16, help="collocation nodes N (16)")
    parser.add_argument("--final-eps", type=float, default=1e-2)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--time-limit", type=float, default=170.0, help="s")
    parser.add_argument("--fresh", action="store_true", help="ignore the library: solve again")
    args = parser.parse_args()

    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from traj_gen_msgs.msg import PlanRequest
    from traj_gen_msgs.srv import PlanTrajectory
    from trajectory_msgs.msg import JointTrajectory

    from traj_gen.io.mcap_io import read_trajectory
    from traj_gen.ros.planner_node import PlannerNode
    from traj_gen.ros.publishing import LATCHED_QOS

    library = Path(os.environ.get("TRAJ_GEN_LIBRARY", ROOT / "build" / "demo_library"))
    wall_start = time.monotonic()
    rclpy.init()
    planner = PlannerNode(parameter_overrides=[
        Parameter("library_folder", value=str(library)),
        Parameter("use_library", value=not args.fresh),
        Parameter("animate", value=False)])
    caller = Node("demo_caller")
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(planner)
    executor.add_node(caller)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        received: list = []
        caller.create_subscription(JointTrajectory, "/planner/joint_trajectory",
                                   received.append, LATCHED_QOS)
        client = caller.create_client(PlanTrajectory, "/planner/plan")
        if not client.wait_for_service(timeout_sec=20.0):
            print("demo: the planner's ~/plan service did not come up", file=sys.stderr)
            return 1
        request = PlanTrajectory.Request()
        request.request.robot = PlanRequest.ROBOT_MONOPOD
        request.request.task = PlanRequest.TASK_MONOPOD_HOP
        request.request.nodes = args.nodes
        request.request.final_eps = args.final_eps
        request.request.seeds = args.seeds
        request.request.time_limit = args.time_limit
        print(f"demo: calling /planner/plan: monopod hop, N = {args.nodes}, "
              f"final eps = {args.final_eps:g}, seeds {args.seeds} ...", flush=True)
        future = client.call_async(request)
        while not future.done():
            time.sleep(0.05)
        response = future.result()
        if not response.success:
            print(f"demo: planning failed: {response.message}", file=sys.stderr)
            return 1
        deadline = time.monotonic() + 10.0
        while not received and time.monotonic() < deadline:
            time.sleep(0.05)
        if not received:
            print("demo: no trajectory arrived on /planner/joint_trajectory", file=sys.stderr)
            return 1
        msg = received[-1]
        traj = read_trajectory(response.mcap_path)
        s = response.stats
        print("demo: received /planner/joint_trajectory: "
              f"{len(msg.points)} points of joints {list(msg.joint_names)}")
        print(f"  MCAP file     {response.mcap_path}")
        print(f"  trajectory id {response.trajectory_id}")
        print(f"  result        {response.message}")
        print(f"  duration      {traj.duration:.3f} s over {traj.n_nodes} nodes")
        print(f"  stages        {s.stages_solved}/{s.stage_count} "
              f"(eps {' -> '.join(f'{st.eps:g}' for st in s.stages)})")
        print(f"  iterations    {s.iterations} (seed {s.seed}, {s.seeds_tried} tried, "
              f"backend {s.backend or '?'})")
        total = time.monotonic() - wall_start
        print(f"  solve time    {s.wall_time:.1f} s; demo total {total:.1f} s")
        print(f"  verified      {s.verified} (max dynamics residual "
              f"{s.max_dynamics_residual:.2e}, max complementarity {s.max_complementarity:.2e})")
        print(f"  replay with   .venv/bin/traj-gen replay {response.mcap_path}")
        return 0
    finally:
        # A solve still running (Ctrl-C) is told to stop first; the executor then stops
        # before the queue and the action server go, which ended under a spinning executor
        # leave a task whose error nobody reads ("cannot use Destroyable ..." at exit).
        planner.stop_solving()
        executor.shutdown(timeout_sec=10.0)
        spinner.join(5.0)
        planner.shutdown()
        planner.destroy_node()
        caller.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
