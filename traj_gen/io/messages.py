"""A Trajectory as the ROS 2 messages of its topics, as plain dicts (no message classes).

This is the one definition of what a solution looks like on the ROS graph and in an MCAP
file: the ROS layer (traj_gen.ros.convert) turns these dicts into message objects to publish,
and traj_gen.io.mcap_io encodes the very same dicts to CDR, so a recording equals what was
published. See docs/ros.md for the topic table.

Time line: ``stamp_ns`` is the wall-clock instant of the trajectory's first sample. Every
message is logged at ``stamp_ns + (t - t[0])`` of the instant it describes, so a player that
honours log times replays the motion in real time.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from traj_gen.io.robot_frames import WORLD_FRAME, RobotFrames, quaternion
from traj_gen.model import load_robot
from traj_gen.trajectory import StageStats, Trajectory

DATA_FORMAT = "traj_gen.trajectory/1"
DATA_TOPIC = "/traj_gen/trajectory_data"
TF_TOPIC = "/tf"
# Fixed frames (the joints of the tree that do not move) once per solution, latched, as tf2's
# static broadcaster publishes them: RViz and tf2 listeners expect them there, not on /tf.
TF_STATIC_TOPIC = "/tf_static"
ROBOT_DESCRIPTION_TOPIC = "/robot_description"

# Topic suffix (under the node's namespace, e.g. /planner) -> message type.
JOINT_TRAJECTORY = "joint_trajectory"
BASE_TRAJECTORY = "base_trajectory"
GRF = "ground_reaction_forces"
MARKERS = "markers"
SOLVE_STATS = "solve_stats"
REQUEST = "request"
WRENCH_PREFIX = "wrench/"

TYPES = {
    JOINT_TRAJECTORY: "trajectory_msgs/msg/JointTrajectory",
    BASE_TRAJECTORY: "trajectory_msgs/msg/MultiDOFJointTrajectory",
    GRF: "traj_gen_msgs/msg/ContactStates",
    MARKERS: "visualization_msgs/msg/MarkerArray",
    SOLVE_STATS: "traj_gen_msgs/msg/SolveStats",
    REQUEST: "traj_gen_msgs/msg/PlanRequest",
    WRENCH_PREFIX: "geometry_msgs/msg/WrenchStamped",
    TF_TOPIC: "tf2_msgs/msg/TFMessage",
    TF_STATIC_TOPIC: "tf2_msgs/msg/TFMessage",
    ROBOT_DESCRIPTION_TOPIC: "std_msgs/msg/String",
    DATA_TOPIC: "std_msgs/msg/String",
}

# Topics whose publishers use transient-local durability (latched: a late subscriber gets the
# last solution). The per-instant topics (TF, wrenches, per-knot markers) are volatile.
LATCHED = (JOINT_TRAJECTORY, BASE_TRAJECTORY, GRF, SOLVE_STATS, REQUEST,
           ROBOT_DESCRIPTION_TOPIC, DATA_TOPIC, TF_STATIC_TOPIC)

BASE_JOINT = "floating_base"
CONE_HEIGHT = 0.08  # m, drawn height of a friction cone marker
FORCE_SCALE = 0.25  # m of arrow per body weight of ground reaction force


@dataclass
class Record:
    """One message on one topic at one instant."""

    topic: str
    type_name: str
    log_time: int  # ns since the epoch
    message: dict[str, Any]


def stamp(ns: int) -> dict[str, int]:
    ns = int(ns)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def duration(seconds: float) -> dict[str, int]:
    ns = round(float(seconds) * 1e9)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _vec(v: Any) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(r: np.ndarray) -> dict[str, float]:
    x, y, z, w = quaternion(r)
    return {"x": x, "y": y, "z": z, "w": w}


def _header(ns: int, frame: str = WORLD_FRAME) -> dict[str, Any]:
    return {"stamp": stamp(ns), "frame_id": frame}


def topic(namespace: str, suffix: str) -> str:
    return suffix if suffix.startswith("/") else f"{namespace.rstrip('/')}/{suffix}"


def type_of(suffix: str) -> str:
    return TYPES[WRENCH_PREFIX] if suffix.startswith(WRENCH_PREFIX) else TYPES[suffix]


# ----- the data topic: everything needed to rebuild the Trajectory exactly -----

def _array(a: np.ndarray) -> dict[str, Any]:
    a = np.asarray(a)
    return {"dtype": a.dtype.str, "shape": list(a.shape), "data": a.ravel().tolist()}


def _unarray(d: dict[str, Any]) -> np.ndarray:
    return np.array(d["data"], dtype=np.dtype(d["dtype"])).reshape(d["shape"])


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store {type(value).__name__} in trajectory data")


def trajectory_to_json(traj: Trajectory, **info: Any) -> str:
    """Exact JSON of a Trajectory (floats round-trip bit for bit); ``info`` adds fields."""
    data = {
        "format": DATA_FORMAT,
        "robot": traj.robot,
        "task": traj.task,
        "coordinates": list(traj.coordinates),
        "joints": list(traj.joints),
        "feet": list(traj.feet),
        "arrays": {name: _array(getattr(traj, name)) for name in Trajectory._ARRAYS},
        "extras": {k: _array(v) for k, v in traj.extras.items()},
        "request": traj.request,
        "stages": [asdict(s) for s in traj.stages],
        "problem_size": traj.problem_size,
        "verification": traj.verification,
        **info,
    }
    return json.dumps(data, default=_json_default)


def trajectory_from_json(text: str) -> tuple[Trajectory, dict[str, Any]]:
    """Inverse of trajectory_to_json: the Trajectory and the whole decoded document."""
    data = json.loads(text)
    if data.get("format") != DATA_FORMAT:
        raise ValueError(f"trajectory data format {data.get('format')!r}, expected {DATA_FORMAT}")
    traj = Trajectory(
        robot=data["robot"],
        task=data["task"],
        coordinates=tuple(data["coordinates"]),
        joints=tuple(data["joints"]),
        feet=tuple(data["feet"]),
        request=data["request"],
        stages=[StageStats(**s) for s in data["stages"]],
        problem_size=data["problem_size"],
        verification=data["verification"],
        extras={k: _unarray(v) for k, v in data["extras"].items()},
        **{name: _unarray(v) for name, v in data["arrays"].items()},
    )
    return traj, data


# ----- statistics and request -----

def stage_dict(stage: Any, seed: int = 0, stage_count: int = 0, elapsed: float = 0.0
               ) -> dict[str, Any]:
    """traj_gen_msgs/msg/StageStats from a core StageStats (missing fields from the args)."""
    return {
        "seed": int(getattr(stage, "seed", seed)),
        "stage": int(stage.index),
        "stage_count": int(getattr(stage, "stage_count", stage_count)),
        "eps": float(stage.eps),
        "objective_name": str(stage.objective_name),
        "status": str(stage.status),
        "success": bool(stage.success),
        "iterations": int(stage.iterations),
        "objective": float(stage.objective),
        "constraint_violation": float(stage.constraint_violation),
        "wall_time": float(stage.wall_time),
        "elapsed": float(getattr(stage, "elapsed", elapsed)),
    }


def _uint(value: Any) -> int:
    try:
        return max(0, int(value))
    except (TypeError, ValueError):
        return 0


NO_SEED = -1  # SolveStats.seed of a solution started from a solved neighbour


def solve_stats_dict(traj: Trajectory, wall_time: float | None = None) -> dict[str, Any]:
    """traj_gen_msgs/msg/SolveStats of a solved Trajectory."""
    req, ver, size = traj.request or {}, traj.verification or {}, traj.problem_size or {}
    seeds = req.get("seeds") if isinstance(req.get("seeds"), list) else []
    seed = req.get("seed_used", seeds[0] if seeds else 0)
    if seed is None:  # started from a solved neighbour (planning/neighbours.py): no seed
        seed, seeds_tried = NO_SEED, 0
    else:
        seeds_tried = seeds.index(seed) + 1 if seed in seeds else 1
    stages = traj.stages
    elapsed, stage_msgs = 0.0, []
    for s in stages:
        elapsed += float(s.wall_time)
        stage_msgs.append(stage_dict(s, seed=int(seed), stage_count=len(stages), elapsed=elapsed))
    checks = ver.get("checks", {}) if isinstance(ver.get("checks"), dict) else {}

    def check(*names: str) -> float:
        values = [float(checks[n]["max"]) for n in names
                  if isinstance(checks.get(n), dict) and "max" in checks[n]]
        return max(values) if values else 0.0

    if wall_time is None:
        wall_time = float(req.get("wall_time") or req.get("elapsed_s") or elapsed)
    return {
        "seed": int(seed),
        "seeds_tried": seeds_tried,
        "stages_solved": sum(1 for s in stages if s.success),
        "stage_count": len(stages),
        "iterations": int(req.get("iterations_all_seeds") or sum(int(s.iterations)
                                                                  for s in stages)),
        "wall_time": float(wall_time),
        "final_objective": float(stages[-1].objective) if stages else 0.0,
        "final_eps": float(stages[-1].eps) if stages else float(req.get("final_eps") or 0.0),
        "backend": str(stages[-1].backend if stages else req.get("backend", "")),
        "variables": _uint(size.get("variables")),
        "equality_constraints": _uint(size.get("equality_constraints")),
        "inequality_constraints": _uint(size.get("inequality_constraints")),
        "complementarities": _uint(size.get("complementarities")),
        "verified": bool(ver.get("passed", False)),
        "max_dynamics_residual": check("dynamics"),
        "max_complementarity": check("contact_complementarity", "friction_complementarity",
                                     "slip_complementarity"),
        "stages": stage_msgs,
    }


REQUEST_FIELDS = {
    "robot": str, "task": str, "target_speed": float, "turn_angle": float, "friction": str,
    "mu": float, "nodes": int, "final_eps": float, "time_limit": float, "backend": str,
}


def request_dict(request: dict[str, Any], robot: str = "", task: str = "") -> dict[str, Any]:
    """traj_gen_msgs/msg/PlanRequest from a request mapping (unknown keys -> extra_yaml)."""
    out: dict[str, Any] = {}
    for name, kind in REQUEST_FIELDS.items():
        value = request.get(name)
        out[name] = kind(value) if value not in (None, "") else kind()
    out["robot"] = out["robot"] or robot
    out["task"] = out["task"] or task
    seeds = request.get("seeds") or []
    out["seeds"] = [int(s) for s in seeds] if isinstance(seeds, (list, tuple)) else []
    extras = request.get("extras") or {}
    out["extra_yaml"] = json.dumps(extras, sort_keys=True, default=_json_default) if extras \
        else ""
    return out


# ----- markers -----

def _cone_points(mu: float, pyramid: bool) -> list[dict[str, float]]:
    """TRIANGLE_LIST of a friction cone (or 4-sided pyramid), apex at the origin, opening up."""
    h, r = CONE_HEIGHT, mu * CONE_HEIGHT
    sides = 4 if pyramid else 16
    offset = np.pi / 4 if pyramid else 0.0
    rim = [(r * np.cos(a + offset), r * np.sin(a + offset), h)
           for a in np.linspace(0, 2 * np.pi, sides + 1)[:-1]]
    if pyramid:  # the pyramid's faces are |f_x|, |f_y| <= mu f_z: corners at (+-r, +-r)
        rim = [(x * np.sqrt(2), y * np.sqrt(2), z) for x, y, z in rim]
    apex = (0.0, 0.0, 0.0)
    pts = []
    for k in range(sides):
        for p in (apex, rim[k], rim[(k + 1) % sides]):
            pts.append({"x": float(p[0]), "y": float(p[1]), "z": float(p[2])})
    return pts


def _marker(ns_: int, ns: str, mid: int, mtype: int, action: int = 0, **kw: Any
            ) -> dict[str, Any]:
    m: dict[str, Any] = {
        "header": _header(ns_), "ns": ns, "id": mid, "type": mtype, "action": action,
        "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                 "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
        "scale": {"x": 1.0, "y": 1.0, "z": 1.0},
        "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0},
        "lifetime": {"sec": 0, "nanosec": 0}, "frame_locked": False,
    }
    m.update(kw)
    return m


ARROW, LINE_STRIP, TRIANGLE_LIST = 0, 4, 11
ADD, DELETE = 0, 2
_FOOT_COLORS = [(0.1, 0.5, 1.0), (1.0, 0.3, 0.2), (0.2, 0.8, 0.3), (0.8, 0.3, 0.9)]


# ----- the whole solution -----

def trajectory_records(traj: Trajectory, stamp_ns: int, namespace: str = "/planner",
                       trajectory_id: str = "", wall_time: float | None = None,
                       frames: RobotFrames | None = None) -> list[Record]:
    """Every message of a solution, in log-time order (ties keep topic order).

    Poses, foot positions and velocities are the model's (``frames.robot``); without
    ``frames`` the model of ``traj.robot`` is loaded (a cached load takes milliseconds).
    """
    if frames is None:
        frames = RobotFrames(load_robot(traj.robot))
    robot = frames.robot
    t0 = float(traj.t[0])

    def at(t: float) -> int:
        return int(stamp_ns + round((float(t) - t0) * 1e9))

    def rec(suffix: str, log_time: int, message: dict[str, Any]) -> Record:
        return Record(topic(namespace, suffix), type_of(suffix), log_time, message)

    header = _header(stamp_ns)
    joints = tuple(traj.joints)
    S = frames.joint_matrix(joints)
    node_of = traj.sample_node
    ci = {c: i for i, c in enumerate(traj.coordinates)}
    records: list[Record] = []

    # Joint trajectory: one point per sample; efforts are the node's (piecewise constant) torque.
    points = []
    for k in range(len(traj.t)):
        points.append({
            "positions": (S @ traj.q[k]).tolist(),
            "velocities": (S @ traj.dq[k]).tolist(),
            "accelerations": (S @ traj.ddq[k]).tolist(),
            "effort": traj.tau[node_of[k]].astype(float).tolist(),
            "time_from_start": duration(traj.t[k] - t0),
        })
    records.append(rec(JOINT_TRAJECTORY, stamp_ns,
                       {"header": header, "joint_names": list(joints), "points": points}))

    # Floating base: pose, twist (world-frame angular velocity) and their rates.
    base_points = []
    for k in range(len(traj.t)):
        q, dq, ddq = traj.q[k], traj.dq[k], traj.ddq[k]
        omega, alpha = _base_angular(q, dq, ddq, ci)
        base_points.append({
            "transforms": [{"translation": _vec(q[[ci["x"], ci["y"], ci["z"]]]),
                            "rotation": _quat(frames.base_rotation(q))}],
            "velocities": [{"linear": _vec(dq[[ci["x"], ci["y"], ci["z"]]]),
                            "angular": _vec(omega)}],
            "accelerations": [{"linear": _vec(ddq[[ci["x"], ci["y"], ci["z"]]]),
                               "angular": _vec(alpha)}],
            "time_from_start": duration(traj.t[k] - t0),
        })
    records.append(rec(BASE_TRAJECTORY, stamp_ns,
                       {"header": header, "joint_names": [BASE_JOINT], "points": base_points}))

    # Static-for-the-solution topics.
    records.append(rec(ROBOT_DESCRIPTION_TOPIC, stamp_ns, {"data": frames.urdf()}))
    records.append(rec(REQUEST, stamp_ns, request_dict(traj.request, traj.robot, traj.task)))
    records.append(rec(SOLVE_STATS, stamp_ns, solve_stats_dict(traj, wall_time)))
    records.append(rec(DATA_TOPIC, stamp_ns, {"data": trajectory_to_json(
        traj, trajectory_id=trajectory_id, stamp_ns=int(stamp_ns), namespace=namespace)}))

    # Foot paths over every sample.
    foot_pos = np.array([robot.foot_positions(q) for q in traj.q])  # (M, nf, 3)
    paths = []
    for f, _foot in enumerate(traj.feet):
        r, g, b = _FOOT_COLORS[f % len(_FOOT_COLORS)]
        paths.append(_marker(stamp_ns, "foot_path", f, LINE_STRIP,
                             scale={"x": 0.004, "y": 0.0, "z": 0.0},
                             color={"r": r, "g": g, "b": b, "a": 1.0},
                             points=[_vec(p) for p in foot_pos[:, f]]))
    records.append(rec(MARKERS, stamp_ns, {"markers": paths}))

    # Per knot (node start): contact states, one wrench per foot, cone and force markers.
    request = traj.request or {}
    mu = float(request.get("mu") or 0.0) or 0.5
    pyramid = str(request.get("friction") or "") == "pyramid"
    cone = _cone_points(mu, pyramid)
    weight = 9.81 * max(float(robot.total_mass), 1e-9)
    starts = traj.node_start_samples
    for n in range(traj.n_nodes):
        k = int(starts[n])
        tn = at(traj.node_times[n])
        q, dq = traj.q[k], traj.dq[k]
        pos, vel = robot.foot_positions(q), robot.foot_velocities(q, dq)
        foot_rot = frames.foot_rotations(q)
        contacts, markers = [], []
        for f, foot in enumerate(traj.feet):
            force = traj.grf[n, f].astype(float)
            contacts.append({"foot": foot, "force": _vec(force), "position": _vec(pos[f]),
                             "velocity": _vec(vel[f]), "in_contact": bool(traj.in_contact[n, f]),
                             "slipping": bool(traj.slipping[n, f])})
            records.append(rec(WRENCH_PREFIX + foot, tn, {
                "header": _header(tn, foot),
                "wrench": {"force": _vec(foot_rot[f].T @ force), "torque": _vec((0.0, 0.0, 0.0))}}))
            touching = bool(traj.in_contact[n, f])
            slip = bool(traj.slipping[n, f])
            pose = {"position": _vec(pos[f]), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0,
                                                               "w": 1.0}}
            markers.append(_marker(
                tn, "friction_cone", f, TRIANGLE_LIST, ADD if touching else DELETE, pose=pose,
                color={"r": 1.0, "g": 0.6 if slip else 0.9, "b": 0.1 if slip else 0.2,
                       "a": 0.45}, points=cone if touching else []))
            has_force = float(np.linalg.norm(force)) > 1e-6 * weight
            tip = pos[f] + force / weight * FORCE_SCALE
            markers.append(_marker(
                tn, "grf", f, ARROW, ADD if has_force else DELETE,
                scale={"x": 0.01, "y": 0.02, "z": 0.03},
                color={"r": 0.9, "g": 0.1, "b": 0.1, "a": 1.0},
                points=[_vec(pos[f]), _vec(tip)] if has_force else []))
        records.append(rec(GRF, tn, {"header": header,
                                     "time_from_start": duration(traj.node_times[n] - t0),
                                     "contacts": contacts}))
        records.append(rec(MARKERS, tn, {"markers": markers}))

    # TF: the fixed joints of the tree once on /tf_static (stamped at the start); at every
    # sample world -> base, then the revolute joints down the legs on /tf.
    def transform(tk: int, frame: Any, trans: np.ndarray, rot: np.ndarray) -> dict[str, Any]:
        return {"header": _header(tk, frame.parent), "child_frame_id": frame.name,
                "transform": {"translation": _vec(trans), "rotation": _quat(rot)}}

    t_start = at(traj.t[0])
    records.append(rec(TF_STATIC_TOPIC, t_start, {"transforms": [
        transform(t_start, frame, trans, rot)
        for frame, trans, rot in frames.local_transforms(traj.q[0]) if not frame.joint]}))
    for k in range(len(traj.t)):
        tk = at(traj.t[k])
        q = traj.q[k]
        transforms = [{"header": _header(tk), "child_frame_id": frames.base, "transform": {
            "translation": _vec(q[[ci["x"], ci["y"], ci["z"]]]),
            "rotation": _quat(frames.base_rotation(q))}}]
        transforms += [transform(tk, frame, trans, rot)
                       for frame, trans, rot in frames.local_transforms(q) if frame.joint]
        records.append(rec(TF_TOPIC, tk, {"transforms": transforms}))

    records.sort(key=lambda r: r.log_time)  # stable: ties keep the order above
    return records


def _base_angular(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, ci: dict[str, int]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """World-frame angular velocity and acceleration of R = Rz(psi) Rx(phi) Ry(theta).

    The Euler-rate axes in closed form; the model has no angular-velocity function, and the
    base rotation itself is the model's (RobotFrames.base_rotation).
    """
    phi, psi = q[ci["phi"]], q[ci["psi"]]
    dphi, dtheta, dpsi = dq[ci["phi"]], dq[ci["theta"]], dq[ci["psi"]]
    ddphi, ddtheta, ddpsi = ddq[ci["phi"]], ddq[ci["theta"]], ddq[ci["psi"]]
    ez = np.array([0.0, 0.0, 1.0])
    ex = np.array([np.cos(psi), np.sin(psi), 0.0])  # roll axis in the world: Rz(psi) x
    ey = np.array([-np.sin(psi) * np.cos(phi), np.cos(psi) * np.cos(phi),
                   np.sin(phi)])  # pitch axis in the world: Rz(psi) Rx(phi) y
    omega = ez * dpsi + ex * dphi + ey * dtheta
    dex = np.cross(ez * dpsi, ex)
    dey = np.cross(ez * dpsi + ex * dphi, ey)
    alpha = ez * ddpsi + ex * ddphi + ey * ddtheta + dex * dphi + dey * dtheta
    return omega, alpha
