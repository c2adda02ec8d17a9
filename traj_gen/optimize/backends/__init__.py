"""Solver backends for the epsilon ladder: one interface, several ways to run Ipopt.

Names: ``"casadi"`` (embedded default, Ipopt + MUMPS inside the casadi wheel), ``"pounce"``
(POUNCE via Pyomo's SolverFactory), ``"ipopt"`` (an ``ipopt`` executable via Pyomo's
SolverFactory, when one is on PATH) and ``"auto"`` (``"ipopt"`` if the executable exists,
else ``"casadi"``). Pure Python, no ROS.

Typical use by the ladder::

    backend = get_backend("auto")
    backend.prepare(model)                       # once: build the NLP
    warm = None
    for eps in ladder:
        model.eps.set_value(eps)                 # mutable Params only: no rebuild
        res = backend.solve(model, SolveOptions(warm_start_multipliers=warm is not None),
                            warm)
        if not res.success: ...
        warm = res.warm
"""

from __future__ import annotations

from importlib.util import find_spec

from traj_gen.errors import InvalidRequest
from traj_gen.optimize.backends.base import (
    STATUSES,
    Backend,
    ModelIndex,
    SolveOptions,
    SolveResult,
    WarmStart,
)

BACKEND_NAMES = ("auto", "casadi", "pounce", "ipopt")


def _casadi_installed() -> bool:
    return find_spec("casadi") is not None


def _pounce_installed() -> bool:
    if find_spec("pyomo_pounce") is None:
        return False
    from traj_gen.optimize.backends.solverfactory_backend import SolverFactoryBackend

    return SolverFactoryBackend("pounce").available()


def _ipopt_installed() -> bool:
    from traj_gen.optimize.backends.solverfactory_backend import ipopt_executable_available

    return ipopt_executable_available()


def available_backends() -> list[str]:
    """Names of the backends that can run here (``"auto"`` included when any can)."""
    found = [name for name, ok in (("casadi", _casadi_installed), ("pounce", _pounce_installed),
                                   ("ipopt", _ipopt_installed)) if ok()]
    return ["auto", *found] if found else []


def get_backend(name: str = "auto") -> Backend:
    """A fresh backend instance by name; raises InvalidRequest for an unknown or missing one."""
    key = (name or "").strip().lower()
    if key == "auto":
        key = "ipopt" if _ipopt_installed() else "casadi"
    if key == "casadi" and _casadi_installed():
        from traj_gen.optimize.backends.casadi_backend import CasadiBackend

        return CasadiBackend()
    if key in ("pounce", "ipopt"):
        from traj_gen.optimize.backends.solverfactory_backend import SolverFactoryBackend

        backend = SolverFactoryBackend(key)
        if backend.available():
            return backend
    avail = ", ".join(available_backends()) or "none"
    what = "unknown" if key not in BACKEND_NAMES else "unavailable"
    raise InvalidRequest("backend", f"{what} backend {name!r}; available: {avail}")


__all__ = [
    "BACKEND_NAMES",
    "STATUSES",
    "Backend",
    "ModelIndex",
    "SolveOptions",
    "SolveResult",
    "WarmStart",
    "available_backends",
    "get_backend",
]
