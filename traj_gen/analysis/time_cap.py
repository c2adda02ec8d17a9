"""How the time cap (3.39) shaped a solved trajectory's duration.

The ladder keeps every stage's steps (``extras["stage_history__step"]``, nodes x stages), so
each stage's duration is their sum. The minimum-time (J_time) stages find the shortest
motion the relaxed problem allows; the torque stages (J_torque) then may last up to
``factor`` x T_max, T_max the previous stage's duration (or, with ``ladder.time_cap_from:
time_stage``, the last minimum-time stage's). A torque stage that ends at its cap wanted to
last longer: its duration was set by the cap, not by the torque optimum.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

CAP_FACTOR = 2.0  # (3.39): sum h <= 2 T_max
AT_CAP_RTOL = 2e-3  # a stage within 0.2 % of its cap ended at it (Ipopt's tol on the bound)


@dataclass(frozen=True)
class TimeCapUse:
    stage_durations: list[float]  # s, per stage
    objectives: list[str]  # per stage: initialize | time | torque
    min_time: float  # s, the last J_time stage's duration
    first_torque: float  # s, the first J_torque stage's duration
    first_torque_at_cap: bool  # it ended at CAP_FACTOR x min_time
    final: float  # s, the last stage's duration

    @property
    def stretch(self) -> float:
        """The final duration over the minimum-time stage's."""
        return self.final / self.min_time

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "stretch": self.stretch}


def stage_durations(traj: Any) -> list[float] | None:
    """Each stage's duration, s (the sum of its steps); None without a stage history."""
    steps = (traj.extras or {}).get("stage_history__step")
    return None if steps is None else [float(d) for d in np.asarray(steps).sum(axis=0)]


def time_cap_use(traj: Any, factor: float = CAP_FACTOR) -> TimeCapUse | None:
    """The stage durations of ``traj`` and the cap's part in them; None when the trajectory
    keeps no stage history or its ladder has no J_time stage followed by a J_torque one
    (a neighbour start enters at the last stage)."""
    durations = stage_durations(traj)
    names = [s.objective_name for s in traj.stages]
    if durations is None or len(durations) != len(names):
        return None
    time_stages = [k for k, n in enumerate(names) if n == "time"]
    torque_stages = [k for k, n in enumerate(names) if n == "torque"]
    if not time_stages or not torque_stages or torque_stages[0] != time_stages[-1] + 1:
        return None
    t_min, first = durations[time_stages[-1]], durations[torque_stages[0]]
    return TimeCapUse(durations, names, t_min, first,
                      first >= factor * t_min * (1 - AT_CAP_RTOL), durations[-1])
