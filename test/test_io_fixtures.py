"""A hand-made, physically plausible monopod hop Trajectory for the conversion-layer tests.

Not a mock of the planner: a fixture with the exact shapes and sampling convention of
traj_gen.trajectory (states at the start and the 3 Radau points of every node), a stance,
a ballistic flight and a landing, so conversion, recording and replay can be tested without a
solve. Other test modules import ``fake_hop`` from here.
"""

from __future__ import annotations

import numpy as np

from traj_gen.trajectory import StageStats, Trajectory

RADAU = np.array([0.155051025721682, 0.644948974278318, 1.0])
G = 9.81
MONOPOD = ("x", "y", "z", "phi", "theta", "psi", "theta_hip", "theta_knee")


def fake_hop(nodes: int = 12, h: float = 0.04, seed: int = 0, x0: float = 0.0,
             task: str = "monopod-hop") -> Trajectory:
    """Stance (first quarter), ballistic flight, stance; legs vertical, body upright."""
    n = nodes
    node_times = np.arange(n + 1) * h
    t = np.concatenate([[0.0], (node_times[:-1, None] + RADAU[None, :] * h).ravel()])
    lift, land = node_times[n // 4], node_times[n - n // 4]
    flight = land - lift
    v0 = G * flight / 2  # takeoff speed of the ballistic phase, m/s
    vx = 0.3  # forward speed in flight, m/s
    q = np.zeros((len(t), 8))
    dq = np.zeros_like(q)
    ddq = np.zeros_like(q)
    q[:, 3:] = np.radians([0.0, 90.0, 0.0, 90.0, 90.0])
    s = np.clip(t - lift, 0.0, flight)
    in_air = (t > lift) & (t < land)
    q[:, 0] = x0 + vx * s
    q[:, 2] = 0.4 + v0 * s - G / 2 * s**2
    dq[:, 0] = np.where(in_air, vx, 0.0)
    dq[:, 2] = np.where(in_air, v0 - G * s, 0.0)
    ddq[:, 2] = np.where(in_air, -G, 0.0)
    # a small, smooth leg swing in flight (absolute pitches), consistent across q, dq, ddq
    w = np.pi / flight
    swing = 0.1 * np.sin(w * s)
    q[:, 6] += swing
    q[:, 7] -= swing
    dq[:, 6] = np.where(in_air, 0.1 * w * np.cos(w * s), 0.0)
    dq[:, 7] = -dq[:, 6]
    ddq[:, 6] = np.where(in_air, -0.1 * w**2 * np.sin(w * s), 0.0)
    ddq[:, 7] = -ddq[:, 6]
    mid = node_times[:-1] + h / 2
    stance = (mid < lift) | (mid > land)
    mass = 2.5
    grf = np.zeros((n, 1, 3))
    grf[stance, 0, 2] = mass * G
    grf[stance, 0, 0] = 0.05 * mass * G
    tau = np.stack([np.linspace(-2, 2, n), np.linspace(1, -1, n)], axis=1)
    rng = np.random.default_rng(seed)
    stages = [
        StageStats(index=i, eps=10.0 ** (3 - i), objective_name="initialize" if i == 0 else
                   "time", status="solved", success=True, iterations=int(rng.integers(5, 50)),
                   wall_time=0.1 * (i + 1), objective=1.0 / (i + 1), constraint_violation=1e-9,
                   backend="casadi")
        for i in range(4)
    ]
    return Trajectory(
        robot="monopod", task=task, coordinates=MONOPOD, joints=("hip", "knee"),
        feet=("foot",), t=t, q=q, dq=dq, ddq=ddq, node_times=node_times, tau=tau, grf=grf,
        in_contact=stance[:, None].copy(), slipping=np.zeros((n, 1), dtype=bool),
        request={"robot": "monopod", "task": task, "mu": 0.8, "friction": "cone",
                 "nodes": n, "seeds": [seed], "final_eps": 1.0, "extras": {"hop": 0.1}},
        stages=stages,
        problem_size={"variables": 1234, "equality_constraints": 1000,
                      "inequality_constraints": 300, "complementarities": 60},
        verification={"passed": True, "eps": 1.0,
                      "checks": {"dynamics": {"max": 1e-7, "tol": 1e-5, "passed": True},
                                 "contact_complementarity": {"max": 0.5, "tol": 1.0,
                                                             "passed": True}}},
        extras={"step": np.full(n, h), "foot_height": rng.random((n, 1))},
    )


def test_fake_hop_follows_the_sampling_convention():
    traj = fake_hop()
    assert traj.q.shape == (1 + 3 * 12, 8)
    assert np.all(np.diff(traj.t) > 0)
    assert traj.t[3] == traj.node_times[1]
    assert traj.in_contact[0, 0] and not traj.in_contact[6, 0]
    assert traj.success
