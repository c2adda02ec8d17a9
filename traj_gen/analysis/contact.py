"""Contact, flight and slip phases, their durations and shares, and the effective friction ratio.

Definitions (docs/analysis.md has the full list):

* a foot is **loaded** on a node when its normal force lambda_z exceeds ``load_threshold`` (N);
  forces are piecewise constant per node, so the loaded set is a union of node intervals;
* a foot is in **contact** when it is loaded *or* its height is within ``contact_height`` (m)
  of the ground (thesis 5.2.1: the optimizer grazes feet just above the ground without load,
  so the thesis counts rho <= 1 cm as contact);
* a foot **slips** when it is loaded and its tangential (horizontal) speed exceeds
  ``slip_speed`` (m/s);
* **flight** is the time during which no foot is in contact.

Heights and speeds are sampled (1 + 3N samples) and linearly interpolated between samples, so
every duration is the exact measure of a time set (see intervals.py), integrated over the
variable node steps.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from traj_gen.analysis import intervals as iv

# Thesis 5.2.1: "the foot was deemed to be in contact when ... rho <= 0.01 m".
DEFAULT_CONTACT_HEIGHT = 0.01  # m
# 1 % of body weight: at the final eps = 1e-4 (contact products lambda_z * gap in BW*m) a
# force above 0.01 BW forces the gap below 1e-2 m, so the load and height tests agree; smaller
# forces are relaxation slack on a grazing foot. Stance forces are of order 1 BW.
DEFAULT_LOAD_FRACTION = 0.01  # of body weight
# 5 cm/s: with the friction complementarity relaxed to (slack * speed) <= eps, a sticking foot
# may creep at ~mm/s; real slips in the turns of Chapter 6 are of order 0.1-1 m/s (running at
# 0.5-4 m/s). 0.05 m/s sits between the two and is 1-10 % of the running speeds studied.
DEFAULT_SLIP_SPEED = 0.05  # m/s


@dataclass(frozen=True)
class FootPhases:
    """Time sets (K, 2) in s of one foot."""

    name: str
    loaded: np.ndarray
    contact: np.ndarray
    slip: np.ndarray

    @property
    def contact_time(self) -> float:
        return iv.measure(self.contact)

    @property
    def slip_time(self) -> float:
        return iv.measure(self.slip)

    @property
    def loaded_time(self) -> float:
        return iv.measure(self.loaded)


@dataclass(frozen=True)
class PhaseReport:
    """Phases of all feet over [start, end] (s) and the Table 6.1/6.2 quantities."""

    start: float
    end: float
    feet: tuple[FootPhases, ...]

    @property
    def duration(self) -> float:
        return self.end - self.start

    @property
    def contact(self) -> np.ndarray:
        """Time during which at least one foot is in contact."""
        return iv.union(*(f.contact for f in self.feet))

    @property
    def slip(self) -> np.ndarray:
        """Time during which at least one foot slips."""
        return iv.union(*(f.slip for f in self.feet))

    @property
    def flight(self) -> np.ndarray:
        return iv.complement(self.contact, self.start, self.end)

    @property
    def loaded(self) -> np.ndarray:
        """Time during which some foot is loaded: contact by the forces alone, without the
        contact_height band."""
        return iv.union(*(f.loaded for f in self.feet))

    @property
    def unloaded(self) -> np.ndarray:
        """Time during which no foot is loaded: flight by the forces alone, without the
        contact_height band (a foot skimming within it counts as contact in ``flight``)."""
        return iv.complement(self.loaded, self.start, self.end)

    @property
    def loaded_time(self) -> float:
        return iv.measure(self.loaded)

    @property
    def contact_time(self) -> float:
        return iv.measure(self.contact)

    @property
    def air_time(self) -> float:
        return iv.measure(self.flight)

    @property
    def slip_time(self) -> float:
        return iv.measure(self.slip)

    @property
    def contact_share(self) -> float:
        """Contact time / trajectory duration (Tables 6.1, 6.2: 'contact ... of the duration')."""
        return _ratio(self.contact_time, self.duration)

    @property
    def air_share(self) -> float:
        return _ratio(self.air_time, self.duration)

    @property
    def unloaded_share(self) -> float:
        """Time with no foot loaded / trajectory duration."""
        return _ratio(iv.measure(self.unloaded), self.duration)

    @property
    def slip_share(self) -> float:
        """Slip time / contact time (Tables 6.1, 6.2: 'slip ... of the contact duration')."""
        return _ratio(self.slip_time, self.contact_time)

    @property
    def slip_share_of_load(self) -> float:
        """Slip time / loaded time: the share with contact counted by the forces alone (a
        slip is loaded by definition, so an unloaded foot skimming the ground only adds
        to the contact time above)."""
        return _ratio(self.slip_time, self.loaded_time)

    def as_dict(self) -> dict[str, Any]:
        """Headline numbers (s and dimensionless shares), per foot and for the whole robot."""
        return {
            "duration": self.duration,
            "contact_time": self.contact_time,
            "air_time": self.air_time,
            "slip_time": self.slip_time,
            "contact_share": self.contact_share,
            "air_share": self.air_share,
            "slip_share_of_contact": self.slip_share,
            "loaded_time": self.loaded_time,
            "slip_share_of_load": self.slip_share_of_load,
            "feet": {
                f.name: {
                    "contact_time": f.contact_time,
                    "slip_time": f.slip_time,
                    "loaded_time": f.loaded_time,
                    "contact_share": _ratio(f.contact_time, self.duration),
                    "slip_share_of_contact": _ratio(f.slip_time, f.contact_time),
                }
                for f in self.feet
            },
        }


def _ratio(num: float, den: float) -> float:
    return float(num / den) if den > 0 else float("nan")


def load_threshold_for(body_weight: float, fraction: float = DEFAULT_LOAD_FRACTION) -> float:
    """The load threshold (N) as a fraction of the body weight (N)."""
    return float(fraction * body_weight)


def foot_phases(t: np.ndarray, height: np.ndarray, tangential_speed: np.ndarray,
                node_times: np.ndarray, normal_force: np.ndarray, *, load_threshold: float,
                contact_height: float = DEFAULT_CONTACT_HEIGHT,
                slip_speed: float = DEFAULT_SLIP_SPEED, name: str = "foot") -> FootPhases:
    """Phases of one foot.

    t, height (m), tangential_speed (m/s): per sample, shape (M,).
    node_times (N+1,) s and normal_force (N,) N: per node (piecewise constant).
    load_threshold (N): lambda_z above it means loaded. See the module docstring.
    """
    normal_force = np.asarray(normal_force, dtype=float)
    if np.shape(node_times) != (normal_force.shape[0] + 1,):
        raise ValueError("node_times must have one more entry than normal_force")
    loaded = iv.node_set(node_times, normal_force > load_threshold)
    low = iv.level_set(t, height, contact_height, below=True)
    fast = iv.level_set(t, tangential_speed, slip_speed, below=False)
    return FootPhases(name=name, loaded=loaded, contact=iv.union(loaded, low),
                      slip=iv.intersect(loaded, fast))


def contact_phases(t: np.ndarray, heights: np.ndarray, tangential_speeds: np.ndarray,
                   node_times: np.ndarray, normal_forces: np.ndarray, *, load_threshold: float,
                   contact_height: float = DEFAULT_CONTACT_HEIGHT,
                   slip_speed: float = DEFAULT_SLIP_SPEED,
                   feet: Sequence[str] | None = None) -> PhaseReport:
    """Phases of every foot: heights/speeds (M, F), normal_forces (N, F); see foot_phases."""
    heights = np.asarray(heights, dtype=float).reshape(len(t), -1)
    speeds = np.asarray(tangential_speeds, dtype=float).reshape(len(t), -1)
    forces = np.asarray(normal_forces, dtype=float).reshape(len(node_times) - 1, -1)
    n_feet = heights.shape[1]
    names = tuple(feet) if feet is not None else tuple(f"foot{i}" for i in range(n_feet))
    per_foot = tuple(
        foot_phases(t, heights[:, i], speeds[:, i], node_times, forces[:, i],
                    load_threshold=load_threshold, contact_height=contact_height,
                    slip_speed=slip_speed, name=names[i])
        for i in range(n_feet)
    )
    return PhaseReport(start=float(t[0]), end=float(t[-1]), feet=per_foot)


def touchdown_nodes(normal_force: np.ndarray, load_threshold: float) -> np.ndarray:
    """Indices of the first loaded node of every stance (loaded run), for one foot (N,).

    These are the impact nodes: the force there is an impulse spread over one node, so its
    tangential/normal ratio says little about sliding friction.
    """
    loaded = np.asarray(normal_force, dtype=float) > load_threshold
    starts = loaded & ~np.concatenate([[False], loaded[:-1]])
    return np.flatnonzero(starts)


def effective_friction(grf: np.ndarray, mu: float, *, load_threshold: float,
                       exclude: Iterable[int] = ()) -> np.ndarray:
    """The effective friction ratio |lambda_t| / (mu lambda_z) per node (and foot).

    grf: (N, 3) or (N, F, 3) world-frame forces (N) on flat ground (z up), so lambda_t is the
    horizontal part. Returns an array of shape grf.shape[:-1]; nodes not loaded (lambda_z <=
    load_threshold, N) or listed in ``exclude`` (node indices, e.g. impact nodes) are NaN.
    A ratio of 1 means the force is on the Coulomb cone; a 4-sided pyramid aligned with the
    axes lets a foot sliding 45 deg off-axis slip at 1/sqrt(2) ~ 0.707 (Section 4.3.2).
    """
    if mu <= 0:
        raise ValueError(f"mu must be > 0, got {mu}")
    grf = np.asarray(grf, dtype=float)
    lam_t = np.hypot(grf[..., 0], grf[..., 1])
    lam_z = grf[..., 2]
    loaded = lam_z > load_threshold
    ratio = np.full(lam_z.shape, np.nan)
    ratio[loaded] = lam_t[loaded] / (mu * lam_z[loaded])
    excluded = np.asarray(sorted(set(int(n) for n in exclude)), dtype=int)
    if excluded.size:
        ratio[excluded] = np.nan
    return ratio


def slip_friction_ratio(ratio: np.ndarray, slipping: np.ndarray) -> float:
    """Median effective friction ratio over the (non-NaN) slipping nodes; NaN if none.

    The median rather than the mean: a single transition node (entering or leaving slip)
    should not move the number that says where the friction law clips (1.0 cone, 0.707 pyramid).
    """
    values = np.asarray(ratio, dtype=float)[np.asarray(slipping, dtype=bool)]
    values = values[np.isfinite(values)]
    return float(np.median(values)) if values.size else float("nan")


# ----- thin wrappers over a Trajectory -----

def trajectory_phases(traj: Any, robot: Any, *, contact_height: float = DEFAULT_CONTACT_HEIGHT,
                      load_fraction: float = DEFAULT_LOAD_FRACTION,
                      slip_speed: float = DEFAULT_SLIP_SPEED) -> PhaseReport:
    """contact_phases of a Trajectory; foot kinematics from ``robot`` (see kinematics.py)."""
    from traj_gen.analysis.kinematics import body_weight, foot_kinematics

    kin = foot_kinematics(traj, robot)
    return contact_phases(
        traj.t, kin.heights, kin.tangential_speeds, traj.node_times, traj.grf[..., 2],
        load_threshold=load_threshold_for(body_weight(robot), load_fraction),
        contact_height=contact_height, slip_speed=slip_speed, feet=traj.feet)


def trajectory_mu(traj: Any) -> float:
    """The friction coefficient the trajectory was planned with (its request, or segment 0's)."""
    request = traj.request or {}
    if "mu" in request:
        return float(request["mu"])
    segments = request.get("segments") or []
    if segments and "mu" in (segments[0] or {}):
        return float(segments[0]["mu"])
    raise ValueError("the trajectory's request holds no 'mu'; pass mu explicitly")


def trajectory_effective_friction(traj: Any, robot: Any, mu: float | None = None, *,
                                  load_fraction: float = DEFAULT_LOAD_FRACTION,
                                  exclude_impacts: bool = True,
                                  exclude: Iterable[int] = ()) -> np.ndarray:
    """effective_friction of a Trajectory, (N, F); impact nodes excluded unless told not to."""
    from traj_gen.analysis.kinematics import body_weight

    mu = trajectory_mu(traj) if mu is None else mu
    threshold = load_threshold_for(body_weight(robot), load_fraction)
    exclude = set(exclude)
    out = np.empty(traj.grf.shape[:2])
    for i in range(traj.grf.shape[1]):
        skip = set(exclude)
        if exclude_impacts:
            skip |= set(touchdown_nodes(traj.grf[:, i, 2], threshold).tolist())
        out[:, i] = effective_friction(traj.grf[:, i], mu, load_threshold=threshold,
                                       exclude=skip)
    return out
