"""Actuator limits: the linear speed-torque motor model (3.38) and joint-angle limits (3.40).

Motor model, per actuated joint k, at every collocation point (n, j)
    -1 <= tau[n, k] / tau_max + omega[n, j, k] / omega_max <= 1
    i.e. -tau_max - (tau_max/omega_max) omega <= tau <= tau_max - (tau_max/omega_max) omega,
    tau_max [N m] stall torque, omega_max [rad/s] no-load speed, omega = S dq the joint's
    relative rate [rad/s]. The torque is constant over a node (zero-order hold).
    Approximates a DC motor at its voltage limit (linear torque-speed line, no current limit,
    no gearbox losses, no regeneration limit). The thesis states it "at the nodes"; it is
    checked here at all three collocation points (the torque holds over the whole node), which
    is stricter. It does not hold between collocation points.

Joint-angle limits (3.40), at every collocation point and at the first sample
    lower <= row . q <= upper   [rad], rows from the model layer (Robot.joint_limits): the
    relative flexion angles, except the hips' absolute pitch with ``hip_limit: absolute`` in
    the robot yaml (the thesis's (3.40) as printed; docs/model.md, "The hip limit"). The
    verifier checks the same rows.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pyomo.environ as pe

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem


def add_motor_model(problem: Problem) -> None:
    m = problem.m
    S = problem.robot.joint_relative_rates_matrix  # (n_joints, nq)
    inv_w = 1.0 / problem.omega_max

    def rule(m, n, j, k):
        omega = sum(float(S[k, i]) * m.dq[n, j, i] for i in m.Q if S[k, i] != 0.0)
        return pe.inequality(-1.0, m.taus[n, k] + inv_w * omega, 1.0)

    m.motor = pe.Constraint(m.N, m.J, m.K, rule=rule)


def add_joint_limits(problem: Problem) -> None:
    m = problem.m
    limits = problem.robot.joint_limits  # [(name, row (nq,), lower, upper)]
    m.L = pe.RangeSet(0, len(limits) - 1)

    def expr(qvars, l_idx):
        _, row, lo, hi = limits[l_idx]
        body = sum(float(row[i]) * qvars[i] for i in range(len(qvars)) if row[i] != 0.0)
        return pe.inequality(float(lo), body, float(hi))

    m.joint_limits = pe.Constraint(
        m.N, m.J, m.L, rule=lambda m, n, j, l_idx: expr(problem.q_at(n, j), l_idx))
    m.joint_limits_start = pe.Constraint(
        m.L, rule=lambda m, l_idx: expr([m.q0[0, i] for i in m.Q], l_idx))
