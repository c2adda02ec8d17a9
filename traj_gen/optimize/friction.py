"""Friction models, interchangeable by name: ``cone`` (thesis 4.7-4.10) and ``pyramid`` (4.3-4.6).

Both pair the GRF of node n with the tangential foot velocity of the same node, summed over
its three collocation points (3.36):  V[n] = sum_j v_xy(q[n, j], dq[n, j])  [m/s].
GRFs are in body weights (BW); every friction product is multiplied by BW (m.compl_scale) so
that it has the thesis's units, N*m/s, when compared with eps.

Interface (FrictionModel): ``add(problem)`` adds variables/constraints; ``seed(problem, V)``
sets its slack variables consistently with seeded states; ``extras(problem)`` returns its
per-node slacks in SI for the epsilon analysis; ``check(V, grf_bw, mu)`` recomputes, from
trajectory arrays only, the products the verifier compares with eps; ``counts(N, nf)`` is
the hand count of what ``add`` creates (tested against the built model).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pyomo.environ as pe

from traj_gen.errors import InvalidRequest
from traj_gen.optimize.seeding import set_within_bounds

if TYPE_CHECKING:
    from traj_gen.optimize.problem import Problem

SLACK_BOUND = 1000.0  # 3.2.7


def node_velocity_sums(problem: Problem, n: int, f: int) -> tuple:
    """(Vx, Vy) of foot f on node n: tangential foot velocity summed over j (Pyomo exprs)."""
    vx = sum(problem.foot_velocity(n, j, f)[0] for j in problem.m.J)
    vy = sum(problem.foot_velocity(n, j, f)[1] for j in problem.m.J)
    return vx, vy


FORCE_ACTIVE = 1e-3  # BW: a tangential force above this has a direction worth keeping


def node_forces(problem: Problem) -> Iterator[tuple[int, int, tuple[float, float, float]]]:
    """(n, f, (lambda_x, lambda_y, lambda_z)) of every node and foot at the current point, BW."""
    m = problem.m
    for n in m.N:
        for f in m.F:
            yield n, f, tuple(m.grf[n, f, a].value or 0.0 for a in range(3))


class FrictionModel(Protocol):
    name: str

    def add(self, problem: Problem) -> None: ...

    def seed(self, problem: Problem, v_sum: np.ndarray) -> None: ...

    def write_forces(self, problem: Problem) -> None:
        """Set the friction force variables from the GRFs (``m.grf``) and this problem's
        mu (a start from a solved trajectory, trajectory_start.py)."""
        ...

    def reseed_slip(self, problem: Problem, v_sum: np.ndarray) -> None:
        """Set the slip variables from the foot velocities, keeping the force variables
        (an interpolated start, coarse_start.py)."""
        ...

    def extras(self, problem: Problem) -> dict[str, np.ndarray]: ...

    def check(self, v_sum: np.ndarray, grf_bw: np.ndarray, mu: float) -> dict[str, np.ndarray]:
        ...

    def counts(self, n_nodes: int, n_feet: int) -> dict[str, int]: ...


class ConeFriction:
    """The thesis's cone (4.7)-(4.10): friction opposite the slip velocity, on the true cone.

    Variables per node and foot: lt = |lambda_t| [BW] >= 0, sv = |V| [m/s] >= 0 (slip speed,
    summed over the node's collocation points), th = Theta [rad] (friction direction from x),
    fs = mu lambda_z - lt [BW] >= 0 (the cone's slack).
    Enforces
        lambda_x = lt cos(th),  lambda_y = lt sin(th)          (4.9), (4.10)
        V_x = -sv cos(th),      V_y = -sv sin(th)              (4.7): V opposes lambda_t
        fs = mu lambda_z - lt >= 0                             Coulomb (4.2)
        BW * sv * fs <= eps  [N*m/s]                           (4.8), relaxed
    Smoothness: the magnitudes are variables and the direction an angle, so there is no
    sqrt(|v|^2) (singular at 0) and no atan2; lt >= 0 and sv >= 0 make the polar form unique
    up to 2 pi (th is bounded to [-2 pi, 2 pi]). When sv = lt = 0 the angle is free (a flat
    direction Ipopt regularises).
    Approximates: maximum dissipation with the direction taken from the node-summed velocity;
    within a node the foot's velocity direction may rotate. Holds for isotropic friction on
    the plane z = 0 only.
    """

    name = "cone"
    product_factor = 1.0  # check() recomputes exactly the solver's product

    def add(self, problem: Problem) -> None:
        m = problem.m
        m.fr_lt = pe.Var(m.N, m.F, bounds=(0.0, SLACK_BOUND), initialize=0.01)  # BW
        m.fr_sv = pe.Var(m.N, m.F, bounds=(0.0, SLACK_BOUND), initialize=0.01)  # m/s
        m.fr_th = pe.Var(m.N, m.F, bounds=(-2 * math.pi, 2 * math.pi), initialize=0.01)  # rad
        m.fr_fs = pe.Var(m.N, m.F, bounds=(0.0, SLACK_BOUND), initialize=0.01)  # BW
        v = {(n, f): node_velocity_sums(problem, n, f) for n in m.N for f in m.F}
        m.cone_fx = pe.Constraint(m.N, m.F, rule=lambda m, n, f: m.grf[n, f, 0]
                                  == m.fr_lt[n, f] * pe.cos(m.fr_th[n, f]))
        m.cone_fy = pe.Constraint(m.N, m.F, rule=lambda m, n, f: m.grf[n, f, 1]
                                  == m.fr_lt[n, f] * pe.sin(m.fr_th[n, f]))
        m.cone_vx = pe.Constraint(m.N, m.F, rule=lambda m, n, f: v[n, f][0]
                                  + m.fr_sv[n, f] * pe.cos(m.fr_th[n, f]) == 0.0)
        m.cone_vy = pe.Constraint(m.N, m.F, rule=lambda m, n, f: v[n, f][1]
                                  + m.fr_sv[n, f] * pe.sin(m.fr_th[n, f]) == 0.0)
        m.cone_slack = pe.Constraint(m.N, m.F, rule=lambda m, n, f: m.fr_fs[n, f]
                                     == m.mu * m.grf[n, f, 2] - m.fr_lt[n, f])
        m.compl_friction = pe.Constraint(
            m.N, m.F, rule=lambda m, n, f: m.compl_scale * m.fr_sv[n, f] * m.fr_fs[n, f]
            <= m.eps)

    def seed(self, problem: Problem, v_sum: np.ndarray) -> None:
        m = problem.m
        for n in m.N:
            for f in m.F:
                vx, vy = v_sum[n, f]
                set_within_bounds(m.fr_sv[n, f], min(math.hypot(vx, vy), SLACK_BOUND))
                # numpy-side, never in the NLP
                set_within_bounds(m.fr_th[n, f], math.atan2(-vy, -vx))
                lz = m.grf[n, f, 2].value
                set_within_bounds(m.fr_lt[n, f], 0.5 * problem.spec.mu * lz)
                set_within_bounds(m.fr_fs[n, f], 0.5 * problem.spec.mu * lz)

    def write_forces(self, problem: Problem) -> None:
        # lt and th are the polar form of the tangential GRF; the slack is recomputed with
        # this problem's mu (a start from another surface's solution).
        m = problem.m
        for n, f, (lx, ly, lz) in node_forces(problem):
            lt = math.hypot(lx, ly)
            set_within_bounds(m.fr_lt[n, f], lt)
            if lt > FORCE_ACTIVE:
                set_within_bounds(m.fr_th[n, f], math.atan2(ly, lx))
            set_within_bounds(m.fr_fs[n, f], problem.spec.mu * lz - lt)

    def reseed_slip(self, problem: Problem, v_sum: np.ndarray) -> None:
        # Where friction acts, its direction (th) stays and the slip speed is the velocity's
        # component against it; where it does not, th is free and follows the velocity.
        m = problem.m
        for n in m.N:
            for f in m.F:
                vx, vy = v_sum[n, f]
                th = m.fr_th[n, f].value
                if (m.fr_lt[n, f].value or 0.0) > FORCE_ACTIVE and th is not None:
                    speed = max(0.0, -(vx * math.cos(th) + vy * math.sin(th)))
                else:
                    speed = math.hypot(vx, vy)
                    set_within_bounds(m.fr_th[n, f], math.atan2(-vy, -vx))
                set_within_bounds(m.fr_sv[n, f], min(speed, SLACK_BOUND))

    def extras(self, problem: Problem) -> dict[str, np.ndarray]:
        bw = problem.bw
        return {
            "lambda_t": bw * problem.values(problem.m.fr_lt),  # N
            "slip_speed": problem.values(problem.m.fr_sv),  # m/s, summed over the node
            "friction_slack": bw * problem.values(problem.m.fr_fs),  # N
            "friction_angle": problem.values(problem.m.fr_th),  # rad
        }

    def check(self, v_sum: np.ndarray, grf_bw: np.ndarray, mu: float) -> dict[str, np.ndarray]:
        lt = np.hypot(grf_bw[..., 0], grf_bw[..., 1])
        speed = np.hypot(v_sum[..., 0], v_sum[..., 1])
        slack = mu * grf_bw[..., 2] - lt
        # lambda_t |V| + |lambda_t| V = 0 exactly when friction opposes the slip.
        direction = np.hypot(grf_bw[..., 0] * speed + lt * v_sum[..., 0],
                             grf_bw[..., 1] * speed + lt * v_sum[..., 1])
        return {"friction_product": speed * np.maximum(slack, 0.0),
                "friction_direction": direction}

    def counts(self, n_nodes: int, n_feet: int) -> dict[str, int]:
        k = n_nodes * n_feet
        return {"variables": 4 * k, "equalities": 5 * k, "inequalities": k,
                "complementarities": k}


# Edge directions of the 4-sided pyramid, D = [x+, x-, y+, y-] (4.3).
PYRAMID_D = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


class PyramidFriction:
    """The 4-sided friction pyramid (4.3)-(4.6), edges along the world x and y axes.

    Variables per node and foot: beta_d [BW] >= 0 (friction along edge d, d = x+, x-, y+, y-),
    gamma [m/s] >= 0 (slip speed), ds_d = gamma + D_d . V [m/s] >= 0 (slip-direction slacks,
    the thesis's gamma +- psi with psi = V), fs = mu lambda_z - sum_d beta_d [BW] >= 0.
    Enforces
        lambda_x = beta_x+ - beta_x-,  lambda_y = beta_y+ - beta_y-        (4.4)
        fs = mu lambda_z - sum beta >= 0,  BW fs gamma <= eps               (4.5)
        ds_d = gamma + D_d . V >= 0,   BW ds_d beta_d <= eps           (4.6)
    Approximates the cone by its inscribed L1 ball |lambda_x| + |lambda_y| <= mu lambda_z: exact
    for slip along x or y, 1/sqrt(2) of the cone at 45 deg (Fig. 4.3). gamma >= max(|Vx|,|Vy|).
    All constraints are polynomial (bilinear), so smooth everywhere.
    """

    name = "pyramid"
    # check() rebuilds the products from lambda alone (minimal edge forces, gamma = |V|_inf).
    # The slip products are then <= the solver's; the friction product
    # |V|_inf (mu lz - |lx| - |ly|) = |V|_inf (fs + 2 min(b_x+, b_x-) + 2 min(b_y+, b_y-)) and
    # (4.6) bound 2 gamma min(b+, b-) by 2 eps per axis, so it is <= 5 eps.
    product_factor = 5.0

    def add(self, problem: Problem) -> None:
        m = problem.m
        m.D4 = pe.RangeSet(0, 3)
        m.fr_beta = pe.Var(m.N, m.F, m.D4, bounds=(0.0, SLACK_BOUND), initialize=0.01)  # BW
        m.fr_gamma = pe.Var(m.N, m.F, bounds=(0.0, SLACK_BOUND), initialize=0.01)  # m/s
        m.fr_ds = pe.Var(m.N, m.F, m.D4, bounds=(0.0, SLACK_BOUND), initialize=0.01)  # m/s
        m.fr_fs = pe.Var(m.N, m.F, bounds=(0.0, SLACK_BOUND), initialize=0.01)  # BW
        v = {(n, f): node_velocity_sums(problem, n, f) for n in m.N for f in m.F}
        m.pyr_fx = pe.Constraint(m.N, m.F, rule=lambda m, n, f: m.grf[n, f, 0]
                                 == m.fr_beta[n, f, 0] - m.fr_beta[n, f, 1])
        m.pyr_fy = pe.Constraint(m.N, m.F, rule=lambda m, n, f: m.grf[n, f, 1]
                                 == m.fr_beta[n, f, 2] - m.fr_beta[n, f, 3])
        m.pyr_slack = pe.Constraint(m.N, m.F, rule=lambda m, n, f: m.fr_fs[n, f]
                                    == m.mu * m.grf[n, f, 2] - sum(m.fr_beta[n, f, d]
                                                                 for d in m.D4))

        def direction(m, n, f, d):
            dx, dy = PYRAMID_D[d]
            return m.fr_ds[n, f, d] == m.fr_gamma[n, f] + dx * v[n, f][0] + dy * v[n, f][1]

        m.pyr_dir = pe.Constraint(m.N, m.F, m.D4, rule=direction)
        m.compl_friction = pe.Constraint(
            m.N, m.F, rule=lambda m, n, f: m.compl_scale * m.fr_fs[n, f] * m.fr_gamma[n, f]
            <= m.eps)
        m.compl_slip = pe.Constraint(
            m.N, m.F, m.D4, rule=lambda m, n, f, d: m.compl_scale * m.fr_ds[n, f, d]
            * m.fr_beta[n, f, d] <= m.eps)

    def seed(self, problem: Problem, v_sum: np.ndarray) -> None:
        m = problem.m
        for n in m.N:
            for f in m.F:
                vel = v_sum[n, f]
                gamma = float(np.max(np.abs(vel)))
                set_within_bounds(m.fr_gamma[n, f], min(gamma, SLACK_BOUND))
                for d in m.D4:
                    set_within_bounds(m.fr_ds[n, f, d],
                                      min(gamma + float(PYRAMID_D[d] @ vel), SLACK_BOUND))

    def write_forces(self, problem: Problem) -> None:
        m = problem.m
        for n, f, (lx, ly, lz) in node_forces(problem):
            beta = (max(lx, 0.0), max(-lx, 0.0), max(ly, 0.0), max(-ly, 0.0))
            for d in m.D4:
                set_within_bounds(m.fr_beta[n, f, d], beta[d])
            set_within_bounds(m.fr_fs[n, f], problem.spec.mu * lz - sum(beta))

    def reseed_slip(self, problem: Problem, v_sum: np.ndarray) -> None:
        self.seed(problem, v_sum)  # its seed sets only gamma and the direction slacks

    def extras(self, problem: Problem) -> dict[str, np.ndarray]:
        bw = problem.bw
        grf = problem.values(problem.m.grf)
        return {
            "lambda_t": bw * np.hypot(grf[..., 0], grf[..., 1]),  # N
            "slip_speed": problem.values(problem.m.fr_gamma),  # m/s (>= max |V_x|, |V_y|)
            "friction_slack": bw * problem.values(problem.m.fr_fs),  # N
            "pyramid_beta": bw * problem.values(problem.m.fr_beta),  # N, (N, nf, 4)
            "pyramid_direction_slack": problem.values(problem.m.fr_ds),  # m/s, (N, nf, 4)
        }

    def check(self, v_sum: np.ndarray, grf_bw: np.ndarray, mu: float) -> dict[str, np.ndarray]:
        # The smallest edge forces that give lambda (one of each +/- pair zero), and the
        # smallest gamma the direction slacks allow: products the solver's bound from above
        # up to a factor (docs/formulation.md, verification).
        gamma = np.max(np.abs(v_sum), axis=-1)
        lx, ly = grf_bw[..., 0], grf_bw[..., 1]
        beta = np.stack([np.maximum(lx, 0), np.maximum(-lx, 0),
                         np.maximum(ly, 0), np.maximum(-ly, 0)], axis=-1)
        ds = gamma[..., None] + v_sum @ PYRAMID_D.T
        slack = mu * grf_bw[..., 2] - np.abs(lx) - np.abs(ly)
        return {"friction_product": gamma * np.maximum(slack, 0.0),
                "slip_product": np.max(ds * beta, axis=-1),
                "pyramid_violation": np.maximum(-slack, 0.0)}

    def counts(self, n_nodes: int, n_feet: int) -> dict[str, int]:
        k = n_nodes * n_feet
        return {"variables": 10 * k, "equalities": 7 * k, "inequalities": 5 * k,
                "complementarities": 5 * k}


FRICTION_MODELS: dict[str, type] = {"cone": ConeFriction, "pyramid": PyramidFriction}


def get_friction_model(name: str) -> FrictionModel:
    try:
        return FRICTION_MODELS[name]()
    except KeyError:
        raise InvalidRequest("friction", f"unknown model '{name}'; allowed: "
                             f"{sorted(FRICTION_MODELS)}") from None
