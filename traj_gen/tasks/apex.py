"""The apex state of a steady-state gait, and the boundary-condition helpers the biped tasks share.

The apex state is the *start* state (q[0], dq[0]) of a solved steady-state gait: the gait
starts at the apex of a flight phase (3.2.4: x0 = y0 = 0, z'0 = 0, z''[0, 1] = -g), so its
first sample is the state the acceleration ends in (5.5), the deceleration starts from (5.6)
and the turn starts from and (rotated) ends in (6.1)-(6.2).

Where the apex comes from (in this order), read from the request's ``extras``:
    ``apex``       {"q": [...], "dq": [...]} in the robot's coordinate order (SI), optionally
                   with "source" (provenance text) and "gait" (the file of the steady-state
                   trajectory it was taken from: the turn's gait seed, optimize/seeding.py;
                   not part of the problem). Self-contained, so the request (and the
                   library id hashed from it) carries the state it was planned from.
    ``apex_from``  a trajectory file: .npz (Trajectory.save) or .mcap (traj_gen.io); it is
                   the gait too.
``planning.serve`` and the experiments resolve a task's prerequisites (a steady-state request)
to a Trajectory (planning/prerequisites.py) and write its apex into ``extras["apex"]`` before
planning.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self

import numpy as np
import pyomo.environ as pe

from traj_gen.errors import InvalidRequest

BIPED_COORDINATES = ("x", "y", "z", "phi", "theta", "psi", "theta_left_hip", "theta_left_knee",
                     "theta_right_hip", "theta_right_knee")


@dataclass(frozen=True)
class ApexState:
    """A state of the robot (SI: m, rad, m/s, rad/s) in ``coordinates`` order."""

    coordinates: tuple[str, ...]
    q: tuple[float, ...]
    dq: tuple[float, ...]
    source: str = ""
    gait: str = ""  # the steady-state trajectory file the apex is the start of ("": unknown)

    def value(self, name: str) -> float:
        return self.q[self.coordinates.index(name)]

    def rate(self, name: str) -> float:
        return self.dq[self.coordinates.index(name)]

    @property
    def speed(self) -> float:
        """Horizontal base speed |(x', y')| (m/s), the |v_steady-state| of (6.2)."""
        return math.hypot(self.rate("x"), self.rate("y"))

    def as_extras(self) -> dict[str, Any]:
        extras = {"q": list(self.q), "dq": list(self.dq), "source": self.source}
        if self.gait:
            extras["gait"] = self.gait
        return extras


def apex_state(traj: Any, source: str = "") -> ApexState:
    """The apex (start) state of a steady-state Trajectory."""
    task = str(getattr(traj, "task", ""))
    if task and task != "steady-state":
        raise InvalidRequest("extras.apex_from", f"the apex comes from a steady-state "
                             f"trajectory, got task {task!r}")
    return ApexState(tuple(traj.coordinates), tuple(float(v) for v in traj.q[0]),
                     tuple(float(v) for v in traj.dq[0]), source,
                     str(getattr(traj, "source_path", "") or ""))


def load_trajectory(path: str | Path) -> Any:
    """A Trajectory from .npz (Trajectory.save) or .mcap (traj_gen.io.mcap_io)."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise InvalidRequest("extras.apex_from", f"no such trajectory file: {path}")
    if path.suffix == ".npz":
        from traj_gen.trajectory import Trajectory

        return Trajectory.load(path)
    if path.suffix == ".mcap":
        from traj_gen.io.mcap_io import read_trajectory

        return read_trajectory(path)
    raise InvalidRequest("extras.apex_from", f"allowed: a .npz or .mcap file, got {path.name}")


def apex_from_extras(extras: Mapping[str, Any], task: str) -> ApexState:
    """The apex state named by ``extras`` (module docstring); InvalidRequest if absent."""
    if extras.get("apex") is not None:
        raw = extras["apex"]
        if not isinstance(raw, Mapping) or "q" not in raw or "dq" not in raw:
            raise InvalidRequest("extras.apex", "a mapping {q: [10 floats], dq: [10 floats]}")
        q, dq = _vector("extras.apex.q", raw["q"]), _vector("extras.apex.dq", raw["dq"])
        gait = raw.get("gait", "")
        if not isinstance(gait, str):
            raise InvalidRequest("extras.apex.gait", f"a trajectory file path, got {gait!r}")
        return ApexState(BIPED_COORDINATES, q, dq, str(raw.get("source", "")), gait)
    if extras.get("apex_from"):
        path = str(extras["apex_from"])
        return apex_state(load_trajectory(path), source=path)
    raise InvalidRequest("extras.apex", f"{task} needs the apex state of a steady-state gait: "
                         "give extras.apex {q, dq} or extras.apex_from (.npz/.mcap), or plan "
                         "through traj_gen.planning.serve, which solves the prerequisite")


