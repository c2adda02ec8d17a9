"""The public robot model: ``load_robot`` and the numeric/symbolic ``Robot`` it returns.

Numeric methods take and return numpy arrays in SI units, world frame, coordinates in the
order of ``robot.coordinates``. They evaluate generated scalar code with ``math`` (fastest for
one state at a time); ``robot.functions(lib)`` gives the same code bound to numpy, math, pyomo
or casadi for the optimizer.
"""

from __future__ import annotations

import pickle
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import NamedTuple

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from traj_gen.errors import InvalidRequest
from traj_gen.model import cache
from traj_gen.model.codegen import bind, generate_sources
from traj_gen.model.derivation import (
    DERIVATION_VERSION,
    Derivation,
    derive,
    dynamics_signature,
)
from traj_gen.model.description import JointSpec, MotorSpec, RobotDescription, load_description

_REPO_ROOT = Path(__file__).resolve().parents[2]  # the parent of traj_gen/


def robot_dirs() -> list[Path]:
    """Where robot names are looked up: the source tree, then an installed share dir."""
    return [_REPO_ROOT / "config" / "robots",
            Path(sys.prefix) / "share" / "traj_gen" / "config" / "robots"]


def known_robots() -> list[str]:
    return sorted({p.stem for d in robot_dirs() if d.is_dir() for p in d.glob("*.yaml")})


def resolve_robot_file(name_or_path: str | Path) -> Path:
    """A robot name ("biped") or a path to a yaml file -> the yaml file's path."""
    s = str(name_or_path)
    if isinstance(name_or_path, Path) or "/" in s or s.endswith((".yaml", ".yml")):
        path = Path(s).expanduser()
        if not path.is_file():
            raise InvalidRequest("robot", f"robot file not found: {path}")
        return path
    for d in robot_dirs():
        candidate = d / f"{s}.yaml"
        if candidate.is_file():
            return candidate
    raise InvalidRequest("robot", f"unknown robot '{s}'; known: {', '.join(known_robots())}")


@dataclass(frozen=True)
class LinkFrame:
    """One link at one configuration (world frame)."""

    name: str
    position: np.ndarray  # (3,) COM, m
    rotation: np.ndarray  # (3, 3) link frame -> world
    mass: float  # kg
    inertia: np.ndarray  # (3,) principal inertias about the COM along the link axes, kg m^2


# Our pitch (rad) of a link whose angle is 0 in the thesis's convention, for the absolute hip
# limit (3.40) as printed: thesis angle = our pitch - THESIS_PITCH_ZERO. It is 0 because our
# pitch coordinates *are* the thesis's absolute angles (docs/model.md): the same Ry of (3.5)
# (positive = the lower end of a hanging link swings backward), the same zero, the one under
# which the thesis's theta_body bound (0, 180 deg) is "upright" and which we already read
# literally there and in the knee row theta_knee - theta_hip of (3.40). docs/model.md, "The
# hip limit", gives the derivation and the readings this excludes.
THESIS_PITCH_ZERO = 0.0


class JointLimit(NamedTuple):
    """(3.40): lower <= row @ q <= upper (rad). A tuple (name, row, lower, upper)."""

    name: str
    row: np.ndarray  # (nq,)
    lower: float
    upper: float


