"""The monopod hop of thesis Section 4.2, with the requirement that makes it a real hop.

Thesis conditions (node indices 0-based here):
    start at the apex of a hop at the origin (3.2.4): x0 = y0 = 0, z'0 = 0, z''[0, 1] = -g;
    heading psi0 = 45 deg off x and initial velocity along it (4.11): x'0 = y'0 (in general
    -sin(psi0) x'0 + cos(psi0) y'0 = 0);
    pose periodic except x, y (4.12): q_end = q_start for z, phi, theta, psi and the leg;
    contact forced on the window of nodes [20, 30] of N = 50 (lambda_z >= 1 BW), lambda_z <= eps
    (N) on every other node (flight).
Added requirement (docs/formulation.md, "The hop requirement"):
    apex clearance: the foot starts at least ``apex_clearance`` (m) above the ground. The
    start is an apex, so the robot must fall >= sqrt(2 c / g) s before touching down and, with
    the pose periodic, climb back to the same height: a real flight phase on both sides of
    the stance. Without it minimum time collapses the task to a ~50 ms bounce (every step
    at its lower bound).
    The initial speed along the heading is ``speed`` (m/s, the request's target_speed): the
    hop travels 45 deg off-axis, which is what loads the friction model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from traj_gen.errors import InvalidRequest


@dataclass(frozen=True)
class MonopodHopParams:
    horizon: float = 0.5  # s, T of (3.32)
    heading_deg: float = 45.0  # deg, psi0 and the direction of the initial velocity
    speed: float | None = 1.0  # m/s along the heading at t = 0; None: free (only 4.11)
    apex_clearance: float = 0.0  # m, optional foot height at the start
    contact_window: tuple[float, float] = (0.4, 0.6)  # fractions of N: nodes [20, 30] of 50
    contact_force_bw: float = 1.0  # BW, lambda_z lower bound inside the window
    distance: float = 0.0  # m, optional minimum travel along the heading (0 = none)
    flight_time: float = 0.12  # s, each flight phase lasts >= this (the hop requirement)
    hard_flight: bool = True  # lambda_z = 0 on flight nodes (False: lambda_z <= eps, thesis)

    def validate(self) -> MonopodHopParams:
        _range("horizon", self.horizon, 0.05, 5.0, "s")
        _range("heading_deg", self.heading_deg, -90.0, 90.0, "deg")
        if self.speed is not None:
            _range("target_speed", self.speed, 0.0, 10.0, "m/s")
        _range("apex_clearance", self.apex_clearance, 0.0, 1.0, "m")
        _range("contact_force_bw", self.contact_force_bw, 0.0, 10.0, "BW")
        _range("distance", self.distance, 0.0, 4.0, "m")
        _range("flight_time", self.flight_time, 0.0, 2.0, "s")
        a, b = self.contact_window
        if not (0.0 < a < b < 1.0):
            raise InvalidRequest("contact_window", f"allowed: fractions 0 < start < end < 1, got "
                                 f"{a, b}")
        return self

    def window(self, n_nodes: int) -> tuple[int, int]:
        """First and last contact node (inclusive), 0-based."""
        a, b = self.contact_window
        first, last = round(a * n_nodes), round(b * n_nodes)
        return max(first, 1), min(last, n_nodes - 2)


def _range(name: str, value: Any, lo: float, hi: float, unit: str) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not lo <= value <= hi:
        raise InvalidRequest(name, f"allowed range {lo:g}..{hi:g} {unit}, got {value!r}")


_EXTRA_KEYS = ("horizon", "heading_deg", "apex_clearance", "contact_window",
               "contact_force_bw", "distance", "speed", "flight_time", "hard_flight")


class MonopodHop:
    name = "monopod-hop"
    robot = "monopod"
    Params = MonopodHopParams
    # The parameters a mirror image negates (planning/neighbours.py): its heading.
    mirror_odd = ("heading_deg",)

    def params(self, request: Any) -> MonopodHopParams:
        extras = dict(getattr(request, "extras", {}) or {})
        unknown = sorted(set(extras) - set(_EXTRA_KEYS))
        if unknown:
            raise InvalidRequest(f"extras.{unknown[0]}", f"unknown monopod-hop parameter; "
                                 f"allowed: {list(_EXTRA_KEYS)}")
        if getattr(request, "robot", self.robot) != self.robot:
            raise InvalidRequest("robot", f"monopod-hop needs robot 'monopod', got "
                                 f"{request.robot!r}")
        if getattr(request, "turn_angle", 0.0) not in (0, 0.0):
            raise InvalidRequest("turn_angle", "monopod-hop does not turn; allowed: 0")
        if "contact_window" in extras:
            extras["contact_window"] = tuple(float(x) for x in extras["contact_window"])
        speed = getattr(request, "target_speed", None)
        if speed is not None:
            extras["speed"] = speed
        return MonopodHopParams(**extras).validate()

    def horizon(self, params: MonopodHopParams) -> float:
        return params.horizon

    def apply(self, problem: Any, params: MonopodHopParams) -> None:
        m = problem.m
        psi0 = math.radians(params.heading_deg)
        c, s = math.cos(psi0), math.sin(psi0)
        g = problem.robot.g

        # Start at the apex, at the origin, heading psi0 (3.2.4, 4.2).
        problem.fix_start("x", 0.0)
        problem.fix_start("y", 0.0)
        problem.fix_start("psi", psi0)
        problem.start_rate("z").fix(0.0)
        problem.add_constraint("apex_accel", problem.first_acceleration("z") == -g)
        vx, vy = problem.start_rate("x"), problem.start_rate("y")
        if params.speed is None:
            problem.add_constraint("heading_velocity", -s * vx + c * vy == 0.0)  # (4.11)
        else:
            vx.fix(params.speed * c)
            vy.fix(params.speed * s)

        # (4.12): pose periodic except x, y.
        periodic = [name for name in problem.robot.coordinates if name not in ("x", "y")]
        problem.add_constraint("periodic", index=periodic,
                               rule=lambda m, name: problem.end(name) == problem.start(name))

        # Forced contact window / flight elsewhere (Section 4.2).
        first, last = params.window(problem.N)
        feet = range(problem.n_feet)
        keys = [(n, f) for n in range(problem.N) for f in feet]
        problem.add_constraint(
            "contact_window", index=[k for k in keys if first <= k[0] <= last],
            rule=lambda m, n, f: problem.grf_z(n, f) >= params.contact_force_bw)
        flight = [k for k in keys if not first <= k[0] <= last]
        if params.hard_flight:
            for n, f in flight:
                problem.grf_z(n, f).setub(0.0)
        else:
            problem.add_constraint(
                "flight", index=flight,
                rule=lambda m, n, f: m.compl_scale * problem.grf_z(n, f) <= m.eps)
        if params.flight_time > 0:
            hm = problem.h_nominal
            problem.add_constraint("flight_time_1", hm * sum(m.hs[n] for n in range(first))
                                   >= params.flight_time)
            problem.add_constraint("flight_time_2", hm * sum(m.hs[n] for n in
                                                             range(last + 1, problem.N))
                                   >= params.flight_time)

        # The hop requirement: the foot starts apex_clearance above the ground.
        problem.add_constraint("apex_clearance", index=list(feet),
                               rule=lambda m, f: problem.start_position(f)[2]
                               >= params.apex_clearance)
        if params.distance > 0:
            problem.add_constraint("distance", c * problem.end("x") + s * problem.end("y")
                                   >= params.distance)

    def check(self, traj: Any, params: MonopodHopParams, body_weight: float,
              eps: float) -> dict[str, tuple[float, float]]:
        """Task constraints recomputed from the trajectory: {name: (violation, tol)}."""
        idx = {c: i for i, c in enumerate(traj.coordinates)}
        q0, qe = traj.q[0], traj.q[-1]
        periodic = max(abs(qe[i] - q0[i]) for c, i in idx.items() if c not in ("x", "y"))
        psi0 = math.radians(params.heading_deg)
        start = max(abs(q0[idx["x"]]), abs(q0[idx["y"]]), abs(q0[idx["psi"]] - psi0),
                    abs(traj.dq[0, idx["z"]]))
        first, last = params.window(traj.n_nodes)
        lz = traj.grf[..., 2] / body_weight
        lz_n = traj.grf[..., 2]
        inside = np.zeros(len(lz), dtype=bool)
        inside[first:last + 1] = True
        window = float(max(np.max(params.contact_force_bw - lz[inside]), 0.0))
        flight = float(max(np.max(lz_n[~inside] - eps), 0.0))  # N
        return {"task_periodic": (float(periodic), 1e-6),
                "task_start": (float(start), 1e-6),
                "task_contact_window": (window, 1e-6),
                "task_flight": (flight, 1e-3 * eps + 1e-6)}
