"""Heading during turns: system and path heading, overshoot and initial undershoot (Chapter 6).

* System heading: the yaw psi of q (R_body = Rz(psi) Rx(phi) Ry(theta)), unwrapped (rad).
* Path heading: the direction atan2(dy, dx) of the base's horizontal velocity, unwrapped
  (rad); undefined (NaN) where the base moves slower than ``min_speed``.

For a heading profile h(t) turning from h0 = h(t_start) to the final value hf (by default the
last sample; or the commanded turn angle), with direction s = sign(hf - h0) and turn angle
A = |hf - h0|, let u(t) = s (h(t) - h0) be the progress in the turn direction. Then

* **overshoot** = max(0, max_t u(t) - A): how far the heading goes past its final value in
  the turn direction (Figures 6.4, 6.5);
* **initial undershoot** = max(0, -min u(t) over t <= t_reach), t_reach the first time u
  reaches A: how far the heading first goes the opposite way before completing the turn
  (Figure 6.6, the 36-40 deg of the left turns).

**The friction budget** (``friction_budget``): a turn changes the horizontal momentum of the
centre of mass by the ground's horizontal impulse J_xy = sum over nodes and feet of
h lambda_t, and Coulomb friction bounds it, |J_xy| <= mu J_z. A turn of (6.1)-(6.2) starts
and ends at the same apex vertical velocity, so J_z = m g T, and every trajectory making the
same momentum change lasts at least T_min = |J_xy| / (mu m g). Under the "rotated" final
velocity the change is fixed by the apex and the angle, 2 m |v_com| sin(A / 2), so T_min is
a property of the task, not of the optimum. ``mu_for(T)`` is the friction coefficient a
duration T needs for the same change.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

DEFAULT_MIN_SPEED = 0.05  # m/s: below it the velocity direction is noise, not a path heading


def system_heading(psi: np.ndarray) -> np.ndarray:
    """psi unwrapped (rad), so a turn through +-pi reads as a continuous angle."""
    return np.unwrap(np.asarray(psi, dtype=float))


def path_heading(dx: np.ndarray, dy: np.ndarray, min_speed: float = DEFAULT_MIN_SPEED,
                 ) -> np.ndarray:
    """atan2(dy, dx) of the base velocity (rad), unwrapped over the defined samples.

    Samples slower than ``min_speed`` (m/s) are NaN: at rest the direction is undefined.
    """
    dx, dy = np.asarray(dx, dtype=float), np.asarray(dy, dtype=float)
    out = np.full(dx.shape, np.nan)
    ok = np.hypot(dx, dy) >= min_speed
    if ok.any():
        out[ok] = np.unwrap(np.arctan2(dy[ok], dx[ok]))
    return out


@dataclass(frozen=True)
class TurnMetrics:
    """All angles in rad, times in s (see the module docstring for the definitions)."""

    initial: float
    final: float
    turn_angle: float  # A = |final - initial|
    direction: int  # +1 left (psi increasing), -1 right, 0 no turn
    overshoot: float
    overshoot_time: float  # when the peak past the final value occurs (nan if none)
    undershoot: float
    undershoot_time: float  # nan if none
    reach_time: float  # first time the heading reaches its final value

    def as_dict(self) -> dict[str, float]:
        d = {k: float(v) for k, v in self.__dict__.items()}
        for k in ("initial", "final", "turn_angle", "overshoot", "undershoot"):
            d[f"{k}_deg"] = float(np.rad2deg(getattr(self, k)))
        return d


def turn_metrics(t: np.ndarray, heading: np.ndarray, *, initial: float | None = None,
                 final: float | None = None) -> TurnMetrics:
    """Overshoot and initial undershoot of a heading profile (rad) over time t (s).

    ``initial`` / ``final`` default to the first / last defined sample; pass the commanded
    values (e.g. 0 and the turn angle of (6.2)) to measure against the request instead.
    NaN samples (an undefined path heading) are ignored.
    """
    t = np.asarray(t, dtype=float)
    h = np.asarray(heading, dtype=float)
    ok = np.isfinite(h)
    if not ok.any():
        raise ValueError("heading has no finite samples")
    t, h = t[ok], h[ok]
    h0 = float(h[0]) if initial is None else float(initial)
    hf = float(h[-1]) if final is None else float(final)
    direction = int(np.sign(hf - h0))
    angle = abs(hf - h0)
    # With no turn, "the turn direction" is undefined: measure excursions on either side.
    u = direction * (h - h0) if direction else np.abs(h - h0)

    reached = np.flatnonzero(u >= angle - 1e-12)
    reach = int(reached[0]) if reached.size else len(u) - 1
    peak = int(np.argmax(u))
    overshoot = max(0.0, float(u[peak] - angle))
    low = int(np.argmin(u[: reach + 1]))
    undershoot = max(0.0, float(-u[low])) if direction else 0.0
    return TurnMetrics(
        initial=h0, final=hf, turn_angle=angle, direction=direction,
        overshoot=overshoot, overshoot_time=float(t[peak]) if overshoot > 0 else float("nan"),
        undershoot=undershoot, undershoot_time=float(t[low]) if undershoot > 0 else float("nan"),
        reach_time=float(t[reach]),
    )


@dataclass(frozen=True)
class FrictionBudget:
    """A trajectory's horizontal ground impulse against what friction allows (SI)."""

    mu: float
    duration: float  # T, s
    horizontal_impulse: float  # |J_xy|, N s
    vertical_impulse: float  # J_z, N s
    weight: float  # m g, N
    # |J_xy| / (mu J_z): the share of the friction cone's impulse the trajectory used
    utilization: float
    # |J_xy| / (mu m g): the shortest duration that friction allows for this momentum change
    min_duration: float

    def mu_for(self, duration: float) -> float:
        """The mu a trajectory of ``duration`` s needs for the same momentum change."""
        return self.horizontal_impulse / (self.weight * duration)

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in self.__dict__.items()}