class Robot:
    """A derived robot model. Build with ``load_robot``.

    Attributes (all read-only by convention):
        name, description (RobotDescription), coordinates, joints, feet, links (names),
        nq, n_joints, n_feet, total_mass (kg), g (m/s^2),
        B (nq, n_joints): generalized force = B @ tau (constant for absolute angles),
        joint_relative_rates_matrix (n_joints, nq): joint relative speeds omega = S @ dq,
        joint_limits: list[JointLimit] for (3.40),
        bounds: dict coordinate -> (lower, upper) in m / rad,
        motor: MotorSpec (stall_torque N m, no_load_speed rad/s),
        q_rest (nq,): all links vertical, feet on the ground,
        stats: derivation timings and operation counts.
    """

    def __init__(self, desc: RobotDescription, entry: dict) -> None:
        self.description = desc
        self.name = desc.name
        self.coordinates: tuple[str, ...] = desc.coordinates
        self.joints: tuple[str, ...] = tuple(j.name for j in desc.joints)
        self.feet: tuple[str, ...] = desc.feet
        self.links: tuple[str, ...] = tuple(lk.name for lk in desc.links)
        self.nq, self.n_joints, self.n_feet = len(self.coordinates), len(self.joints), len(
            self.feet)
        self.total_mass: float = desc.total_mass
        self.g: float = desc.gravity
        self.hip_limit: str = desc.hip_limit  # what the hips' (3.40) rows are measured from
        self.motor: MotorSpec = desc.motor
        self.bounds: dict[str, tuple[float, float]] = dict(desc.bounds)
        self.q_rest: np.ndarray = np.array(desc.q_rest, dtype=float)
        self.stats: dict = dict(entry["stats"])

        idx = {c: i for i, c in enumerate(self.coordinates)}
        self.B = np.zeros((self.nq, self.n_joints))
        self.joint_limits: list[JointLimit] = []
        for c, jt in enumerate(desc.joints):
            self.B[idx[jt.child_coordinate], c] += 1.0
            self.B[idx[jt.parent_coordinate], c] -= 1.0
            self.joint_limits.append(_joint_limit(jt, self.B[:, c], idx))
        self.joint_relative_rates_matrix = self.B.T.copy()
        self._sources: dict[str, str] = entry["sources"]
        self._symbolic_bytes: bytes = entry["symbolic"]
        self._symbolic: Derivation | None = entry.get("_derivation")
        self._libs: dict[str, SimpleNamespace] = {}
        self._f = self.functions("math")
        link_specs = desc.links
        self._link_mass = [lk.mass for lk in link_specs]
        hip = desc.hip_link
        # Principal inertias along the link axes; the hip link's cylinder axis is local y.
        self._link_inertia = [
            np.array([lk.transverse_inertia, lk.axial_inertia, lk.transverse_inertia])
            if lk is hip else
            np.array([lk.axial_inertia, lk.transverse_inertia, lk.transverse_inertia])
            for lk in link_specs
        ]

    # ----------------------------------------------------------------- generated functions
    def functions(self, lib: str = "numpy") -> SimpleNamespace:
        """Generated callables bound to ``lib`` ("numpy", "math", "pyomo", "casadi").

        Built once per lib and reused. Each takes sequences of scalars and returns a flat list:
          eom(q, dq, ddq, tau, grf) -> nq residuals of M ddq + C dq + G - B tau - sum A_f^T f
          foot_positions(q), foot_velocities(q, dq) -> 3 * n_feet (foot-major, x y z)
          mass_matrix(q), coriolis_matrix(q, dq) -> nq * nq (row-major)
          gravity(q) -> nq; foot_jacobians(q) -> n_feet * 3 * nq; potential_energy(q) -> 1
          link_frames(q) -> per link [p (3), R row-major (9)]
        grf is flat, foot-major: [fx0, fy0, fz0, fx1, ...], world frame.
        """
        if lib not in self._libs:
            self._libs[lib] = bind(self._sources, lib, self.name)
        return self._libs[lib]

    @property
    def symbolic(self) -> Derivation:
        """The SymPy model (M, C, G, A, B, eom, symbols q/dq/ddq/tau/grf, ...). Lazy."""
        if self._symbolic is None:
            self._symbolic = pickle.loads(self._symbolic_bytes)
        return self._symbolic

    # --------------------------------------------------------------------- numeric API
    @staticmethod
    def _v(a: ArrayLike) -> list[float]:
        return np.asarray(a, dtype=float).ravel().tolist()

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """M(q), (nq, nq), symmetric positive definite."""
        return np.array(self._f.mass_matrix(self._v(q)), dtype=float).reshape(self.nq, self.nq)

    def coriolis(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """C(q, dq), (nq, nq), from Christoffel symbols (3.23); dM/dt - 2C is skew."""
        return np.array(self._f.coriolis_matrix(self._v(q), self._v(dq)),
                        dtype=float).reshape(self.nq, self.nq)

    def gravity(self, q: ArrayLike) -> np.ndarray:
        """G(q) = dV/dq, (nq,)."""
        return np.array(self._f.gravity(self._v(q)), dtype=float)

    def foot_positions(self, q: ArrayLike) -> np.ndarray:
        """(n_feet, 3), world frame, m."""
        return np.array(self._f.foot_positions(self._v(q)), dtype=float).reshape(-1, 3)

    def foot_velocities(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """(n_feet, 3), world frame, m/s."""
        return np.array(self._f.foot_velocities(self._v(q), self._v(dq)),
                        dtype=float).reshape(-1, 3)

    def foot_jacobians(self, q: ArrayLike) -> np.ndarray:
        """A_f = d p_foot / dq, (n_feet, 3, nq)."""
        return np.array(self._f.foot_jacobians(self._v(q)), dtype=float).reshape(
            self.n_feet, 3, self.nq)

    def link_frames(self, q: ArrayLike) -> list[LinkFrame]:
        """Per link (body, hip link if any, leg links proximal first): COM, rotation, inertia."""
        flat = np.array(self._f.link_frames(self._v(q)), dtype=float).reshape(-1, 12)
        return [LinkFrame(name, row[:3].copy(), row[3:].reshape(3, 3).copy(), m, inertia.copy())
                for name, row, m, inertia in zip(self.links, flat, self._link_mass,
                                                 self._link_inertia, strict=True)]

    def eom_residual(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike, tau: ArrayLike,
                     grf: ArrayLike) -> np.ndarray:
        """M ddq + C dq + G - B tau - sum_f A_f^T grf_f, (nq,). grf: (n_feet, 3) or flat."""
        return np.array(self._f.eom(self._v(q), self._v(dq), self._v(ddq), self._v(tau),
                                    self._v(grf)), dtype=float)

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike | None = None,
                         grf: ArrayLike | None = None) -> np.ndarray:
        """ddq solving (3.21) for given torques (n_joints,) and world-frame GRFs (n_feet, 3)."""
        tau = np.zeros(self.n_joints) if tau is None else tau
        grf = np.zeros(3 * self.n_feet) if grf is None else grf
        rhs = -self.eom_residual(q, dq, np.zeros(self.nq), tau, grf)
        return np.linalg.solve(self.mass_matrix(q), rhs)

    def kinetic_energy(self, q: ArrayLike, dq: ArrayLike) -> float:
        dq = np.asarray(dq, dtype=float)
        return float(0.5 * dq @ self.mass_matrix(q) @ dq)

    def potential_energy(self, q: ArrayLike) -> float:
        """sum m g z_COM (zero at z_COM = 0)."""
        return float(self._f.potential_energy(self._v(q))[0])

    def total_energy(self, q: ArrayLike, dq: ArrayLike) -> float:
        """Kinetic + potential energy, J."""
        return self.kinetic_energy(q, dq) + self.potential_energy(q)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, joints={self.joints}, feet={self.feet})"