def _vector(name: str, value: Any) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidRequest(name, f"a list of {len(BIPED_COORDINATES)} numbers") from None
    if arr.shape != (len(BIPED_COORDINATES),) or not np.all(np.isfinite(arr)):
        raise InvalidRequest(name, f"a list of {len(BIPED_COORDINATES)} finite numbers "
                             f"(order {list(BIPED_COORDINATES)}), got {value!r}")
    return tuple(float(v) for v in arr)


# ----- request parsing shared by the biped tasks --------------------------------------------

def check_range(name: str, value: Any, lo: float, hi: float, unit: str) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not lo <= value <= hi:
        raise InvalidRequest(name, f"allowed range {lo:g}..{hi:g} {unit}, got {value!r}")


def task_extras(request: Any, task: str, allowed: Iterable[str]) -> dict[str, Any]:
    """The request's extras, rejecting unknown keys and a robot other than the biped."""
    extras = dict(getattr(request, "extras", {}) or {})
    allowed = list(allowed)
    unknown = sorted(set(extras) - set(allowed))
    if unknown:
        raise InvalidRequest(f"extras.{unknown[0]}", f"unknown {task} parameter; allowed: "
                             f"{allowed}")
    if getattr(request, "robot", "biped") != "biped":
        raise InvalidRequest("robot", f"{task} needs robot 'biped', got {request.robot!r}")
    return extras


def speed_of(request: Any, default: float) -> float:
    v = getattr(request, "target_speed", None)
    v = default if v is None else v
    check_range("target_speed", v, 0.0, 10.0, "m/s")
    return float(v)


def reject_turn(request: Any, task: str) -> None:
    """InvalidRequest unless the request's turn_angle is 0 (a task that does not turn)."""
    if getattr(request, "turn_angle", 0.0) not in (0, 0.0):
        raise InvalidRequest("turn_angle", f"{task} does not turn; allowed: 0")


# ----- boundary conditions through Problem's accessors --------------------------------------

def fix_start_state(problem: Any, q: Sequence[float], dq: Sequence[float],
                    names: Iterable[str] | None = None) -> None:
    """q[0] and dq[0] set by bounds (3.2.4: initial conditions were bounds)."""
    coords = problem.robot.coordinates
    for name in names if names is not None else coords:
        i = coords.index(name)
        problem.fix_start(name, float(q[i]))
        problem.start_rate(name).fix(float(dq[i]))


def constrain_end(problem: Any, label: str, values: Mapping[str, float], *, rate: bool) -> None:
    """q_end (or dq_end) = values, as equality constraints (3.2.4: final conditions were
    equality constraints). The values are mutable Params (``<label>_target``), so that a
    problem built once can be posed again with others (set_end_values)."""
    names = list(values)
    if not names:
        return
    acc = problem.end_rate if rate else problem.end
    target = pe.Param(names, mutable=True, initialize={n: float(values[n]) for n in names})
    problem.m.task.add_component(f"{label}_target", target)
    problem.add_constraint(label, index=names, rule=lambda m, name: acc(name) == target[name])


def set_end_values(problem: Any, label: str, values: Mapping[str, float]) -> None:
    """New values for the end constraints ``label`` (constrain_end), the same names."""
    target = problem.m.task.component(f"{label}_target")
    for name, value in values.items():
        target[name].set_value(float(value))


# ----- what the apex-based tasks share -------------------------------------------------------

def steady_state_prerequisite(request: Any, speed: float, horizon: float = 1.0) -> Any:
    """The steady-state request whose apex an accel/decel/turn request needs: the same
    robot, speed, N, friction, mu, final eps, seeds and backend (thesis: the same N = 100, or
    150 at 4 m/s, and T = 1.0 s for all four tasks)."""
    from traj_gen.request import PlanRequest

    return PlanRequest(robot="biped", task="steady-state", target_speed=speed, turn_angle=0.0,
                       friction=request.friction, mu=request.mu, nodes=request.nodes,
                       seeds=list(request.seeds), max_seed_attempts=request.max_seed_attempts,
                       final_eps=request.final_eps, time_limit=request.time_limit,
                       backend=request.backend, extras={"horizon": horizon})


