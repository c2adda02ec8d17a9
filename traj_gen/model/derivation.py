"""Symbolic derivation (SymPy) of the manipulator form (3.21) for a RobotDescription.

Kinematics are built in the *heading frame* (the world frame turned by the yaw psi): every
point is p = p0 + Rz(psi) s(q) with s independent of x, y, z and psi. This keeps psi out of
every inertia entry except the translation/rotation coupling, where it physically belongs
(see docs/model.md, "Yaw symmetry"), and keeps the expressions small without a costly
simplification pass.

Angular velocities are the physical ones, omega^ = R^T dR/dt in each link's frame, written in
closed form for R = Rz(psi) Rx(phi) Ry(theta_link) (not the Euler-angle rates of (3.9)).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import sympy as sp

from traj_gen.model.description import BODY_PITCH, LinkSpec, RobotDescription

# Bump when anything below changes the derived expressions or the generated code: it is part
# of the cache key, so stale caches are never reused.
DERIVATION_VERSION = "traj_gen.model/3"


def rot_x(a: sp.Expr) -> sp.Matrix:
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: sp.Expr) -> sp.Matrix:
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: sp.Expr) -> sp.Matrix:
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _exact(value: float) -> sp.Rational:
    """yaml numbers as exact rationals, so symmetric terms cancel exactly in SymPy."""
    return sp.Rational(repr(float(value)))


@dataclass
class LinkKinematics:
    """One rigid link in the heading frame."""

    name: str
    mass: sp.Rational
    inertia: tuple[sp.Rational, sp.Rational, sp.Rational]  # principal, in the link frame
    s: sp.Matrix  # COM position relative to the base point, heading frame (3x1)
    Q: sp.Matrix  # orientation in the heading frame: R = Rz(psi) Q
    omega: sp.Matrix  # angular velocity in the link frame (3x1), linear in dq


@dataclass
class Derivation:
    """Everything symbolic. Matrices are sympy Matrices over the symbols below."""

    q: list[sp.Symbol]
    dq: list[sp.Symbol]
    ddq: list[sp.Symbol]
    tau: list[sp.Symbol]
    grf: list[sp.Symbol]  # flat, foot-major: [fx0, fy0, fz0, fx1, ...]
    M: sp.Matrix  # (nq, nq)
    C: sp.Matrix  # (nq, nq), Christoffel form (3.23)
    coriolis_vector: sp.Matrix  # (nq, 1) = C dq, written directly (more compact)
    G: sp.Matrix  # (nq, 1)
    B: sp.Matrix  # (nq, n_joints), constant
    A: list[sp.Matrix]  # per foot (3, nq): d p_foot / dq, world frame
    foot_positions: list[sp.Matrix]  # per foot (3, 1), world frame
    foot_velocities: list[sp.Matrix]  # per foot (3, 1)
    link_positions: list[sp.Matrix]  # per link COM (3, 1), world frame
    link_rotations: list[sp.Matrix]  # per link (3, 3), link frame -> world
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr
    eom: sp.Matrix  # (nq, 1) = M ddq + C dq + G - B tau - sum_f A_f^T grf_f
    timings: dict[str, float] = field(default_factory=dict)


def make_symbols(desc: RobotDescription) -> tuple[list, list, list, list, list]:
    coords = desc.coordinates
    q = [sp.Symbol(c, real=True) for c in coords]
    dq = [sp.Symbol(f"d{c}", real=True) for c in coords]
    ddq = [sp.Symbol(f"dd{c}", real=True) for c in coords]
    tau = [sp.Symbol(f"tau_{j.name}", real=True) for j in desc.joints]
    grf = [sp.Symbol(f"f_{foot}_{ax}", real=True) for foot in desc.feet for ax in "xyz"]
    return q, dq, ddq, tau, grf


def _link_omega(Q_pitch: sp.Expr, phi, dphi, dpsi, dpitch) -> sp.Matrix:
    """vee(R^T dR/dt) for R = Rz(psi) Rx(phi) Ry(pitch), in the link frame.

    dR/dt = dpsi [z]x R + Rz dphi [x]x Rx Ry + Rz Rx dpitch [y]x Ry, hence
    omega_link = Ry^T Rx^T z dpsi + Ry^T x dphi + y dpitch.
    """
    ry_t = rot_y(Q_pitch).T
    return ry_t * rot_x(phi).T * sp.Matrix([0, 0, dpsi]) + ry_t * sp.Matrix([dphi, 0, 0]) \
        + sp.Matrix([0, dpitch, 0])


def build_links(desc: RobotDescription, q: list, dq: list) -> tuple[list, list]:
    """Rigid links and feet (heading-frame positions relative to the base point)."""
    idx = {c: i for i, c in enumerate(desc.coordinates)}
    phi, dphi, dpsi = q[idx["phi"]], dq[idx["phi"]], dq[idx["psi"]]
    rx = rot_x(phi)
    x_hat = sp.Matrix([1, 0, 0])  # every link's axis; at pitch 90 deg it points down

    def cylinder(link: LinkSpec, axis: int) -> tuple:
        ia, it = _exact(link.axial_inertia), _exact(link.transverse_inertia)
        return tuple(ia if k == axis else it for k in range(3))

    def kin(link: LinkSpec, s: sp.Matrix, pitch_coord: str, axis: int) -> LinkKinematics:
        i = idx[pitch_coord]
        Q = rx * rot_y(q[i])
        omega = _link_omega(q[i], phi, dphi, dpsi, dq[i])
        return LinkKinematics(link.name, _exact(link.mass), cylinder(link, axis), s, Q, omega)

    Q_body = rx * rot_y(q[idx[BODY_PITCH]])
    if desc.body_base_point == "center":
        s_body = sp.zeros(3, 1)
    else:  # the body protrudes upward (-x local) from its lower end at the base point
        s_body = Q_body * x_hat * (-_exact(desc.body.length) / 2)
    links = [kin(desc.body, s_body, BODY_PITCH, 0)]
    if desc.hip_link is not None:
        links.append(kin(desc.hip_link, sp.zeros(3, 1), BODY_PITCH, 1))  # axis: lateral y
    feet = []
    for leg in desc.legs:
        joint = Q_body * sp.Matrix([0, _exact(leg.lateral_offset), 0])
        for ll in leg.links:
            direction = rx * rot_y(q[idx[ll.coordinate]]) * x_hat
            length = _exact(ll.link.length)
            links.append(kin(ll.link, joint + direction * length / 2, ll.coordinate, 0))
            joint = joint + direction * length
        feet.append(joint)
    return links, feet


def _heading_jacobian(s: sp.Matrix, q: list, rot_idx: list[int], psi_i: int) -> sp.Matrix:
    """Columns d(Rz^T p)/dq_j restricted to the non-translational coordinates.

    For psi the column is z x s (differentiating Rz gives Rz [z]x).
    """
    cols = []
    for j in rot_idx:
        if j == psi_i:
            cols.append(sp.Matrix([-s[1], s[0], 0]))
        else:
            cols.append(s.diff(q[j]))
    return sp.Matrix.hstack(*cols)


def dynamics_signature(desc: RobotDescription) -> str:
    """Every field of ``desc`` that derive() reads, as text: what the model cache is keyed on.

    Bounds, joint limits (and their reference), flexion signs, the motor, q_rest and the yaml's
    comments and layout do not enter the equations of motion, so editing them must not
    re-derive (a biped derivation costs ~10 s). Names are included: they name the symbols
    and the generated code's arguments. Keep this in step with derive() and build_links().
    """
    legs = tuple(
        (leg.name, leg.lateral_offset, leg.foot,
         tuple((ll.link, ll.coordinate, ll.joint.name, ll.joint.parent_coordinate,
                ll.joint.child_coordinate) for ll in leg.links))
        for leg in desc.legs)
    # repr of floats is exact (round-trips), so equal signatures mean equal parameters.
    return repr((desc.gravity, desc.body, desc.body_base_point, desc.hip_link, legs))


def derive(desc: RobotDescription, simplify: bool = True) -> Derivation:
    """Derive (3.21)-(3.26) symbolically. ``simplify`` trigsimps the inertia entries."""
    t0 = time.perf_counter()
    q, dq, ddq, tau, grf = make_symbols(desc)
    nq = len(q)
    idx = {c: i for i, c in enumerate(desc.coordinates)}
    psi_i = idx["psi"]
    Rz = rot_z(q[psi_i])
    p0 = sp.Matrix(q[:3])
    rot_idx = list(range(3, nq))  # everything except x, y, z
    links, feet_s = build_links(desc, q, dq)

    # Inertia matrix by blocks (translation t = x, y, z; r = the rest). Equivalent to (3.22)
    # (M = d2T/ddq2) but assembled from Jacobians, which is far cheaper.
    m_tot = sum(lk.mass for lk in links)
    M = sp.zeros(nq, nq)
    for i in range(3):
        M[i, i] = m_tot
    Mtr = sp.zeros(3, len(rot_idx))
    Mrr = sp.zeros(len(rot_idx), len(rot_idx))
    dq_r = sp.Matrix([dq[j] for j in rot_idx])
    for lk in links:
        Js = _heading_jacobian(lk.s, q, rot_idx, psi_i)
        Jw = lk.omega.jacobian(dq_r)
        Mtr += lk.mass * Js
        Mrr += lk.mass * Js.T * Js + Jw.T * sp.diag(*lk.inertia) * Jw
    Mtr = Rz * Mtr
    t_kin = time.perf_counter()
    if simplify:
        Mrr = Mrr.applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
        Mtr = Mtr.applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
    else:
        Mrr = Mrr.applyfunc(sp.expand)
        Mtr = Mtr.applyfunc(sp.expand)
    t_simp = time.perf_counter()
    for a, i in enumerate(rot_idx):
        for b, j in enumerate(rot_idx):
            M[i, j] = Mrr[a, b]
        for k in range(3):
            M[k, i] = M[i, k] = Mtr[k, a]

    # Christoffel symbols of the first kind (3.23). Only phi, theta, psi and the leg pitches
    # can appear in M, so derivatives with respect to x, y, z are skipped (they are zero).
    dM = {k: M.diff(q[k]) for k in rot_idx}

    def dMk(k: int) -> sp.Matrix:
        return dM[k] if k in dM else sp.zeros(nq, nq)

    C = sp.zeros(nq, nq)
    for i in range(nq):
        for j in range(nq):
            C[i, j] = sum(
                (dMk(k)[i, j] + dMk(j)[i, k] - dMk(i)[k, j]) * dq[k] for k in range(nq)
            ) / 2
    # C dq written directly as sum over pairs j <= k of (Gamma_ijk + Gamma_ikj) dq_j dq_k: the
    # same vector as C @ dq, but each velocity product appears once with an expanded
    # coefficient, which is the most compact form measured (docs/model.md).
    dqv = sp.Matrix(dq)
    cvec = sp.zeros(nq, 1)
    for i in range(nq):
        # Pairs with a translational rate vanish: M[i, x] = d(sum m p_x)/dq_i, so the
        # coefficient d_k M[i, x] - d_i M[k, x] is a difference of equal mixed partials.
        for j in rot_idx:
            for k in rot_idx:
                if k < j:
                    continue
                coef = dMk(k)[i, j] + dMk(j)[i, k] - dMk(i)[j, k]
                coef = sp.expand(coef / 2 if j == k else coef)
                if coef != 0:
                    cvec[i] += coef * dq[j] * dq[k]

    g = _exact(desc.gravity)
    V = g * sum((lk.mass * (q[2] + lk.s[2]) for lk in links), sp.Integer(0))
    G = sp.Matrix([sp.expand(V.diff(qi)) for qi in q])

    # Joint torque map (3.26): torque between parent pitch a and child pitch b does virtual
    # work tau d(b - a), so its column is d(b - a)/dq.
    B = sp.zeros(nq, len(desc.joints))
    for c, jt in enumerate(desc.joints):
        B[idx[jt.child_coordinate], c] += 1
        B[idx[jt.parent_coordinate], c] -= 1

    foot_p = [p0 + Rz * s for s in feet_s]
    A = [p.jacobian(q) for p in foot_p]
    foot_v = [Af * dqv for Af in A]

    T = (dqv.T * M * dqv)[0] / 2
    eom = M * sp.Matrix(ddq) + cvec + G - B * sp.Matrix(tau)
    for f, Af in enumerate(A):
        eom -= Af.T * sp.Matrix(grf[3 * f:3 * f + 3])
    t_end = time.perf_counter()
    return Derivation(
        q=q, dq=dq, ddq=ddq, tau=tau, grf=grf, M=M, C=C, coriolis_vector=cvec, G=G, B=B, A=A,
        foot_positions=foot_p, foot_velocities=foot_v,
        link_positions=[p0 + Rz * lk.s for lk in links],
        link_rotations=[Rz * lk.Q for lk in links],
        kinetic_energy=T, potential_energy=V, eom=eom,
        timings={"kinematics_s": t_kin - t0, "simplify_s": t_simp - t_kin,
                 "dynamics_s": t_end - t_simp},
    )
