"""Physics of the derived models: M, C, G, A, B, energies and simulation."""

import math

import numpy as np
import pytest

from traj_gen.model import load_robot

NAMES = ("monopod", "biped")


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """Both robots, derived once into a cache shared with the other test_model_* modules."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TRAJ_GEN_CACHE", str(tmp_path_factory.getbasetemp() / "traj_gen_cache"))
        yield {name: load_robot(name) for name in NAMES}


def random_state(rob, rng):
    """q inside the 3.2.7 bounds (x, y narrowed to keep numbers tame), dq ~ N(0, 2)."""
    q = np.array([rng.uniform(*rob.bounds[c]) for c in rob.coordinates])
    q[:2] = rng.uniform(-1, 1, 2)
    dq = rng.normal(0.0, 2.0, rob.nq)
    return q, dq


def yaw_map(rob, delta):
    """T for the symmetry (x, y) -> Rz(delta) (x, y), psi -> psi + delta."""
    T = np.eye(rob.nq)
    c, s = math.cos(delta), math.sin(delta)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


@pytest.mark.parametrize("name", NAMES)
def test_mass_matrix_symmetric_positive_definite(robots, name):
    rob, rng = robots[name], np.random.default_rng(1)
    for _ in range(20):
        q, _ = random_state(rob, rng)
        M = rob.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 1e-6
    assert np.allclose(rob.mass_matrix(q)[:3, :3], rob.total_mass * np.eye(3))


@pytest.mark.parametrize("name", NAMES)
def test_mdot_minus_2c_is_skew(robots, name):
    rob, rng, h = robots[name], np.random.default_rng(2), 1e-6
    for _ in range(10):
        q, dq = random_state(rob, rng)
        Mdot = (rob.mass_matrix(q + h * dq) - rob.mass_matrix(q - h * dq)) / (2 * h)
        N = Mdot - 2 * rob.coriolis(q, dq)
        assert np.abs(N + N.T).max() < 1e-7 * max(1.0, np.abs(N).max())
        assert np.abs(N).max() > 1e-3  # not trivially zero


@pytest.mark.parametrize("name", NAMES)
def test_no_dependence_on_position(robots, name):
    rob, rng = robots[name], np.random.default_rng(3)
    q, dq = random_state(rob, rng)
    q2 = q.copy()
    q2[:3] += [0.7, -1.1, 0.5]
    for f in (rob.mass_matrix, rob.gravity):
        np.testing.assert_allclose(f(q2), f(q), atol=1e-12)
    np.testing.assert_allclose(rob.coriolis(q2, dq), rob.coriolis(q, dq), atol=1e-12)
    sym = rob.symbolic
    x, y, z = sym.q[:3]
    assert not ({x, y, z} & (sym.M.free_symbols | sym.C.free_symbols | sym.G.free_symbols))


@pytest.mark.parametrize("name", NAMES)
def test_yaw_dependence(robots, name):
    """G ignores psi. M and C depend on psi only through the x, y rows/columns, exactly as
    the yaw symmetry dictates (M(q') = T M T^T): docs/model.md explains why this, not full
    independence, is the correct property with world-frame x, y."""
    rob, rng = robots[name], np.random.default_rng(4)
    i_psi = rob.coordinates.index("psi")
    q, dq = random_state(rob, rng)
    delta = 0.9
    q2 = q.copy()
    q2[i_psi] += delta
    np.testing.assert_allclose(rob.gravity(q2), rob.gravity(q), atol=1e-12)
    M, M2 = rob.mass_matrix(q), rob.mass_matrix(q2)
    rest = np.r_[2:rob.nq]  # z, angles: no psi dependence at all
    np.testing.assert_allclose(M2[np.ix_(rest, rest)], M[np.ix_(rest, rest)], atol=1e-12)
    assert not np.allclose(M2[:2, 3:], M[:2, 3:])  # the coupling turns with the heading
    T = yaw_map(rob, delta)
    q3 = q2.copy()
    q3[:2] = T[:2, :2] @ q[:2]
    np.testing.assert_allclose(rob.mass_matrix(q3), T @ M @ T.T, atol=1e-12)
    np.testing.assert_allclose(rob.coriolis(q3, T @ dq), T @ rob.coriolis(q, dq) @ T.T,
                               atol=1e-10)
    psi = rob.symbolic.q[i_psi]
    Mrr = rob.symbolic.M[2:, 2:]
    assert psi not in Mrr.free_symbols and psi not in rob.symbolic.G.free_symbols


@pytest.mark.parametrize("name", NAMES)
def test_psi_is_the_world_heading(robots, name):
    """The pitch (lateral) axis of every link stays horizontal-heading psi + 90 deg."""
    rob, rng = robots[name], np.random.default_rng(5)
    i_psi = rob.coordinates.index("psi")
    for _ in range(5):
        q, _ = random_state(rob, rng)
        for frame in rob.link_frames(q):
            lateral = frame.rotation[:, 1]
            heading = math.atan2(lateral[1], lateral[0]) - math.pi / 2
            assert math.remainder(heading - q[i_psi], 2 * math.pi) == pytest.approx(0, abs=1e-12)


def vee(W):
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2


@pytest.mark.parametrize("name", NAMES)
def test_kinetic_energy_from_link_frames(robots, name):
    """Sum over links of 1/2 m v^2 + 1/2 w^T I w (frames finite-differenced) = 1/2 dq^T M dq."""
    rob, rng, h = robots[name], np.random.default_rng(6), 1e-6
    for _ in range(10):
        q, dq = random_state(rob, rng)
        plus, minus, mid = rob.link_frames(q + h * dq), rob.link_frames(q - h * dq), \
            rob.link_frames(q)
        T = 0.0
        for fp, fm, f0 in zip(plus, minus, mid, strict=True):
            v = (fp.position - fm.position) / (2 * h)
            Rdot = (fp.rotation - fm.rotation) / (2 * h)
            w = vee(f0.rotation.T @ Rdot)  # body-frame angular velocity
            T += 0.5 * f0.mass * v @ v + 0.5 * w @ (f0.inertia * w)
        assert T == pytest.approx(rob.kinetic_energy(q, dq), rel=1e-7)


@pytest.mark.parametrize("name", NAMES)
def test_eom_matches_manipulator_form(robots, name):
    """The compact eom equals M ddq + C dq + G - B tau - sum A^T f assembled from parts."""
    rob, rng = robots[name], np.random.default_rng(7)
    q, dq = random_state(rob, rng)
    ddq, tau = rng.normal(size=rob.nq), rng.normal(size=rob.n_joints)
    grf = rng.normal(size=(rob.n_feet, 3)) * 20
    A = rob.foot_jacobians(q)
    expected = (rob.mass_matrix(q) @ ddq + rob.coriolis(q, dq) @ dq + rob.gravity(q)
                - rob.B @ tau - sum(A[f].T @ grf[f] for f in range(rob.n_feet)))
    np.testing.assert_allclose(rob.eom_residual(q, dq, ddq, tau, grf), expected, atol=1e-9)
    ddq_fd = rob.forward_dynamics(q, dq, tau, grf)
    np.testing.assert_allclose(rob.eom_residual(q, dq, ddq_fd, tau, grf), 0, atol=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_gravity_is_gradient_of_potential(robots, name):
    rob, rng, h = robots[name], np.random.default_rng(8), 1e-6
    q, _ = random_state(rob, rng)
    grad = [(rob.potential_energy(q + h * e) - rob.potential_energy(q - h * e)) / (2 * h)
            for e in np.eye(rob.nq)]
    np.testing.assert_allclose(rob.gravity(q), grad, atol=1e-7)
    assert rob.gravity(q)[2] == pytest.approx(rob.total_mass * 9.81)


@pytest.mark.parametrize("name", NAMES)
def test_foot_jacobian_and_velocity(robots, name):
    rob, rng, h = robots[name], np.random.default_rng(9), 1e-6
    q, dq = random_state(rob, rng)
    A = rob.foot_jacobians(q)
    for j, e in enumerate(np.eye(rob.nq)):
        col = (rob.foot_positions(q + h * e) - rob.foot_positions(q - h * e)) / (2 * h)
        np.testing.assert_allclose(A[:, :, j], col, atol=1e-8)
    np.testing.assert_allclose(rob.foot_velocities(q, dq), A @ dq, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_positive_joint_torque_opens_the_joint(robots, name):
    """From rest, a torque on one joint accelerates that joint's relative angle its way
    (S M^-1 S^T is positive definite), whatever the coupling does to the other links."""
    rob = robots[name]
    q = rob.q_rest.copy()
    q[rob.coordinates.index("z")] = 1.0
    for j in range(rob.n_joints):
        tau = np.zeros(rob.n_joints)
        tau[j] = 5.0
        ddq = rob.forward_dynamics(q, np.zeros(rob.nq), tau) - rob.forward_dynamics(
            q, np.zeros(rob.nq))
        assert (rob.joint_relative_rates_matrix @ ddq)[j] > 0


@pytest.mark.parametrize("name", NAMES)
def test_passive_flight_conserves_energy(robots, name):
    """RK4, dt = 1 ms, 1 s, no contact, no torque: relative energy drift < 1e-6."""
    rob, rng = robots[name], np.random.default_rng(10)
    q, dq = random_state(rob, rng)
    q[2] = 1.0
    n = rob.nq

    def f(s):
        return np.concatenate([s[n:], rob.forward_dynamics(s[:n], s[n:])])

    s, dt = np.concatenate([q, dq]), 1e-3
    e0 = rob.total_energy(q, dq)
    worst = 0.0
    for _ in range(1000):
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        worst = max(worst, abs(rob.total_energy(s[:n], s[n:]) - e0))
    assert worst / abs(e0) < 1e-6
    assert np.abs(s[n:] - dq).max() > 0.1  # something actually moved


@pytest.mark.parametrize("name", NAMES)
def test_backends_agree(robots, name):
    """The generated eom/feet code runs on numpy arrays, CasADi SX and Pyomo variables."""
    import casadi as ca
    import pyomo.environ as pyo

    rob, rng = robots[name], np.random.default_rng(11)
    q, dq = random_state(rob, rng)
    ddq, tau, grf = rng.normal(size=rob.nq), rng.normal(size=rob.n_joints), \
        rng.normal(size=3 * rob.n_feet)
    ref = rob.eom_residual(q, dq, ddq, tau, grf)

    # numpy, vectorised over 3 states at once
    fn = rob.functions("numpy")
    cols = [np.stack([v, v, v]).T for v in (q, dq, ddq, tau, grf)]
    out = fn.eom(*[list(c) for c in cols])
    np.testing.assert_allclose(np.array([np.broadcast_to(o, 3) for o in out])[:, 1], ref,
                               atol=1e-9)

    fc = rob.functions("casadi")
    sizes = (rob.nq, rob.nq, rob.nq, rob.n_joints, 3 * rob.n_feet)
    syms = [ca.SX.sym(f"a{i}", k) for i, k in enumerate(sizes)]
    expr = ca.vertcat(*fc.eom(*[[s[i] for i in range(s.shape[0])] for s in syms]))
    val = ca.Function("eom", syms, [expr])(q, dq, ddq, tau, grf)
    np.testing.assert_allclose(np.array(val).ravel(), ref, atol=1e-9)

    fp = rob.functions("pyomo")
    m = pyo.ConcreteModel()
    m.q = pyo.Var(range(rob.nq), initialize=dict(enumerate(q)))
    m.dq = pyo.Var(range(rob.nq), initialize=dict(enumerate(dq)))
    exprs = fp.eom([m.q[i] for i in range(rob.nq)], [m.dq[i] for i in range(rob.nq)],
                   list(ddq), list(tau), list(grf))
    np.testing.assert_allclose([pyo.value(e) for e in exprs], ref, atol=1e-9)
    feet = fp.foot_velocities([m.q[i] for i in range(rob.nq)], [m.dq[i] for i in range(rob.nq)])
    np.testing.assert_allclose([pyo.value(e) for e in feet], rob.foot_velocities(q, dq).ravel(),
                               atol=1e-12)
    assert rob.functions("pyomo") is fp  # built once per lib
