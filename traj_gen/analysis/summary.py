"""summarize(traj, robot): the headline numbers of a trajectory for a report (JSON-ready dict).

Always: durations and shares of contact, flight and slip (per foot and for the robot), gait
class, speeds, Froude number, acceleration rates, and the solver's own contact/slip flags for
comparison. Depending on the task: heading overshoot/undershoot (turns), periodicity, the
heading swing from the apex and the feet's loads in their Figure 5.2 windows (steady
state), the sliding-mass fit (stitched long-horizon trajectories).
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

import numpy as np

from traj_gen.analysis import contact, foot_load, gait, speed, turning
from traj_gen.analysis import intervals as iv
from traj_gen.analysis.kinematics import body_weight, gravity, leg_length

TURN_DETECT = np.deg2rad(1.0)  # rad: a heading change above this makes a trajectory a turn


def _sections(traj: Any) -> set[str]:
    task = str(traj.task).lower()
    request = traj.request or {}
    found = set()
    system, _ = turning.trajectory_headings(traj)
    if "turn" in task or request.get("turn_angle") or abs(system[-1] - system[0]) > TURN_DETECT:
        found.add("turn")
    if "steady" in task:
        found.add("periodicity")
        if foot_load.has_foot_windows(traj):
            found.add("foot_load")
    if task == "stitched" or "long" in task:
        found.add("sliding_mass")
    return found


def summarize(traj: Any, robot: Any, *, mu: float | None = None,
              contact_height: float = contact.DEFAULT_CONTACT_HEIGHT,
              load_fraction: float = contact.DEFAULT_LOAD_FRACTION,
              slip_speed: float = contact.DEFAULT_SLIP_SPEED,
              min_flight: float = gait.DEFAULT_MIN_FLIGHT,
              sections: Collection[str] | None = None) -> dict[str, Any]:
    """Headline numbers (SI: s, m, m/s, m/s^2, rad; *_deg keys in degrees; shares in [0, 1]).

    ``sections`` forces the optional parts ("turn", "periodicity", "foot_load",
    "sliding_mass"); by default they are chosen from the task name and the heading change.
    """
    chosen = set(sections) if sections is not None else _sections(traj)
    phases = contact.trajectory_phases(traj, robot, contact_height=contact_height,
                                       load_fraction=load_fraction, slip_speed=slip_speed)
    gait_class = gait.classify_gait(phases.flight, min_flight)
    ix, iy = traj.coordinates.index("x"), traj.coordinates.index("y")
    v = speed.trajectory_speed(traj)
    v_avg = gait.average_velocity(traj.t, traj.q[:, ix], traj.q[:, iy])
    w = speed.time_weights(traj.t)
    legs = leg_length(robot)
    out: dict[str, Any] = {
        "robot": traj.robot,
        "task": traj.task,
        "nodes": traj.n_nodes,
        "thresholds": {"contact_height_m": contact_height, "load_fraction_bw": load_fraction,
                       "load_threshold_n": contact.load_threshold_for(body_weight(robot),
                                                                      load_fraction),
                       "slip_speed_m_s": slip_speed, "min_flight_s": min_flight},
        **phases.as_dict(),
        "flight_phases": gait_class.flight_phases.tolist(),
        "longest_flight": gait_class.longest_flight,
        "gait": gait_class.gait,
        # the same rule on the forces alone: a foot skimming within contact_height unloaded
        # makes a "walk" above that is airborne by load
        "gait_by_load": gait.classify_gait(phases.unloaded, min_flight).gait,
        "unloaded_share": phases.unloaded_share,
        "average_velocity": v_avg,
        "mean_speed": float(np.sum(w * v) / np.sum(w)),
        "peak_speed": float(np.max(v)),
        "leg_length": legs,
        "froude": gait.froude_number(v_avg, legs, gravity(robot)),
        "net_rate": speed.net_rate(traj.t, v),
        "fitted_rate": speed.fitted_rate(traj.t, v),
        "solver_flags": {
            f: {"contact_time": iv.measure(iv.node_set(traj.node_times, traj.in_contact[:, i])),
                "slip_time": iv.measure(iv.node_set(traj.node_times, traj.slipping[:, i]))}
            for i, f in enumerate(traj.feet)
        },
        "sections": sorted(chosen),
    }
    try:
        mu = contact.trajectory_mu(traj) if mu is None else mu
    except ValueError:
        mu = None
    if mu is not None:
        ratio = contact.trajectory_effective_friction(traj, robot, mu,
                                                      load_fraction=load_fraction)
        out["mu"] = mu
        out["effective_friction_during_slip"] = contact.slip_friction_ratio(
            ratio, traj.slipping)
        finite = ratio[np.isfinite(ratio)]
        out["effective_friction_max"] = float(finite.max()) if finite.size else float("nan")
        # every task: a turn's and a speed change's horizontal momentum come from friction
        out["friction_budget"] = turning.friction_budget(
            traj.node_times, traj.grf, mu, body_weight(robot)).as_dict()
    if "turn" in chosen:
        out["turn_system"] = turning.trajectory_turn(traj, which="system").as_dict()
        out["turn_path"] = turning.trajectory_turn(traj, which="path").as_dict()
        window = turning.turn_window(traj)
        if window is not None:  # a stitched trajectory: the turn segment the metrics span
            out["turn_window"] = list(window)
    if "periodicity" in chosen:
        p = gait.periodicity(traj.q, traj.dq, traj.coordinates)
        out["periodicity"] = {"q_gap": p.q_gap, "dq_gap": p.dq_gap, "worst_q": p.worst_q,
                              "worst_dq": p.worst_dq, "closure": p.closure}
        low, high = turning.heading_swing(traj)
        out["heading_swing"] = {"min_deg": float(np.rad2deg(low)),
                                "max_deg": float(np.rad2deg(high))}
    if "foot_load" in chosen:
        out["foot_load"] = foot_load.foot_load_summary(traj, robot)
        extras = (traj.request or {}).get("extras") or {}
        out["foot_load"]["imposed_share"] = float(extras.get("min_foot_impulse_share", 0.0))
    if "sliding_mass" in chosen:
        out["sliding_mass"] = speed.fit_sliding_mass(traj.t, v,
                                                     v_start=speed.rest_start(traj)).as_dict()
    return out
