"""The collocation problem: one Pyomo model built from a robot, N, T and a friction model.

Everything that changes between the stages of an epsilon ladder is a *mutable* Param
(``eps``, the objective weights ``w_time`` / ``w_torque`` and the time cap of (3.39)), so the
NLP structure is the same for every stage and a backend prepares it once per ladder.

Scaling (why the variables are not all SI):
    * GRFs are in body weights (BW = total mass * g): ``grf`` in [-10, 10] x [0, 10] BW;
    * torques are in stall torques: ``taus = tau / tau_max`` in [-1, 1];
    * steps are in units of hM: ``hs = h / hM`` in [0.1, 2];
    * the EOM rows (3.21) are divided by BW, so a residual of 1 means "one body weight"
      (translational rows) or "one body weight times one metre" (rotational rows).
    Complementarity constraints multiply the BW-scaled product by BW (``m.compl_scale``), so
    eps keeps the thesis's units: N*m (contact), N*m/s (friction), N (flight bound).

A task adds boundary conditions and task constraints through the accessors below
(``start``, ``end``, ``add_constraint``...), never by touching the solver loop.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pyomo.environ as pe

from traj_gen.errors import InvalidRequest
from traj_gen.optimize.collocation import COLLOCATION_POINTS, add_collocation
from traj_gen.optimize.contact import add_hard_contact
from traj_gen.optimize.costs import add_costs
from traj_gen.optimize.friction import FrictionModel, get_friction_model
from traj_gen.optimize.motor import add_joint_limits, add_motor_model

if TYPE_CHECKING:
    from traj_gen.model.robot import Robot
    from traj_gen.optimize.impulse import ImpulseFloor

GRF_BOUND_BW = 10.0  # 3.2.7: |lambda| < 10 m g
SLACK_BOUND = 1000.0  # 3.2.7: complementarity slacks in (0, 1000)
EPS_INACTIVE = 1e3  # first stage's eps


@dataclass(frozen=True)
class ProblemSpec:
    """What fixes the NLP structure. ``horizon`` is T (s): the estimate of the duration."""

    nodes: int = 50
    horizon: float = 0.5  # s
    friction: str = "cone"
    mu: float = 0.2  # dimensionless
    velocity_bound: float | None = None  # |dq| bound (SI) or None: unbounded as in the thesis

    def validate(self) -> None:
        if not 4 <= self.nodes <= 400:
            raise InvalidRequest("nodes", f"allowed range 4..400, got {self.nodes}")
        if not 0.01 <= self.horizon <= 20.0:
            raise InvalidRequest("horizon", f"allowed range 0.01..20 s, got {self.horizon}")
        if not 0.0 < self.mu <= 5.0:
            raise InvalidRequest("mu", f"allowed range (0, 5], got {self.mu}")


class Problem:
    """The Pyomo model plus the index bookkeeping tasks and the ladder need.

    Attributes: ``m`` (ConcreteModel), ``robot`` (the model's Robot), ``spec``, ``friction``
    (FrictionModel), ``N``, ``nq``, ``bw`` (N), ``tau_max`` (N m), ``omega_max`` (rad/s).
    """

    def __init__(self, robot: Robot, spec: ProblemSpec) -> None:
        spec.validate()
        self.spec = spec
        self.robot = robot
        self.friction: FrictionModel = get_friction_model(spec.friction)
        self.N = spec.nodes
        self.nq = len(self.robot.coordinates)
        self.n_joints = len(self.robot.joints)
        self.n_feet = len(self.robot.feet)
        self.bw = robot.total_mass * robot.g
        self.tau_max = robot.motor.stall_torque
        self.omega_max = robot.motor.no_load_speed
        self.h_nominal = spec.horizon / spec.nodes
        self._fns = self.robot.functions("pyomo")
        self._foot_pos_cache: dict[tuple[int, int], list] = {}
        self._foot_vel_cache: dict[tuple[int, int], list] = {}
        # Minimum window impulses a task imposed (impulse.py); the verifier checks the same.
        self.impulse_floors: tuple[ImpulseFloor, ...] = ()
        # Every coordinate's bounds as set last (the robot's, or a task's override): the
        # verifier checks these, not the robot yaml's (a turn widens psi's).
        self.coordinate_bounds: dict[str, tuple[float, float]] = {}
        self._build()

    # ----- construction -------------------------------------------------------------------

    def _build(self) -> None:
        m = pe.ConcreteModel(name=f"{self.robot.name}_{self.spec.friction}_N{self.N}")
        self.m = m
        add_collocation(m, self.nq, self.N, self.h_nominal)
        self._add_bounds()

        # Ladder knobs: mutable, so every stage shares one NLP structure.
        m.eps = pe.Param(initialize=EPS_INACTIVE, mutable=True)  # N*m, N*m/s (thesis units)
        # Products of BW-scaled forces are multiplied by BW so that eps keeps the thesis's
        # SI meaning (N*m for contact, N*m/s for friction, N for the flight bound).
        m.compl_scale = pe.Param(initialize=self.bw)  # N per BW
        m.w_time = pe.Param(initialize=0.0, mutable=True)
        m.w_torque = pe.Param(initialize=0.0, mutable=True)
        m.time_cap = pe.Param(initialize=1e6, mutable=True)  # s, (3.39); huge = inactive
        # Mutable too, so that a built problem serves a request on another surface
        # (planning/built_problems.py).
        m.mu = pe.Param(initialize=self.spec.mu, mutable=True)

        m.F = pe.RangeSet(0, self.n_feet - 1)
        m.K = pe.RangeSet(0, self.n_joints - 1)
        m.A3 = pe.RangeSet(0, 2)
        m.taus = pe.Var(m.N, m.K, bounds=(-1.0, 1.0), initialize=0.01)

        def grf_bounds(m, n, f, a):
            return (0.0, GRF_BOUND_BW) if a == 2 else (-GRF_BOUND_BW, GRF_BOUND_BW)

        m.grf = pe.Var(m.N, m.F, m.A3, bounds=grf_bounds, initialize=0.01)  # BW

        self._add_dynamics()
        add_hard_contact(self)
        self.friction.add(self)
        add_motor_model(self)
        add_joint_limits(self)
        add_costs(self)
        m.task = pe.Block()  # tasks put their constraints here

    def _add_bounds(self) -> None:
        m = self.m
        for name in self.robot.coordinates:
            self.set_bounds(name, *self.robot.bounds[name])
        vb = self.spec.velocity_bound
        if vb is not None:
            for v in list(m.dq.values()) + list(m.dq0.values()):
                v.setlb(-vb)
                v.setub(vb)

    def _add_dynamics(self) -> None:
        """(3.21) at every collocation point, divided by BW.

        Enforces M ddq + C dq + G = B tau + sum_f A_f^T lambda_f with tau and lambda constant
        over the node (zero-order hold, 3.2.5 "Motor Model"). Units of a residual row: BW
        (translations) or BW*m (rotations). Does not hold between collocation points.
        """
        m = self.m
        eom = self._fns.eom
        inv_bw = 1.0 / self.bw
        rows = []
        for n in m.N:
            tau = [self.tau_max * m.taus[n, k] for k in m.K]
            grf = [self.bw * m.grf[n, f, a] for f in m.F for a in m.A3]
            for j in m.J:
                res = eom(self.q_at(n, j), self.dq_at(n, j), self.ddq_at(n, j), tau, grf)
                rows.extend(((n, j, i), r) for i, r in enumerate(res))
        body = dict(rows)
        m.dynamics = pe.Constraint(m.N, m.J, m.Q, rule=lambda m, n, j, i: inv_bw * body[n, j, i]
                                   == 0.0)

    # ----- accessors for constraint families and tasks -----------------------------------

    def ci(self, name: str) -> int:
        """Index of a coordinate by name (raises InvalidRequest for unknown names)."""
        try:
            return self.robot.coordinates.index(name)
        except ValueError:
            raise InvalidRequest("coordinate", f"unknown '{name}'; allowed: "
                                 f"{list(self.robot.coordinates)}") from None

    def q_at(self, n: int, j: int) -> list:
        return [self.m.q[n, j, i] for i in self.m.Q]

    def dq_at(self, n: int, j: int) -> list:
        return [self.m.dq[n, j, i] for i in self.m.Q]

    def ddq_at(self, n: int, j: int) -> list:
        return [self.m.ddq[n, j, i] for i in self.m.Q]

    def foot_position(self, n: int, j: int, f: int) -> list:
        """World position (m) of foot f at collocation point (n, j), as Pyomo expressions."""
        key = (n, j)
        if key not in self._foot_pos_cache:
            self._foot_pos_cache[key] = list(self._fns.foot_positions(self.q_at(n, j)))
        return self._foot_pos_cache[key][3 * f: 3 * f + 3]

    def foot_velocity(self, n: int, j: int, f: int) -> list:
        """World velocity (m/s) of foot f at collocation point (n, j)."""
        key = (n, j)
        if key not in self._foot_vel_cache:
            self._foot_vel_cache[key] = list(
                self._fns.foot_velocities(self.q_at(n, j), self.dq_at(n, j)))
        return self._foot_vel_cache[key][3 * f: 3 * f + 3]

    def start_position(self, f: int) -> list:
        """World position (m) of foot f at t = 0."""
        q = [self.m.q0[0, i] for i in self.m.Q]
        return list(self._fns.foot_positions(q))[3 * f: 3 * f + 3]

    def start(self, name: str) -> Any:
        """q at t = 0 (a Var)."""
        return self.m.q0[0, self.ci(name)]

    def start_rate(self, name: str) -> Any:
        """dq at t = 0 (a Var)."""
        return self.m.dq0[0, self.ci(name)]

    def first_acceleration(self, name: str) -> Any:
        """ddq at the first collocation point (where the thesis imposes z'' = -g)."""
        return self.m.ddq[0, 1, self.ci(name)]

    def end(self, name: str) -> Any:
        """q at the end of the last node (q[N-1, 3])."""
        return self.m.q[self.N - 1, COLLOCATION_POINTS, self.ci(name)]

    def end_rate(self, name: str) -> Any:
        return self.m.dq[self.N - 1, COLLOCATION_POINTS, self.ci(name)]

    def grf_z(self, n: int, f: int) -> Any:
        """Normal GRF of foot f on node n, in BW (a Var)."""
        return self.m.grf[n, f, 2]

    def add_constraint(self, name: str, expr: Any = None, *, index: Iterable | None = None,
                       rule: Any = None) -> Any:
        """Add a named task constraint (scalar ``expr`` or indexed ``index`` + ``rule``)."""
        if index is not None:
            model = self.m  # rules see the whole model (m.eps, m.grf, ...), not the block

            def wrapped(_block, *idx):
                return rule(model, *idx)

            comp = pe.Constraint(list(index), rule=wrapped)
        else:
            comp = pe.Constraint(expr=expr)
        self.m.task.add_component(name, comp)
        return comp

    def set_mu(self, mu: float) -> None:
        """Pose the same problem on a surface of friction coefficient ``mu``."""
        self.spec = replace(self.spec, mu=mu)
        self.spec.validate()
        self.m.mu.set_value(mu)

    def set_bounds(self, name: str, lo: float, hi: float) -> None:
        """Bound coordinate ``name`` at every sample (SI); a task may override x, y or psi."""
        m, i = self.m, self.ci(name)
        self.coordinate_bounds[name] = (float(lo), float(hi))
        for n in m.N:
            m.q0[n, i].setlb(lo)
            m.q0[n, i].setub(hi)
            for j in m.J:
                m.q[n, j, i].setlb(lo)
                m.q[n, j, i].setub(hi)

    def fix_start(self, name: str, value: float) -> None:
        """Set an initial condition by bounds (3.2.4: initial conditions were bounds)."""
        v = self.start(name)
        v.setlb(value)
        v.setub(value)

    # ----- numbers ---------------------------------------------------------------------

    @property
    def eps(self) -> float:
        return float(pe.value(self.m.eps))

    def set_stage(self, eps: float, w_time: float, w_torque: float, time_cap: float) -> None:
        m = self.m
        m.eps.set_value(eps)
        m.w_time.set_value(w_time)
        m.w_torque.set_value(w_torque)
        m.time_cap.set_value(time_cap)

    def duration(self) -> float:
        """Current sum of h (s)."""
        return float(self.h_nominal * sum(pe.value(self.m.hs[n]) for n in self.m.N))

    def torque_cost(self) -> float:
        """Current J_torque = sum_n sum_k tau^2 h  (N^2 m^2 s)."""
        m = self.m
        return float(sum((self.tau_max * pe.value(m.taus[n, k])) ** 2
                         * self.h_nominal * pe.value(m.hs[n]) for n in m.N for k in m.K))

    def values(self, var: Any) -> np.ndarray:
        """Values of an indexed Var as an array shaped by its index (None -> nan)."""
        keys = list(var.keys())
        vals = np.array([np.nan if var[k].value is None else var[k].value for k in keys])
        if not isinstance(keys[0], tuple):
            return vals
        shape = tuple(len({k[d] for k in keys}) for d in range(len(keys[0])))
        return vals.reshape(shape)

    def complementarity_constraints(self) -> list:
        """Every complementarity (a product <= eps), one per node and pair."""
        return [c for comp in self.m.component_objects(pe.Constraint, descend_into=True)
                if comp.local_name.startswith("compl_") for c in comp.values()]
