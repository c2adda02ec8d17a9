"""Steady-state biped gait of thesis Section 5.1.1: one periodic period at average speed v.

Thesis conditions (node indices 0-based here):
    start at the apex at the origin (3.2.4): x0 = y0 = 0, z'0 = 0, z''[0, 1] = -g, facing +x
    (psi0 = 0, so the turn's psi[N] = psi_Turn of (6.2) is measured from 0);
    (5.1) q_end = q_start for every coordinate except x, dq_end = dq_start for all;
    (5.4) x_end >= v * t_end (average speed, not a start or end speed);
    Figure 5.2: contact allowed (not forced) for the left foot on nodes [N/6, 2N/6) and the
    right foot on [4N/6, 5N/6), lambda_z <= eps (N) elsewhere (contact_schedule.py);
    (5.2) the swing foot >= 5 cm above the ground (switch off with swing_height = 0, as for
    the walking gaits of Figure 5.4's right column).
Not in the thesis, off by default: ``extras.min_foot_impulse_share`` = s > 0 makes each foot
carry a vertical impulse of at least s * m g T inside its Figure 5.2 window
(optimize/impulse.py), because the thesis's conditions also admit a hop on one foot
(docs/tasks.md); the verifier checks it when it is on.
Defaults: T = 1.0 s; N = 100 (150 at 4 m/s) comes from the preset, not from here.
The apex state of this gait (its first sample) is what acceleration, deceleration and turn
start from or end in (traj_gen/tasks/apex.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyomo.environ as pe

from traj_gen.errors import InvalidRequest
from traj_gen.optimize.impulse import add_min_window_impulse
from traj_gen.tasks.apex import check_range, speed_of, task_extras
from traj_gen.tasks.contact_schedule import (
    MAX_FOOT_IMPULSE_SHARE,
    add_contact_schedule,
    add_swing_height,
    contact_windows,
    swing_nodes,
    window_floors,
)


@dataclass(frozen=True)
class SteadyStateParams:
    speed: float = 2.0  # m/s, v_avg of (5.4)
    horizon: float = 1.0  # s, T of (3.32)
    swing_height: float = 0.05  # m, (5.2); 0 switches it off
    x_max: float | None = None  # m, upper bound of x (None: the robot's, 2 m)
    # Share of m g T each foot must carry inside its window; 0 = off (the thesis). Keyed only
    # when set (planning.keys.request_key), so the problems solved before it keep their keys.
    min_foot_impulse_share: float = field(default=0.0, metadata={"key": "when_set"})

    def validate(self) -> SteadyStateParams:
        check_range("target_speed", self.speed, 0.0, 10.0, "m/s")
        check_range("horizon", self.horizon, 0.05, 5.0, "s")
        check_range("swing_height", self.swing_height, 0.0, 0.3, "m")
        if self.x_max is not None:
            check_range("x_max", self.x_max, 0.1, 50.0, "m")
        check_range("extras.min_foot_impulse_share", self.min_foot_impulse_share, 0.0,
                    MAX_FOOT_IMPULSE_SHARE, "(share of m*g*T per foot; 0 = off)")
        return self


_EXTRA_KEYS = ("horizon", "swing_height", "x_max", "min_foot_impulse_share")


class SteadyState:
    name = "steady-state"
    robot = "biped"
    Params = SteadyStateParams
    # What set_values poses again on a gait built for another speed (built_problems.py).
    value_fields = ("target_speed",)

    def params(self, request: Any) -> SteadyStateParams:
        extras = task_extras(request, self.name, _EXTRA_KEYS)
        if getattr(request, "turn_angle", 0.0) not in (0, 0.0):
            raise InvalidRequest("turn_angle", f"{self.name} does not turn; allowed: 0")
        return SteadyStateParams(speed=speed_of(request, SteadyStateParams.speed),
                                 **extras).validate()

    def horizon(self, params: SteadyStateParams) -> float:
        return params.horizon

    def prerequisites(self, request: Any) -> list:
        return []

    def apply(self, problem: Any, params: SteadyStateParams) -> None:
        g = problem.robot.g
        if params.x_max is not None:
            problem.set_bounds("x", problem.robot.bounds["x"][0], params.x_max)

        # Start at the apex at the origin, facing +x (3.2.4).
        problem.fix_start("x", 0.0)
        problem.fix_start("y", 0.0)
        problem.fix_start("psi", 0.0)
        problem.start_rate("z").fix(0.0)
        problem.add_constraint("apex_accel", problem.first_acceleration("z") == -g)

        # (5.1): one period of a periodic gait; x alone advances.
        coords = problem.robot.coordinates
        problem.add_constraint("periodic_q", index=[c for c in coords if c != "x"],
                               rule=lambda m, c: problem.end(c) == problem.start(c))
        problem.add_constraint("periodic_dq", index=list(coords),
                               rule=lambda m, c: problem.end_rate(c) == problem.start_rate(c))

        # (5.4): average speed >= v, with t_end = sum h = hM * sum hs; v a mutable Param
        # (set_values).
        m = problem.m
        t_end = problem.h_nominal * sum(m.hs[n] for n in m.N)
        m.task.speed_target = pe.Param(initialize=params.speed, mutable=True)
        problem.add_constraint("average_speed",
                               problem.end("x") >= m.task.speed_target * t_end)

        # Figure 5.2 and (5.2).
        add_contact_schedule(problem)
        if params.swing_height > 0:
            add_swing_height(problem, params.swing_height)
        if params.min_foot_impulse_share > 0:
            add_min_window_impulse(problem, window_floors(problem.N,
                                                          params.min_foot_impulse_share))

    def set_values(self, problem: Any, params: SteadyStateParams) -> None:
        """The average speed of (5.4), posed again on a gait built for another speed."""
        problem.m.task.speed_target.set_value(params.speed)

    def check(self, traj: Any, params: SteadyStateParams, body_weight: float,
              eps: float) -> dict[str, tuple[float, float]]:
        """Task constraints recomputed from the trajectory: {name: (violation, tol)}."""
        idx = {c: i for i, c in enumerate(traj.coordinates)}
        q0, qe, dq0, dqe = traj.q[0], traj.q[-1], traj.dq[0], traj.dq[-1]
        periodic = max(max(abs(qe[i] - q0[i]) for c, i in idx.items() if c != "x"),
                       float(np.max(np.abs(dqe - dq0))))
        start = max(abs(q0[idx["x"]]), abs(q0[idx["y"]]), abs(q0[idx["psi"]]),
                    abs(traj.dq[0, idx["z"]]))
        speed = max(params.speed * traj.duration - (qe[idx["x"]] - q0[idx["x"]]), 0.0)
        out = {"task_periodic": (float(periodic), 1e-6),
               "task_start": (float(start), 1e-6),
               "task_average_speed": (float(speed), 1e-6)}
        out.update(schedule_checks(traj, params.swing_height, eps))
        return out


def schedule_checks(traj: Any, swing_height: float, eps: float
                    ) -> dict[str, tuple[float, float]]:
    """Figure 5.2's flight bound (N) and (5.2)'s swing height (m), from the arrays."""
    windows = contact_windows(traj.n_nodes)
    flight = 0.0
    for foot, (first, last) in windows.items():
        f = traj.feet.index(foot)
        outside = np.ones(traj.n_nodes, dtype=bool)
        outside[first:last + 1] = False
        flight = max(flight, float(np.max(traj.grf[outside, f, 2], initial=0.0)) - eps)
    out = {"task_contact_schedule": (max(flight, 0.0), 1e-3 * eps + 1e-6)}
    if swing_height > 0:
        heights = foot_heights(traj)  # (M, nf)
        node = traj.sample_node
        worst = 0.0
        for foot, nodes in swing_nodes(traj.n_nodes).items():
            f = traj.feet.index(foot)
            samples = np.isin(node, list(nodes)) & (np.arange(len(node)) > 0)
            worst = max(worst, float(np.max(swing_height - heights[samples, f], initial=0.0)))
        out["task_swing_height"] = (worst, 1e-6)
    return out


def foot_heights(traj: Any) -> np.ndarray:
    """Foot heights (m) at every sample, (M, n_feet): Robot.foot_positions (the model layer's
    kinematics; tasks sit below analysis)."""
    from traj_gen.model import load_robot

    robot = load_robot(traj.robot)
    return np.array([robot.foot_positions(q)[:, 2] for q in traj.q])
