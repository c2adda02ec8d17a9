"""Pyomo values -> Trajectory (SI units, the sampling convention of traj_gen.trajectory)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from traj_gen.optimize.contact import gap_node
from traj_gen.trajectory import StageStats, Trajectory

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem

CONTACT_FORCE_BW = 1e-2  # a node is "in contact" when lambda_z exceeds this (BW)
SLIP_SPEED = 1e-3  # m/s: "slipping" when in contact and the mean foot speed exceeds this


def _samples(node_first: np.ndarray, colloc: np.ndarray) -> np.ndarray:
    """Stack [first sample, node 0 points 1..3, node 1 points 1..3, ...]."""
    rest = colloc.reshape((-1, *colloc.shape[2:]))
    return np.concatenate([node_first[None, ...], rest], axis=0)


def extract_trajectory(problem: Problem, task_name: str, request: dict[str, Any],
                       stages: list[StageStats], problem_size: dict[str, int]) -> Trajectory:
    m = problem.m
    vals = problem.values
    q_c, dq_c, ddq_c = vals(m.q), vals(m.dq), vals(m.ddq)  # (N, 3, nq)
    tt = vals(m.tt)  # (N, 3)
    tt0 = vals(m.tt0)  # (N,)
    q = _samples(vals(m.q0)[0], q_c)
    dq = _samples(vals(m.dq0)[0], dq_c)
    ddq = _samples(ddq_c[0, 0], ddq_c)
    t = _samples(np.asarray(tt0[0]), tt)
    node_times = np.concatenate([tt0, [tt[-1, -1]]])
    tau = problem.tau_max * vals(m.taus)
    grf_bw = vals(m.grf)  # (N, nf, 3)
    grf = problem.bw * grf_bw

    extras = node_extras(problem)
    in_contact = grf_bw[..., 2] > CONTACT_FORCE_BW
    mean_speed = extras["foot_speed_mean"]
    slipping = in_contact & (mean_speed > SLIP_SPEED)
    return Trajectory(
        robot=problem.robot.name, task=task_name,
        coordinates=problem.robot.coordinates, joints=problem.robot.joints,
        feet=problem.robot.feet, t=t, q=q, dq=dq, ddq=ddq, node_times=node_times,
        tau=tau, grf=grf, in_contact=in_contact, slipping=slipping, request=dict(request),
        stages=list(stages), problem_size=dict(problem_size), extras=extras,
    )


def node_extras(problem: Problem) -> dict[str, np.ndarray]:
    """Per-node slack variables for the epsilon analysis (SI units, arrays (N, n_feet))."""
    m = problem.m
    rho = problem.values(m.rho)  # (N, 3, nf)
    fns = problem.robot.functions("numpy")
    q_c, dq_c = problem.values(m.q), problem.values(m.dq)
    nf = problem.n_feet
    speed = np.zeros((problem.N, 3, nf))
    for n in range(problem.N):
        for j in range(3):
            v = np.asarray(fns.foot_velocities(q_c[n, j], dq_c[n, j]), dtype=float)
            speed[n, j] = np.hypot(v[0::3], v[1::3])
    gaps = rho.sum(axis=1)  # (N, nf): the summed gap of each node (3.36)
    paired = np.stack([gaps[gap_node(problem, n)] for n in range(problem.N)])
    out = {
        "foot_height": gaps,  # m, sum over the node's collocation points
        "contact_gap": paired,  # m, the gap paired with lambda_z[n] in (3.37)
        "foot_speed_mean": speed.mean(axis=1),  # m/s, tangential
        "step": problem.h_nominal * problem.values(m.hs),  # s, (N,)
    }
    out.update(problem.friction.extras(problem))
    return out


STAGE_HISTORY_PREFIX = "stage_history__"


def stage_history(snapshots: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Per-stage snapshots of node_extras stacked node-major: key -> (N, n_stages, ...).

    Node-major so that the first axis stays the node axis of every extras array (stitching
    concatenates extras along it). Stage k of the history is stage k of ``Trajectory.stages``.
    """
    if not snapshots:
        return {}
    return {f"{STAGE_HISTORY_PREFIX}{key}": np.stack([s[key] for s in snapshots], axis=1)
            for key in snapshots[0]}
