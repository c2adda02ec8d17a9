"""What several test modules share: small request builders, hand-made trajectories with
known geometry (no solve), and a planner node with a client in one process.

Fixtures, not mocks: the hand-made trajectories have the exact shapes and sampling convention
of traj_gen.trajectory (states at the start and the 3 Radau points of every node), so the
conversion, recording, stitching and analysis code under test runs as it does on a solution.
The ROS pieces import rclpy when used, so the modules without ROS import this file too.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from traj_gen.request import PlanRequest
from traj_gen.tasks.contact_schedule import contact_windows
from traj_gen.trajectory import StageStats, Trajectory

# ----- small-N biped solves (the session fixtures in conftest.py) ---------------------------
#
# N = 24 and final eps = 1 (four stages: J_initialize at 1000, J_time at 100 and 10, J_torque
# at 1) keep each ladder at 2-3 min in the suite, two processes on two cores (2026-12-17, seed
# 0: steady 127 s, acceleration 185 s, deceleration 169 s, turn 106 s; to eps 1e-2 they took
# 166, 262, 251 and 171 s). The tests check the tasks, stitching and the ROS path, which do not
# depend on how far eps is squeezed; the ladder to 1e-2 and 1e-4 is test_optimize_ladder's
# (monopod). Every result must still pass the verifier at its eps. conftest.py makes each of
# them once per test run, whichever pytest-xdist worker needs it first.

N = 24
FINAL_EPS = 1.0
SPEED = 2.0
SEEDS = [0, 1, 2]


def request(task: str, **kw: Any) -> PlanRequest:
    return PlanRequest(robot="biped", task=task, target_speed=SPEED, nodes=N, seeds=SEEDS,
                       max_seed_attempts=len(SEEDS), final_eps=FINAL_EPS, backend="casadi",
                       **kw)


def plan_task(biped: Any, task: str, extras: dict, gait: Any = None, **kw: Any) -> Any:
    """``gait``: the steady state the apex came from, in memory (plan's ``gait``), as a grid
    hands it to the tasks that start from its gait (the acceleration's ramp seed)."""
    from traj_gen.planning.planner import plan

    return plan(request(task, extras=extras, **kw), robot=biped, gait=gait)


# ----- a hand-made monopod hop (conversion, recording and replay without a solve) ------------

RADAU = np.array([0.155051025721682, 0.644948974278318, 1.0])  # 3-point Radau IIA
G = 9.81
MONOPOD = ("x", "y", "z", "phi", "theta", "psi", "theta_hip", "theta_knee")


def fake_hop(nodes: int = 12, h: float = 0.04, seed: int = 0, x0: float = 0.0,
             task: str = "monopod-hop") -> Trajectory:
    """Stance (first quarter), ballistic flight, stance; legs vertical, body upright."""
    n = nodes
    node_times = np.arange(n + 1) * h
    t = np.concatenate([[0.0], (node_times[:-1, None] + RADAU[None, :] * h).ravel()])
    lift, land = node_times[n // 4], node_times[n - n // 4]
    flight = land - lift
    v0 = G * flight / 2  # takeoff speed of the ballistic phase, m/s
    vx = 0.3  # forward speed in flight, m/s
    q = np.zeros((len(t), 8))
    dq = np.zeros_like(q)
    ddq = np.zeros_like(q)
    q[:, 3:] = np.radians([0.0, 90.0, 0.0, 90.0, 90.0])
    s = np.clip(t - lift, 0.0, flight)
    in_air = (t > lift) & (t < land)
    q[:, 0] = x0 + vx * s
    q[:, 2] = 0.4 + v0 * s - G / 2 * s**2
    dq[:, 0] = np.where(in_air, vx, 0.0)
    dq[:, 2] = np.where(in_air, v0 - G * s, 0.0)
    ddq[:, 2] = np.where(in_air, -G, 0.0)
    # a small, smooth leg swing in flight (absolute pitches), consistent across q, dq, ddq
    w = np.pi / flight
    swing = 0.1 * np.sin(w * s)
    q[:, 6] += swing
    q[:, 7] -= swing
    dq[:, 6] = np.where(in_air, 0.1 * w * np.cos(w * s), 0.0)
    dq[:, 7] = -dq[:, 6]
    ddq[:, 6] = np.where(in_air, -0.1 * w**2 * np.sin(w * s), 0.0)
    ddq[:, 7] = -ddq[:, 6]
    mid = node_times[:-1] + h / 2
    stance = (mid < lift) | (mid > land)
    mass = 2.5
    grf = np.zeros((n, 1, 3))
    grf[stance, 0, 2] = mass * G
    grf[stance, 0, 0] = 0.05 * mass * G
    tau = np.stack([np.linspace(-2, 2, n), np.linspace(1, -1, n)], axis=1)
    rng = np.random.default_rng(seed)
    stages = [
        StageStats(index=i, eps=10.0 ** (3 - i), objective_name="initialize" if i == 0 else
                   "time", status="solved", success=True, iterations=int(rng.integers(5, 50)),
                   wall_time=0.1 * (i + 1), objective=1.0 / (i + 1), constraint_violation=1e-9,
                   backend="casadi")
        for i in range(4)
    ]
    return Trajectory(
        robot="monopod", task=task, coordinates=MONOPOD, joints=("hip", "knee"),
        feet=("foot",), t=t, q=q, dq=dq, ddq=ddq, node_times=node_times, tau=tau, grf=grf,
        in_contact=stance[:, None].copy(), slipping=np.zeros((n, 1), dtype=bool),
        request={"robot": "monopod", "task": task, "mu": 0.8, "friction": "cone",
                 "nodes": n, "seeds": [seed], "final_eps": 1.0, "extras": {"hop": 0.1}},
        stages=stages,
        problem_size={"variables": 1234, "equality_constraints": 1000,
                      "inequality_constraints": 300, "complementarities": 60},
        verification={"passed": True, "eps": 1.0,
                      "checks": {"dynamics": {"max": 1e-7, "tol": 1e-5, "passed": True},
                                 "contact_complementarity": {"max": 0.5, "tol": 1.0,
                                                             "passed": True}}},
        extras={"step": np.full(n, h), "foot_height": rng.random((n, 1))},
    )


# ----- a hand-made biped steady state with chosen foot loads (no physics) ---------------------
#
# The base runs along x at a constant height with every link vertical (feet 5 cm up); each
# foot's normal force is constant over its Figure 5.2 window and set so that the foot carries
# the asked share of m g T there. Node steps vary, so h-weighting errors show.

BIPED_COORDS = ("x", "y", "z", "phi", "theta", "psi", "theta_left_hip", "theta_left_knee",
          "theta_right_hip", "theta_right_knee")
BIPED_FEET = ("left_foot", "right_foot")
BIPED_JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")
WEIGHT = 4.75 * 9.81  # N, the biped's m g


def steady_like(shares: dict[str, float], nodes: int = 12, duration: float = 0.3,
                outside: float = 0.0, extras: dict | None = None) -> Trajectory:
    """Steady-state biped trajectory whose feet carry ``shares`` of m g T in their windows;
    ``outside`` (N) is a constant normal force on every node outside a foot's window."""
    rng = np.random.default_rng(3)
    h = rng.uniform(0.5, 1.5, nodes)
    h *= duration / h.sum()
    node_times = np.concatenate([[0.0], np.cumsum(h)])
    t = np.concatenate([[0.0], (node_times[:-1, None] + h[:, None] * RADAU).ravel()])
    q = np.zeros((t.size, len(BIPED_COORDS)))
    dq = np.zeros_like(q)
    q[:, 0], dq[:, 0] = 2.0 * t, 2.0
    q[:, 2] = 0.45
    q[:, 4:] = np.pi / 2
    q[:, 5] = 0.0
    grf = np.zeros((nodes, 2, 3))
    for f, foot in enumerate(BIPED_FEET):
        first, last = contact_windows(nodes)[foot]
        grf[:, f, 2] = outside
        window_time = node_times[last + 1] - node_times[first]
        grf[first:last + 1, f, 2] = shares.get(foot, 0.0) * WEIGHT * duration / window_time
    loaded = grf[..., 2] > 0.01 * WEIGHT
    return Trajectory(
        robot="biped", task="steady-state", coordinates=BIPED_COORDS, joints=BIPED_JOINTS,
        feet=BIPED_FEET,
        t=t, q=q, dq=dq, ddq=np.zeros_like(q), node_times=node_times,
        tau=np.zeros((nodes, 4)), grf=grf, in_contact=loaded, slipping=np.zeros_like(loaded),
        request={"mu": 0.2, "friction": "cone", "extras": dict(extras or {})},
        verification={"passed": True},
    )


# ----- a hand-made segment with known geometry (stitching) --------------------------------------

def segment(task: str, nodes: int, speed: float, turn: float = 0.0, dt: float = 0.02) -> Trajectory:
    """Base moving at ``speed`` along its heading, which eases from 0 to ``turn`` (smoothstep).

    Starts at the origin with heading 0, as every planned segment does in its own frame.
    """
    m = 1 + 3 * nodes
    t = np.linspace(0.0, nodes * dt, m)
    s = t / t[-1]
    psi = turn * (3 * s**2 - 2 * s**3)
    dpsi = turn * (6 * s - 6 * s**2) / t[-1]
    q = np.zeros((m, len(MONOPOD)))
    dq = np.zeros_like(q)
    q[:, 2] = 0.5
    q[:, 5] = psi
    dq[:, 5] = dpsi
    dq[:, 0], dq[:, 1] = speed * np.cos(psi), speed * np.sin(psi)
    # Positions by trapezoidal integration of the velocity, starting at the origin.
    for axis in (0, 1):
        q[1:, axis] = np.cumsum(0.5 * (dq[1:, axis] + dq[:-1, axis]) * np.diff(t))
    grf = np.zeros((nodes, 1, 3))
    grf[:, 0, 0] = 1.0  # a push along the local x axis: must rotate with the segment
    return Trajectory(
        robot="monopod", task=task, coordinates=MONOPOD, joints=("hip", "knee"), feet=("foot",),
        t=t, q=q, dq=dq, ddq=np.zeros_like(q), node_times=t[::3], tau=np.zeros((nodes, 2)),
        grf=grf, in_contact=np.zeros((nodes, 1), bool), slipping=np.zeros((nodes, 1), bool),
        verification={"passed": True},
    )


# ----- a planner node and a client in one process ------------------------------------------------

class Graph:
    def __init__(self, library: Path, **params) -> None:
        """A planner node (``params``: more of its parameters) and a client node."""
        import rclpy
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from traj_gen_msgs.srv import PlanTrajectory

        from traj_gen.ros.planner_node import PlannerNode

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        self.planner = PlannerNode(context=self.context, parameter_overrides=[
            Parameter("library_folder", value=str(library)),
            Parameter("animate", value=False),
            *(Parameter(k, value=v) for k, v in params.items())])
        self.client_node = Node("test_client", context=self.context)
        for node in (self.planner, self.client_node):
            self.executor.add_node(node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()
        self.plan = self.client_node.create_client(PlanTrajectory, "/planner/plan")
        assert self.plan.wait_for_service(timeout_sec=10.0)

    def call(self, client, request, timeout: float = 60.0):
        future = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert future.done(), "no answer in time"
        return future.result()

    def subscribe(self, msg_type, topic: str, qos=None) -> list:
        from traj_gen.ros.publishing import LATCHED_QOS

        got: list = []
        self.client_node.create_subscription(msg_type, topic, got.append,
                                             qos or LATCHED_QOS)
        return got

    def close(self) -> None:
        import rclpy

        self.planner.shutdown()
        self.executor.shutdown()
        self.planner.destroy_node()
        self.client_node.destroy_node()
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=5)


def wait_for(items: list, count: int = 1, timeout: float = 10.0) -> list:
    deadline = time.monotonic() + timeout
    while len(items) < count and time.monotonic() < deadline:
        time.sleep(0.02)
    return items


def hop_request(**fields: Any) -> Any:
    """A PlanTrajectory service request for a small monopod hop, ``fields`` set on it."""
    from traj_gen_msgs.srv import PlanTrajectory

    req = PlanTrajectory.Request()
    req.request.robot = "monopod"
    req.request.task = "monopod-hop"
    req.request.nodes = 12
    req.request.seeds = [1]
    for k, v in fields.items():
        setattr(req.request, k, v)
    return req


def record_and_deliver(planner: Any, traj: Trajectory, tid: str, path: Path) -> Any:
    """Record a hand-made solution into the planner's library at ``path``, then publish and
    answer it as the node does a solved request (``PlannerNode.deliver``)."""
    from traj_gen.io.messages import trajectory_records
    from traj_gen.planning.serve import Served

    stamp, ns = time.time_ns(), planner.get_fully_qualified_name()
    records = trajectory_records(traj, stamp, ns, tid, None)
    planner.library.record(traj, tid, path, stamp_ns=stamp, namespace=ns, records=records)
    return planner.deliver(Served(traj, tid, path, False, "", stamp, records))


# ----- a stitcher node and its clients in one process -----------------------------------------

STAMP = 1_700_000_000_000_000_000  # ns: the recordings' stamp in the stitcher tests


def segments(tmp_path: Path) -> tuple[Any, list[str]]:
    """accel + steady + decel stand-ins recorded into a library under ``tmp_path`` (monopod
    hops: the stitcher must not care about tasks); the library and the three ids."""
    from traj_gen.io.library import Library
    from traj_gen.io.mcap_io import write_trajectory

    lib = Library(tmp_path / "lib")
    ids = []
    for k, task in enumerate(("acceleration", "steady-state", "deceleration")):
        tid = f"{k:016x}"
        write_trajectory(lib.path_for(task, tid), fake_hop(nodes=8, task=task), STAMP,
                         trajectory_id=tid)
        ids.append(tid)
    return lib, ids


class StitcherGraph:
    def __init__(self, library: Path, threads: int = 3, **params: Any) -> None:
        """A stitcher node (``params``: more of its parameters) spun by ``threads`` threads;
        ``client(name)`` adds client nodes."""
        import rclpy
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.parameter import Parameter

        from traj_gen.ros.stitcher_node import StitcherNode

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=threads, context=self.context)
        self.stitcher = StitcherNode(context=self.context, parameter_overrides=[
            Parameter("library_folder", value=str(library)), Parameter("animate", value=False),
            *(Parameter(k, value=v) for k, v in params.items())])
        self.executor.add_node(self.stitcher)
        self.nodes: list[Any] = [self.stitcher]
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def client(self, name: str) -> Any:
        from rclpy.node import Node

        node = Node(name, context=self.context)
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def close(self) -> None:
        import rclpy

        self.stitcher.shutdown()
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=5)
