"""The optimization core: robot + task -> Pyomo MPCC -> epsilon ladder -> verified Trajectory.

Public API: ``Problem`` / ``ProblemSpec`` (problem.py),
``get_friction_model`` (friction.py), ``run_ladder`` / ``LadderConfig`` / ``schedule``
(ladder.py), ``verify_trajectory`` (verify.py). Pure Python, no ROS. Submodules are imported
lazily so that ``import traj_gen.optimize.backends`` stays light.
"""

from __future__ import annotations

from typing import Any

_EXPORTS = {
    "Problem": "traj_gen.optimize.problem",
    "ProblemSpec": "traj_gen.optimize.problem",
    "get_friction_model": "traj_gen.optimize.friction",
    "LadderConfig": "traj_gen.optimize.ladder",
    "run_ladder": "traj_gen.optimize.ladder",
    "schedule": "traj_gen.optimize.ladder",
    "verify_trajectory": "traj_gen.optimize.verify",
    "format_report": "traj_gen.optimize.verify",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(name)