def state_gap(traj: Any, sample: int, q: Sequence[float] | None, dq: Sequence[float] | None,
              skip_q: Iterable[str] = (), skip_dq: Iterable[str] = ()) -> float:
    """max |state - target| at one sample over the coordinates not skipped (SI)."""
    gaps = [0.0]
    for i, c in enumerate(traj.coordinates):
        if q is not None and c not in skip_q:
            gaps.append(abs(float(traj.q[sample, i]) - float(q[i])))
        if dq is not None and c not in skip_dq:
            gaps.append(abs(float(traj.dq[sample, i]) - float(dq[i])))
    return max(gaps)


def apex_prerequisites(request: Any) -> list:
    """The steady-state gait whose apex a task starts or ends at, unless the request has it."""
    extras = dict(request.extras or {})
    if extras.get("apex") is not None or extras.get("apex_from"):
        return []
    return [steady_state_prerequisite(request, speed_of(request, 2.0),
                                      extras.get("horizon", 1.0))]


# The extras every apex-based task accepts; a task appends its own.
APEX_EXTRA_KEYS = ("horizon", "apex", "apex_from")


@dataclass(frozen=True)
class ApexTaskParams:
    """The parameters of a task that starts or ends at the apex of a steady-state gait
    (acceleration, deceleration, turn); a task's params subclass this and add their own."""

    # The apex state as plain tuples, so the params stay JSON-ready (trajectory metadata).
    apex_q: tuple[float, ...] = ()
    apex_dq: tuple[float, ...] = ()
    # Provenance text, not part of the problem: the same apex read from another copy of its
    # file poses the same problem (planning.keys.request_key leaves "never" fields out).
    apex_source: str = field(default="", metadata={"key": "never"})
    # The gait file the apex came from (the turn's gait seed): provenance too.
    apex_gait: str = field(default="", metadata={"key": "never"})
    speed: float = 2.0  # m/s, the speed of the gait whose apex the task starts or ends at
    horizon: float = 1.0  # s, T of (3.32)

    @classmethod
    def from_apex(cls, apex: ApexState, request: Any, extras: Mapping[str, Any],
                  **own: Any) -> Self:
        """Validated params from the apex, the request's speed, extras' horizon and the
        task's ``own`` fields."""
        return cls(apex_q=apex.q, apex_dq=apex.dq, apex_source=apex.source,
                   apex_gait=apex.gait, speed=speed_of(request, 2.0),
                   horizon=extras.get("horizon", 1.0), **own).validate()

    def validate(self) -> Self:
        check_range("target_speed", self.speed, 0.0, 10.0, "m/s")
        check_range("horizon", self.horizon, 0.05, 5.0, "s")
        return self

    @property
    def apex(self) -> ApexState:
        return ApexState(BIPED_COORDINATES, self.apex_q, self.apex_dq, self.apex_source,
                         self.apex_gait)


class ApexTask:
    """What the apex-based tasks' classes share: the robot, the steady-state prerequisite
    and T from the params."""

    robot = "biped"
    ramp = ""  # the gait seed's ramp (optimize/seeding.GaitSeed): "in" from rest, "out" to it

    def prerequisites(self, request: Any) -> list:
        return apex_prerequisites(request)

    def heading_change(self, params: ApexTaskParams) -> float:
        """The heading change (rad) the task asks of psi: the gait seed turns by it."""
        return 0.0

    def gait_seed(self, params: ApexTaskParams, gait: Any | None = None) -> Any:
        """The gait seed's input (optimize/seeding.py, strategy ``gait``): the gait the apex
        came from, the task's heading change and ramp. ``gait`` is that Trajectory where
        the caller holds it in memory (a grid's prerequisite solved in the same run);
        otherwise it is read from the apex's gait file. None when there is neither (the
        seeding then says why)."""
        from traj_gen.optimize.seeding import GaitSeed

        if gait is None:
            if not params.apex_gait or not Path(params.apex_gait).expanduser().is_file():
                return None
            gait = load_trajectory(params.apex_gait)
        return GaitSeed(gait, self.heading_change(params),
                        params.apex_gait or "in memory (prerequisite)", ramp=self.ramp)

    def horizon(self, params: ApexTaskParams) -> float:
        return params.horizon
