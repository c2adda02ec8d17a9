"""The Trajectory: the one currency passed between the core, the ROS layer and the files.

Sampling convention (one source of truth, used by every layer):

* A solution has N nodes (finite elements). Node n spans [node_times[n], node_times[n+1]].
* States are sampled at M = 1 + 3N instants: the start of node 0, then the three Radau
  collocation points of every node (the third of node n is the start of node n+1).
  ``sample_node[k]`` says which node sample k belongs to (sample 0 belongs to node 0).
* Torques and ground reaction forces are piecewise constant: one value per node.
* ``ddq[0]`` is the acceleration of node 0's first collocation point (accelerations are
  only defined at collocation points; the start sample borrows the nearest one).

Units: SI throughout (s, m, rad, N, N m). Forces are in the world frame.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

COLLOCATION_POINTS = 3


@dataclass
class StageStats:
    """What one epsilon-relaxation stage did."""

    index: int
    eps: float
    objective_name: str
    status: str  # "solved", "acceptable", "max_iter", "infeasible", "error", "time_limit"
    success: bool
    iterations: int
    wall_time: float  # s
    objective: float
    constraint_violation: float
    backend: str = ""
    solves: int = 1  # 2 when the warm-multiplier solve failed and the cold fallback ran
    # Summed over the stage's solves; None when the backend cannot tell (eval_time), when
    # timing statistics were off (linear_algebra_time). s.
    eval_time: float | None = None
    solver_time: float | None = None
    linear_algebra_time: float | None = None
    # Why the warm-multiplier solve was dropped for the cold one ("" when it was not).
    fallback_reason: str = ""
    # The solver's own return status of the stage's last solve (Ipopt's names, e.g.
    # Restoration_Failed; POUNCE's exit line), which ``status`` maps onto a few kinds:
    # "error" alone does not say what stopped the solver. "" where the backend does not tell.
    solver_status: str = ""
    # Where the iterations went (optimize/iteration_profile.py: ms per iteration, mu,
    # regularization, factorizations, step sizes); {} when the backend kept no trace.
    profile: dict[str, float] = field(default_factory=dict)


@dataclass
class SolverPoint:
    """The solver's whole point at a solution: every variable's value, in the model's own
    order, and the multipliers where the solver handed them out (the backends' convention,
    optimize/backends/base.py), with a fingerprint of the model's layout. A problem of the
    same layout (the same robot, task, friction model and N: a neighbour) starts from it
    exactly (optimize/trajectory_start.py). Kept in memory with the trajectory and in the
    library beside its file, not in the trajectory's own files: it is the solver's, not the
    robot's."""

    layout: str
    values: np.ndarray
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    # The mirror map (model/mirror.py) through which these values, a solution of the mirror
    # image's problem, are written; None: they are written as they are. Not saved.
    mirror: Any = field(default=None, compare=False)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        arrays = {"values": self.values}
        if self.lam_x is not None and self.lam_g is not None:
            arrays.update(lam_x=self.lam_x, lam_g=self.lam_g)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as f:
            np.savez_compressed(f, layout=np.array(self.layout), **arrays)
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> SolverPoint:
        with np.load(Path(path), allow_pickle=False) as data:
            lam = (data["lam_x"], data["lam_g"]) if "lam_x" in data else (None, None)
            return cls(str(data["layout"]), data["values"], *lam)


@dataclass
class Trajectory:
    robot: str
    task: str
    coordinates: tuple[str, ...]
    joints: tuple[str, ...]
    feet: tuple[str, ...]
    t: np.ndarray  # (M,) s
    q: np.ndarray  # (M, nq)
    dq: np.ndarray  # (M, nq)
    ddq: np.ndarray  # (M, nq)
    node_times: np.ndarray  # (N+1,) s
    tau: np.ndarray  # (N, n_joints) N m
    grf: np.ndarray  # (N, n_feet, 3) N, world frame
    in_contact: np.ndarray  # (N, n_feet) bool
    slipping: np.ndarray  # (N, n_feet) bool
    request: dict[str, Any] = field(default_factory=dict)
    stages: list[StageStats] = field(default_factory=list)
    problem_size: dict[str, int] = field(default_factory=dict)
    verification: dict[str, Any] = field(default_factory=dict)
    extras: dict[str, np.ndarray] = field(default_factory=dict)  # e.g. slack variables per node
    # The file this trajectory was last loaded from or saved to ("": none); not stored in it.
    source_path: str = field(default="", compare=False)
    # The solver's point it was extracted from, where the planner kept it: not stored in the
    # trajectory's files (the library keeps it beside them).
    point: SolverPoint | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        n_nodes = self.tau.shape[0]
        m = 1 + COLLOCATION_POINTS * n_nodes
        expected = {
            "t": (m,),
            "q": (m, len(self.coordinates)),
            "dq": (m, len(self.coordinates)),
            "ddq": (m, len(self.coordinates)),
            "node_times": (n_nodes + 1,),
            "tau": (n_nodes, len(self.joints)),
            "grf": (n_nodes, len(self.feet), 3),
            "in_contact": (n_nodes, len(self.feet)),
            "slipping": (n_nodes, len(self.feet)),
        }
        for name, shape in expected.items():
            actual = np.shape(getattr(self, name))
            if actual != shape:
                raise ValueError(f"Trajectory.{name} has shape {actual}, expected {shape}")

    @property
    def n_nodes(self) -> int:
        return int(self.tau.shape[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def sample_node(self) -> np.ndarray:
        """Node index of every sample (sample 0 belongs to node 0)."""
        return np.concatenate([[0], np.repeat(np.arange(self.n_nodes), COLLOCATION_POINTS)])

    @property
    def node_start_samples(self) -> np.ndarray:
        """Sample index of the start of every node, plus the final sample."""
        return np.arange(0, 1 + COLLOCATION_POINTS * self.n_nodes, COLLOCATION_POINTS)

    def coordinate(self, name: str) -> np.ndarray:
        return self.q[:, self.coordinates.index(name)]

    @property
    def success(self) -> bool:
        return bool(self.stages) and all(s.success for s in self.stages) and bool(
            self.verification.get("passed", False)
        )

    # ----- persistence (npz: arrays as arrays, metadata as one JSON string) -----

    _ARRAYS = ("t", "q", "dq", "ddq", "node_times", "tau", "grf", "in_contact", "slipping")

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        meta = {
            "robot": self.robot,
            "task": self.task,
            "coordinates": list(self.coordinates),
            "joints": list(self.joints),
            "feet": list(self.feet),
            "request": self.request,
            "stages": [asdict(s) for s in self.stages],
            "problem_size": self.problem_size,
            "verification": self.verification,
            "extras": sorted(self.extras),
        }
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        arrays.update({f"extra__{k}": v for k, v in self.extras.items()})
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as f:
            np.savez_compressed(f, meta=np.array(json.dumps(meta, default=_json_default)), **arrays)
        tmp.replace(path)
        self.source_path = str(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {name: data[name] for name in cls._ARRAYS}
            extras = {k: data[f"extra__{k}"] for k in meta["extras"]}
        return cls(
            robot=meta["robot"],
            task=meta["task"],
            coordinates=tuple(meta["coordinates"]),
            joints=tuple(meta["joints"]),
            feet=tuple(meta["feet"]),
            request=meta["request"],
            stages=[StageStats(**s) for s in meta["stages"]],
            problem_size=meta["problem_size"],
            verification=meta["verification"],
            extras=extras,
            source_path=str(path),
            **arrays,
        )


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store {type(value).__name__} in trajectory metadata")
