"""PlanRequest: what a caller asks the planner for (the CLI and the ROS layer build one).

``PlanRequest.validate`` checks the request's own fields; the task's name and parameters are
the task registry's to check (``traj_gen.tasks.validate_request`` does both)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from traj_gen.errors import InvalidRequest

FRICTION_NAMES = ("cone", "pyramid")


@dataclass
class PlanRequest:
    robot: str = "monopod"
    task: str = "monopod-hop"
    target_speed: float | None = None  # m/s; None = the task's default
    turn_angle: float = 0.0  # deg
    friction: str = "cone"
    mu: float = 0.2
    nodes: int = 50
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2, 3, 4])
    max_seed_attempts: int = 5
    final_eps: float = 1e-4
    time_limit: float = 0.0  # s, 0 = none
    backend: str = "auto"
    extras: dict[str, Any] = field(default_factory=dict)  # task-specific parameters

    def validate(self) -> PlanRequest:
        """Raise InvalidRequest(field, allowed range) for the first bad field of the request's
        own; the task name and its parameters are checked by ``tasks.validate_request``."""
        if not isinstance(self.robot, str) or not self.robot:
            raise InvalidRequest("robot", "a robot name, e.g. 'monopod'")
        if not isinstance(self.task, str) or not self.task:
            raise InvalidRequest("task", "a task name, e.g. 'monopod-hop'")
        if self.target_speed is not None and not (
                _finite(self.target_speed) and 0.0 <= self.target_speed <= 10.0):
            raise InvalidRequest("target_speed", f"allowed range 0..10 m/s, got "
                                 f"{self.target_speed}")
        if not (_finite(self.turn_angle) and -180.0 <= self.turn_angle <= 180.0):
            raise InvalidRequest("turn_angle", f"allowed range -180..180 deg, got "
                                 f"{self.turn_angle}")
        if self.friction not in FRICTION_NAMES:
            raise InvalidRequest("friction", f"allowed: {list(FRICTION_NAMES)}, got "
                                 f"{self.friction!r}")
        if not (_finite(self.mu) and 0.0 < self.mu <= 5.0):
            raise InvalidRequest("mu", f"allowed range (0, 5], got {self.mu}")
        if not isinstance(self.nodes, int) or not 4 <= self.nodes <= 400:
            raise InvalidRequest("nodes", f"allowed range 4..400 (integer), got {self.nodes}")
        if not self.seeds or not all(isinstance(s, int) and s >= 0 for s in self.seeds):
            raise InvalidRequest("seeds", f"allowed: a non-empty list of integers >= 0, got "
                                 f"{self.seeds}")
        if not isinstance(self.max_seed_attempts, int) or not 1 <= self.max_seed_attempts <= 1000:
            raise InvalidRequest("max_seed_attempts", f"allowed range 1..1000, got "
                                 f"{self.max_seed_attempts}")
        if not (_finite(self.final_eps) and 1e-8 <= self.final_eps <= 1e3):
            raise InvalidRequest("final_eps", f"allowed range 1e-8..1e3, got {self.final_eps}")
        if not (_finite(self.time_limit) and self.time_limit >= 0.0):
            raise InvalidRequest("time_limit", f"allowed range >= 0 s (0 = none), got "
                                 f"{self.time_limit}")
        if not isinstance(self.backend, str):
            raise InvalidRequest("backend", "a backend name: auto, casadi, pounce, ipopt")
        if not isinstance(self.extras, dict):
            raise InvalidRequest("extras", "a mapping of task parameters")
        return self

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlanRequest:
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidRequest(unknown[0], f"unknown request field; allowed: {sorted(known)}")
        return cls(**data)


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