def friction_budget(node_times: np.ndarray, grf: np.ndarray, mu: float,
                    weight: float) -> FrictionBudget:
    """The friction budget (module docstring) of node-wise constant ground forces ``grf``
    (N nodes x feet x 3, N) over the node boundaries ``node_times`` (N + 1, s)."""
    h = np.diff(np.asarray(node_times, dtype=float))
    impulse = np.einsum("n,nfa->a", h, np.asarray(grf, dtype=float))
    horizontal, vertical = float(np.hypot(impulse[0], impulse[1])), float(impulse[2])
    return FrictionBudget(
        mu=float(mu), duration=float(h.sum()), horizontal_impulse=horizontal,
        vertical_impulse=vertical, weight=float(weight),
        utilization=horizontal / (mu * vertical) if vertical > 0 else float("nan"),
        min_duration=horizontal / (mu * weight))


# ----- thin wrappers over a Trajectory -----

def trajectory_headings(traj: Any, min_speed: float = DEFAULT_MIN_SPEED,
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(system heading, path heading) per sample of a Trajectory, rad."""
    ix, iy = traj.coordinates.index("x"), traj.coordinates.index("y")
    return (system_heading(traj.coordinate("psi")),
            path_heading(traj.dq[:, ix], traj.dq[:, iy], min_speed))


def heading_swing(traj: Any) -> tuple[float, float]:
    """The least and the greatest system heading of a Trajectory relative to its first sample
    (rad): how far the trunk yaws either way over a steady period from its apex. A turn that
    starts and ends at that apex inherits the swing, so a gait that swings right by 40 deg lets
    a right turn overshoot by as much (docs/analysis.md, "Heading swing")."""
    rel = system_heading(traj.coordinate("psi"))
    rel = rel - rel[0]
    return float(rel.min()), float(rel.max())


def turn_window(traj: Any) -> tuple[float, float] | None:
    """The [start, end] time (s) of the turn segment(s) of a stitched trajectory (its
    request's ``segments`` and ``segment_times``, traj_gen.stitch); None for any other
    trajectory, which is measured whole."""
    request = traj.request or {}
    times = request.get("segment_times")
    spans = [span for seg, span in zip(request.get("segments") or [], times or [],
                                       strict=False)
             if (seg or {}).get("task") == "turn"]
    return (float(spans[0][0]), float(spans[-1][1])) if spans else None


def turn_headings(traj: Any, min_speed: float = DEFAULT_MIN_SPEED,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, system heading, path heading) over the samples a turn is measured on: the turn
    segment of a stitched trajectory (``turn_window``), else every sample. The headings are
    unwrapped over those samples only, so a slow acceleration before the turn (where the
    velocity's direction is noise) cannot shift the turn's path heading by whole turns."""
    window = turn_window(traj)
    keep = np.ones(traj.t.shape, dtype=bool) if window is None else \
        (traj.t >= window[0] - 1e-12) & (traj.t <= window[1] + 1e-12)
    ix, iy = traj.coordinates.index("x"), traj.coordinates.index("y")
    return (traj.t[keep], system_heading(traj.coordinate("psi")[keep]),
            path_heading(traj.dq[keep, ix], traj.dq[keep, iy], min_speed))


def trajectory_turn(traj: Any, *, use_request: bool = True,
                    which: str = "system") -> TurnMetrics:
    """turn_metrics of a Trajectory's system (or path) heading, over ``turn_headings``'s
    samples (a stitched trajectory: its turn segment, so the undershoot is taken after the
    turn starts).

    With ``use_request`` and a ``turn_angle`` (deg) in the request (a stitched trajectory:
    its turn segment's), the final value is the start heading minus the commanded turn, as
    constrained by (6.2) (a positive turn_angle is a right turn, psi decreasing, as in the
    thesis and traj_gen_msgs/PlanRequest); otherwise the last sample.
    """
    if which not in ("system", "path"):
        raise ValueError(f"which must be 'system' or 'path', got {which!r}")
    t, system, path = turn_headings(traj)
    heading = system if which == "system" else path
    request = traj.request or {}
    turn = request.get("turn_angle")
    if turn_window(traj) is not None:
        turn = next(seg.get("turn_angle") for seg in request["segments"]
                    if (seg or {}).get("task") == "turn")
    final = None
    if use_request and turn:
        first = heading[np.flatnonzero(np.isfinite(heading))[0]]
        final = float(first - np.deg2rad(float(turn)))
    return turn_metrics(t, heading, final=final)
