"""Independent verification of a Trajectory against the constraints it claims to satisfy.

Everything is recomputed from the Trajectory's arrays with the model layer's *numpy*
functions; nothing is read from the solver or from Pyomo. A solution that fails any check is
not returned as a success (planner.py).

Checks (units; tolerances from config/solver.yaml ``verify``, defaults below):
    dynamics       max |EOM residual| / BW at every collocation point   [BW, BW*m]
    collocation    (3.27)-(3.28) and the time grid (3.32) rebuilt from t [m, rad, m/s, rad/s]
    steps          0.1 hM <= h <= 2 hM                                  [s]
    contact        (sum_j rho[n+1, j]) lambda_z[n] <= eps                [N*m]
    foot_height    z_foot >= 0 at every sample                          [m]
    friction_cone  |lambda_t| <= mu lambda_z  (pyramid: |lx| + |ly|)     [BW]
    friction       the friction model's own products (times BW) <= eps  [N*m/s]
    motor          |tau/tau_max + omega/omega_max| <= 1 at colloc. pts  [-]
    bounds         q within bounds, (3.40) joint limits, |grf| <= 10 BW  [SI]
                   (q's bounds: the problem's, ``coordinate_bounds``, where a task overrode
                   the robot yaml's; a turn widens psi's to 90 deg past both headings)
                   (the robot's own rows, so the hip limit's reference is the robot yaml's;
                   a trajectory that records another ``hip_limit`` fails
                   ``hip_limit_reference``: it was solved under a different (3.40))
    min_foot_impulse  the problem's impulse floors (impulse.py), when it has any:
                   share - sum_W lambda_z h / (m g T) <= tol            [-]
Reported beside the checks, not one of them (``report["momentum_balance"]``):
    momentum_balance  per node, |change of linear momentum - impulse of the ground forces
                   and gravity| / (BW hM), hM = the mean step, against ``momentum`` [-]
It measures the mesh, not whether the posed problem was solved: the dynamics hold at the
collocation points, and the motion between them carries the momentum only to quadrature
accuracy. Verified solutions have 1-4 on the tests' meshes (N = 8-24) and <= 0.05 at the
thesis's N = 100, where a turn above the limit took its momentum from the quadrature
(docs/results: the committed full-size trajectories must be within it).
Products are compared with ``eps * (1 + compl_rtol) + compl_atol`` (the solver's own
tolerance means a product can exceed eps by ~1e-6 relative).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from traj_gen.optimize.collocation import H_MAX, H_MIN, RADAU_A, RADAU_C
from traj_gen.optimize.friction import get_friction_model
from traj_gen.optimize.impulse import ImpulseFloor, floor_violation
from traj_gen.trajectory import COLLOCATION_POINTS, Trajectory

if TYPE_CHECKING:
    from traj_gen.model.robot import Robot

GRF_BOUND_BW = 10.0


@dataclass(frozen=True)
class VerifyTolerances:
    dynamics: float = 1e-4  # BW (or BW*m) per EOM row
    collocation: float = 1e-5  # SI per state
    time: float = 1e-9  # s
    compl_rtol: float = 1e-3
    compl_atol: float = 1e-5  # N*m(/s): a 1e-8 m gap error times 10 BW
    cone: float = 1e-5  # BW
    direction: float = 1e-4  # BW*m/s (cone: friction opposite the slip)
    foot_height: float = 1e-6  # m
    # The momentum balance's limit (reported, not a check: module docstring). Biped N = 100,
    # right 90 deg seed 2 (rejected, bench/results): 0.78, its impulse 4 % short of its
    # momentum change; left 30 seed 2: 0.27; every other full-size run <= 0.05.
    momentum: float = 0.1  # BW * hM per node
    motor: float = 1e-6  # dimensionless
    bounds: float = 1e-6  # SI
    impulse: float = 1e-6  # share of m g T (the solver's 1e-6 row tolerance / N is below it)

    @classmethod
    def from_dict(cls, data: dict[str, float] | None) -> VerifyTolerances:
        return cls(**{k: float(v) for k, v in (data or {}).items()})


def _check(report: dict, name: str, value: float, tol: float, **info: Any) -> None:
    value = float(value) if np.isfinite(value) else float("inf")
    report["checks"][name] = {"max": value, "tol": float(tol), "passed": bool(value <= tol),
                              **info}


def failure_summary(report: dict[str, Any]) -> str:
    """The failed checks with their worst values against their tolerances, for messages:
    "bounds 3.2e-05 > 1e-06"."""
    return ", ".join(f"{name} {report['checks'][name]['max']:.2g} > "
                     f"{report['checks'][name]['tol']:.2g}" for name in report["failed"])


def verify_trajectory(traj: Trajectory, robot: Robot, *, friction: str, mu: float, eps: float,
                      horizon: float | None = None,
                      tolerances: VerifyTolerances | None = None,
                      impulse_floors: Sequence[ImpulseFloor] = (),
                      coordinate_bounds: Mapping[str, Sequence[float]] | None = None,
                      ) -> dict[str, Any]:
    """Return {"passed": bool, "eps": eps, "checks": {name: {max, tol, passed}}}.

    ``coordinate_bounds``: coordinate -> (lower, upper), SI, as the problem set them
    (Problem.coordinate_bounds; a saved trajectory records them in its request); a
    coordinate not in it, or None, is checked against the robot's bounds.

    ``impulse_floors``: the minimum window impulses the problem imposed (Problem.impulse_floors);
    none, no check.
    """
    tol = tolerances or VerifyTolerances()
    fns = robot.functions("numpy")
    bw = robot.total_mass * robot.g
    N = traj.n_nodes
    K = COLLOCATION_POINTS
    nf = len(traj.feet)
    report: dict[str, Any] = {"eps": float(eps), "friction": friction, "mu": float(mu),
                              "checks": {}}
    node = traj.sample_node
    grf_bw = traj.grf / bw

    # --- dynamics at every collocation point (samples 1..M-1)
    worst = 0.0
    for k in range(1, len(traj.t)):
        n = node[k]
        res = np.asarray(fns.eom(traj.q[k], traj.dq[k], traj.ddq[k], traj.tau[n],
                                 traj.grf[n].reshape(-1)), dtype=float)
        worst = max(worst, float(np.max(np.abs(res))) / bw)
    _check(report, "dynamics", worst, tol.dynamics, units="BW")
    balance = momentum_balance(traj, robot)
    if balance is not None:
        worst_balance = float(np.max(np.abs(balance)))
        report["momentum_balance"] = {
            "max": worst_balance, "limit": float(tol.momentum),
            "within": bool(worst_balance <= tol.momentum), "units": "BW*hM",
            "worst_node": int(np.argmax(np.abs(balance).max(axis=1)))}

    # --- collocation (3.27)-(3.28) and time grid (3.32)
    h = np.diff(traj.node_times)
    starts = traj.node_start_samples
    q0, dq0 = traj.q[starts[:-1]], traj.dq[starts[:-1]]
    qc = traj.q[1:].reshape(N, K, -1)
    dqc = traj.dq[1:].reshape(N, K, -1)
    ddqc = traj.ddq[1:].reshape(N, K, -1)
    # RADAU_A[k, j] multiplies the value at point k in the equation of point j (3.31).
    q_pred = q0[:, None, :] + h[:, None, None] * np.einsum("kj,nki->nji", RADAU_A, dqc)
    dq_pred = dq0[:, None, :] + h[:, None, None] * np.einsum("kj,nki->nji", RADAU_A, ddqc)
    coll = max(float(np.max(np.abs(q_pred - qc))), float(np.max(np.abs(dq_pred - dqc))))
    _check(report, "collocation", coll, tol.collocation)
    t_pred = traj.node_times[:-1, None] + h[:, None] * RADAU_C[None, :]
    _check(report, "time_grid", float(np.max(np.abs(t_pred - traj.t[1:].reshape(N, K)))),
           tol.time, units="s")
    if horizon:
        hm = horizon / N
        step_viol = max(float(np.max(H_MIN * hm - h)), float(np.max(h - H_MAX * hm)), 0.0)
        _check(report, "steps", step_viol, tol.time, units="s")

    # --- foot kinematics at every sample
    pos = np.array([np.asarray(fns.foot_positions(qk), dtype=float) for qk in traj.q])
    vel = np.array([np.asarray(fns.foot_velocities(qk, dqk), dtype=float)
                    for qk, dqk in zip(traj.q, traj.dq, strict=False)])
    z = pos[:, 2::3]  # (M, nf)
    _check(report, "foot_height", float(np.max(-z, initial=0.0)), tol.foot_height, units="m")
    gaps = np.maximum(z[1:], 0.0).reshape(N, K, nf).sum(axis=1)  # (N, nf), (3.36)
    paired = np.vstack([gaps[1:], gaps[-1:]])  # node n pairs with n+1 (last: itself)
    limit = eps * (1 + tol.compl_rtol) + tol.compl_atol
    contact = paired * traj.grf[..., 2]
    _check(report, "contact_complementarity", float(np.max(contact)), limit, units="N*m",
           worst_node=int(np.argmax(contact.max(axis=1))))

    v_xy = np.stack([vel[1:, 0::3], vel[1:, 1::3]], axis=-1)  # (M-1, nf, 2)
    v_sum = v_xy.reshape(N, K, nf, 2).sum(axis=1)
    lt = np.hypot(grf_bw[..., 0], grf_bw[..., 1])
    cone = lt - mu * grf_bw[..., 2]
    _check(report, "friction_cone", float(np.max(cone, initial=0.0)), tol.cone, units="BW")
    model = get_friction_model(friction)
    fr = {k: (bw * v if k.endswith("product") else v)
          for k, v in model.check(v_sum, grf_bw, mu).items()}  # products in N*m/s
    factor = getattr(model, "product_factor", 1.0)
    _check(report, "friction_complementarity", float(np.max(fr["friction_product"])),
           factor * limit,
           units="N*m/s",
           worst_node=int(np.argmax(fr["friction_product"].max(axis=1))))
    if "friction_direction" in fr:
        _check(report, "friction_direction", float(np.max(fr["friction_direction"])),
               tol.direction, units="m/s*BW")
    if "slip_product" in fr:
        _check(report, "slip_complementarity", float(np.max(fr["slip_product"])), limit,
               units="N*m/s")
    if "pyramid_violation" in fr:
        _check(report, "friction_pyramid", float(np.max(fr["pyramid_violation"])), tol.cone,
               units="BW")

    # --- motor model at collocation points: torque of the node, speed at the point
    S = robot.joint_relative_rates_matrix
    omega = traj.dq[1:] @ S.T  # (M-1, nj)
    tau_pts = traj.tau[node[1:]]
    motor = np.abs(tau_pts / robot.motor.stall_torque
                   + omega / robot.motor.no_load_speed) - 1.0
    _check(report, "motor", float(np.max(motor, initial=0.0)), tol.motor)

    # --- bounds: coordinates, joint limits (3.40), GRF and torque boxes
    box = {**robot.bounds, **(coordinate_bounds or {})}
    lo = np.array([box[c][0] for c in traj.coordinates])
    hi = np.array([box[c][1] for c in traj.coordinates])
    qv = max(float(np.max(lo - traj.q)), float(np.max(traj.q - hi)), 0.0)
    jl = 0.0
    for _, row, low, up in robot.joint_limits:
        val = traj.q @ row
        jl = max(jl, float(np.max(low - val)), float(np.max(val - up)))
    gb = max(float(np.max(np.abs(grf_bw))) - GRF_BOUND_BW, float(np.max(-grf_bw[..., 2])),
             float(np.max(np.abs(traj.tau))) / robot.motor.stall_torque - 1.0, 0.0)
    _check(report, "bounds", max(qv, jl, gb), tol.bounds)
    if impulse_floors:
        _check(report, "min_foot_impulse", floor_violation(traj, bw, impulse_floors),
               tol.impulse, units="share of m*g*T",
               floors=[[f.foot, f.first, f.last, f.share] for f in impulse_floors])
    solved_with = (traj.request or {}).get("hip_limit")
    report["hip_limit"] = robot.hip_limit
    if solved_with is not None and solved_with != robot.hip_limit:
        _check(report, "hip_limit_reference", 1.0, 0.0, units="1 = mismatch",
               solved_with=solved_with, robot=robot.hip_limit)

    report["passed"] = all(c["passed"] for c in report["checks"].values())
    report["failed"] = [k for k, c in report["checks"].items() if not c["passed"]]
    report["n_feet"] = nf
    return report


def momentum_balance(traj: Trajectory, robot: Robot) -> np.ndarray | None:
    """Per node (N, 3): the change of the robot's linear momentum over the node minus the
    impulse of its ground forces and gravity, in BW times the mean step. The linear momentum
    is M(q) dq's rows of the base's x, y, z (every link hangs off the base's position, so
    those rows of dT/d(dq) sum m_i v_i). None for a robot without x, y, z coordinates."""
    if not {"x", "y", "z"} <= set(traj.coordinates):
        return None
    rows = [traj.coordinates.index(c) for c in ("x", "y", "z")]
    starts = traj.node_start_samples  # node n runs from sample starts[n] to starts[n + 1]
    p = np.array([(robot.mass_matrix(traj.q[k]) @ traj.dq[k])[rows] for k in starts])
    h = np.diff(traj.node_times)
    weight = robot.total_mass * robot.g
    impulse = traj.grf.sum(axis=1) * h[:, None]
    impulse[:, 2] -= weight * h
    return (np.diff(p, axis=0) - impulse) / (weight * float(np.mean(h)))


def format_report(report: dict[str, Any]) -> str:
    """Human-readable table of a verification report."""
    lines = [f"verification (eps = {report['eps']:g}, {report['friction']}, mu = "
             f"{report['mu']:g}): {'PASSED' if report['passed'] else 'FAILED'}"]
    for name, c in report["checks"].items():
        mark = "ok  " if c["passed"] else "FAIL"
        unit = c.get("units", "")
        lines.append(f"  {mark} {name:<26s} max {c['max']:10.3e}  tol {c['tol']:9.2e} {unit}")
    balance = report.get("momentum_balance")
    if balance is not None:  # a measure of the mesh, not a check (module docstring)
        mark = "info" if balance["within"] else "HIGH"
        lines.append(f"  {mark} {'momentum_balance':<26s} max {balance['max']:10.3e}  limit "
                     f"{balance['limit']:7.2e} {balance['units']} (node "
                     f"{balance['worst_node']})")
    return "\n".join(lines)
