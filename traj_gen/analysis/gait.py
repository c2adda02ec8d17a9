"""Gait characteristics: Froude number, walk/run classification, periodicity of a steady state.

Froude number (thesis Section 2, Alexander): Fr = v^2 / (g L), v the forward speed, L the leg
length. Here L is the hip-to-foot distance with the leg straight (the sum of the leg's link
lengths: 0.4 m for both robots of this package), which reproduces the thesis's walk-run
transition speed: Fr = 0.5 at v = sqrt(0.5 * 9.81 * 0.4) = 1.40 m/s (thesis: ~1.42 m/s).

Walk/run (thesis 5.2.1): a gait is a run when it has a flight phase, an interval of nonzero
duration with no foot in contact; otherwise it is a walk.

Periodicity (thesis (5.1), Figure 5.5): a steady-state gait ends in the state it started in,
except for the forward position x.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from traj_gen.analysis import intervals as iv

DEFAULT_GRAVITY = 9.81  # m/s^2
WALK_RUN_FROUDE = 0.5  # Alexander's walk-run transition (thesis Chapter 2)
# A flight phase must last longer than this to make a run. Linear interpolation of foot
# heights can open sub-millisecond gaps where a grazing foot crosses 1 cm twice; a real flight
# phase lasts several nodes (each ~10 ms at N = 100, T = 1 s).
DEFAULT_MIN_FLIGHT = 1e-3  # s
PERIODIC_EXCLUDE = ("x",)  # (5.1): every coordinate but x is periodic


def froude_number(speed: float, leg_length: float, gravity: float = DEFAULT_GRAVITY) -> float:
    """Fr = v^2 / (g L): speed (m/s), leg_length (m, hip to foot, leg straight), gravity (m/s^2)."""
    if leg_length <= 0 or gravity <= 0:
        raise ValueError("leg_length and gravity must be positive")
    return float(speed**2 / (gravity * leg_length))


def average_velocity(t: np.ndarray, x: np.ndarray, y: np.ndarray | None = None) -> float:
    """(5.3): horizontal displacement of the base over the duration (m/s)."""
    dx = float(x[-1] - x[0])
    dy = 0.0 if y is None else float(y[-1] - y[0])
    return float(np.hypot(dx, dy) / (t[-1] - t[0]))


@dataclass(frozen=True)
class GaitClass:
    gait: str  # "run" or "walk"
    flight_phases: np.ndarray  # (K, 2) s, the flight intervals longer than min_flight
    flight_time: float  # s, total over those phases
    longest_flight: float  # s


def classify_gait(flight: np.ndarray, min_flight: float = DEFAULT_MIN_FLIGHT) -> GaitClass:
    """Run if the flight time set (K, 2, s) holds an interval longer than ``min_flight`` (s)."""
    phases = iv.pieces(flight, min_flight)
    lengths = phases[:, 1] - phases[:, 0]
    return GaitClass(
        gait="run" if len(phases) else "walk",
        flight_phases=phases,
        flight_time=float(lengths.sum()),
        longest_flight=float(lengths.max()) if len(lengths) else 0.0,
    )


@dataclass(frozen=True)
class Periodicity:
    """How far a gait is from closing its cycle (SI units of each coordinate)."""

    q_gap: float  # max |q_end - q_start| over the checked coordinates (m or rad)
    dq_gap: float  # max |dq_end - dq_start| over all coordinates (m/s or rad/s)
    worst_q: str  # the coordinate with the largest q gap
    worst_dq: str
    closure: float  # max phase-portrait closure over the checked coordinates (dimensionless)
    closure_per_coordinate: dict[str, float]


def phase_closure(q: np.ndarray, dq: np.ndarray, floor: float = 1e-9) -> float:
    """Distance between the start and end of the phase curve (q, dq) of one coordinate.

    Each axis is scaled by the curve's extent (max - min; ``floor`` stops a constant coordinate
    dividing by zero), so a closed limit cycle gives 0 and a curve that ends as far from its
    start as it is wide gives ~1, whatever the units.
    """
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    sq = max(float(np.ptp(q)), floor)
    sdq = max(float(np.ptp(dq)), floor)
    return float(np.hypot((q[-1] - q[0]) / sq, (dq[-1] - dq[0]) / sdq) / np.sqrt(2.0))


def periodicity(q: np.ndarray, dq: np.ndarray, coordinates: Sequence[str],
                exclude: Sequence[str] = PERIODIC_EXCLUDE) -> Periodicity:
    """Start-to-end gaps of q (except ``exclude``) and of dq (all), and the phase closure.

    q, dq: (M, nq) samples of one period (the steady-state trajectory).
    """
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    names = list(coordinates)
    keep = [i for i, c in enumerate(names) if c not in set(exclude)]
    dq_keep = list(range(len(names)))
    gq = np.abs(q[-1] - q[0])
    gdq = np.abs(dq[-1] - dq[0])
    iq = keep[int(np.argmax(gq[keep]))]
    idq = dq_keep[int(np.argmax(gdq[dq_keep]))]
    closure = {names[i]: phase_closure(q[:, i], dq[:, i]) for i in keep}
    return Periodicity(
        q_gap=float(gq[iq]), dq_gap=float(gdq[idq]), worst_q=names[iq], worst_dq=names[idq],
        closure=max(closure.values()), closure_per_coordinate=closure,
    )