def _joint_limit(jt: JointSpec, b_column: np.ndarray, idx: dict[str, int]) -> JointLimit:
    """(3.40) for one joint as a linear row in q with constant bounds (rad).

    "parent": flexion_sign * (child - parent) in limit (b_column is d(child - parent)/dq).
    "absolute": the thesis's absolute angle of the child, child - THESIS_PITCH_ZERO, in limit,
    i.e. the row picks the child's pitch and the bounds move by the zero offset.
    """
    if jt.limit_reference == "absolute":
        row = np.zeros(len(b_column))
        row[idx[jt.child_coordinate]] = 1.0
        return JointLimit(jt.name, row, jt.limit[0] + THESIS_PITCH_ZERO,
                          jt.limit[1] + THESIS_PITCH_ZERO)
    return JointLimit(jt.name, jt.flexion_sign * b_column.copy(), jt.limit[0], jt.limit[1])


def _derive_entry(desc: RobotDescription, signature: str) -> dict:
    t0 = time.perf_counter()
    d = derive(desc)
    t_derive = time.perf_counter() - t0
    sources = generate_sources(d)
    t_codegen = time.perf_counter() - t0 - t_derive
    replacements, reduced = sp.cse(list(d.eom))
    stats = {
        "derivation_version": DERIVATION_VERSION,
        "derive_s": t_derive,
        "codegen_s": t_codegen,
        **d.timings,
        "eom_count_ops": int(sp.count_ops(d.eom)),
        "eom_count_ops_after_cse": int(sum(sp.count_ops(e) for _, e in replacements)
                                       + sum(sp.count_ops(e) for e in reduced)),
        "eom_cse_temporaries": len(replacements),
        "mass_matrix_count_ops": int(sp.count_ops(d.M)),
    }
    stats["total_s"] = time.perf_counter() - t0
    return {"key": cache.cache_key(signature), "sources": sources, "stats": stats,
            "symbolic": pickle.dumps(d, protocol=pickle.HIGHEST_PROTOCOL), "_derivation": d}


def load_robot(name_or_path: str | Path, use_cache: bool = True) -> Robot:
    """Load a robot by name ("monopod", "biped") or yaml path; derive it if not cached.

    Raises traj_gen.errors.InvalidRequest("robot", ...) for an unknown name or a bad file.
    """
    path = resolve_robot_file(name_or_path)
    desc = load_description(path)
    signature = dynamics_signature(desc)
    cpath = cache.cache_path(desc.name, signature)
    entry = cache.load_entry(cpath, signature) if use_cache else None
    if entry is None:
        entry = _derive_entry(desc, signature)
        if use_cache:
            cache.store_entry(cpath, {k: v for k, v in entry.items() if not k.startswith("_")})
        entry["stats"] = {**entry["stats"], "from_cache": False}
    else:
        entry["stats"] = {**entry["stats"], "from_cache": True}
    return Robot(desc, entry)
