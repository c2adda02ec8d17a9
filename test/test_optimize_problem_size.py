"""Problem-size counts of a tiny monopod hop against a hand count, per constraint family."""

from __future__ import annotations

import pyomo.environ as pe
import pytest

from traj_gen.optimize.problem_size import problem_size
from traj_gen.planning.built_problems import build_problem
from traj_gen.request import PlanRequest
from traj_gen.tasks.monopod_hop import MonopodHopParams

N = 6


@pytest.fixture(scope="module")
def robot():
    from traj_gen.model import load_robot

    return load_robot("monopod")


def hand_count(friction: str, n: int, nq: int, nj: int, nf: int, n_limits: int) -> dict:
    """Derived family by family from the formulation (docs/formulation.md, Problem size)."""
    first, last = MonopodHopParams().window(n)
    window = last - first + 1
    fr_vars, fr_eq, fr_compl = {"cone": (4, 5, 1), "pyramid": (10, 7, 5)}[friction]
    variables = (
        3 * 3 * n * nq        # q, dq, ddq at the collocation points
        + 3 * n               # tt
        + 2 * n * nq          # q0, dq0
        + (n - 1)             # tt0 (tt0[0] = 0 is fixed)
        + n                   # hs
        + n * nj              # tau
        + 3 * n * nf          # grf
        + 3 * n * nf          # foot heights rho
        + fr_vars * n * nf    # friction slacks
        - 6                   # task: x0, y0, psi0 (equal bounds), x'0, y'0, z'0 (fixed)
        - (n - window) * nf   # task: lambda_z = 0 on flight nodes (equal bounds)
    )
    equalities = (
        2 * 3 * n * nq        # (3.27), (3.28)
        + 3 * n               # time grid (3.32)
        + 2 * (n - 1) * nq    # (3.29), (3.30)
        + (n - 1)             # tt0 continuity
        + 3 * n * nq          # dynamics (3.21)
        + 3 * n * nf          # rho = z_foot
        + fr_eq * n * nf      # friction model
        + 1                   # task: z''[0, 1] = -g
        + (nq - 2)            # task: periodic pose except x, y (4.12)
    )
    compl = n * nf + fr_compl * n * nf
    inequalities = (
        nf                    # foot height >= 0 at t = 0
        + compl               # every complementarity is one inequality
        + 3 * n * nj          # motor model at the collocation points
        + 3 * n * n_limits + n_limits  # (3.40) at the collocation points and t = 0
        + 1                   # time cap (3.39)
        + window * nf         # task: contact window (>= BW); flight is a bound
        + 2                   # task: minimum flight time of both flight phases
        + nf                  # task: apex clearance
    )
    assert window > 0
    return {"variables": variables, "equality_constraints": equalities,
            "inequality_constraints": inequalities, "complementarities": compl}


@pytest.mark.parametrize("friction", ["cone", "pyramid"])
def test_problem_size_matches_hand_count(robot, friction):
    req = PlanRequest(friction=friction, nodes=N, backend="casadi")
    problem, _, _ = build_problem(req, robot)
    size = problem_size(problem.m)
    expected = hand_count(friction, N, problem.nq, problem.n_joints, problem.n_feet,
                          len(problem.robot.joint_limits))
    got = {k: size[k] for k in ("variables", "equality_constraints", "inequality_constraints")}
    got["complementarities"] = len(problem.complementarity_constraints())
    assert got == expected


def test_one_nlp_structure_for_every_stage(robot):
    """eps, weights and the time cap are mutable Params: changing them keeps the structure."""
    from traj_gen.optimize.backends.base import ModelIndex

    problem, _, _ = build_problem(PlanRequest(nodes=N), robot)
    idx = ModelIndex.build(problem.m)
    problem.set_stage(1e-3, 0.0, 1.0, 0.7)
    assert idx.matches(problem.m)
    assert pe.value(problem.m.eps) == pytest.approx(1e-3)
