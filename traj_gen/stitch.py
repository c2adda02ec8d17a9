"""Stitch short task segments (accelerate, steady state, turn, decelerate) into one long horizon.

Each segment is planned in its own frame: it starts at x = y = 0 with its own start heading.
Stitching places every segment after the previous one by a rigid motion of the ground plane
(a yaw rotation about the world z axis plus a horizontal translation) chosen so that the
segment's start pose meets the previous segment's end pose in x, y and heading psi, and by a
time offset. The rest of the state (height, roll, pitch, leg angles and every velocity) is not
moved: it must already agree at the join, and a join whose remaining gap exceeds the tolerance
is an error naming both segments.

Why a yaw rotation is exact: with R = Rz(psi) Rx(phi) Ry(theta) and every leg link sharing the
Rz(psi) Rx(phi) prefix, premultiplying the whole robot by Rz(delta) changes psi to psi + delta
and nothing else in q; world-frame vectors (base velocity, forces) rotate by Rz(delta).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from traj_gen.errors import InvalidRequest
from traj_gen.trajectory import COLLOCATION_POINTS, Trajectory

DEFAULT_JOIN_TOLERANCE = 1e-3  # max abs state jump at a join, SI units (m, rad, m/s, rad/s)


@dataclass(frozen=True)
class Placement:
    """A rigid motion of the ground plane and a time shift applied to one segment."""

    yaw: float  # rad, rotation about world z
    shift: np.ndarray  # (2,) m, horizontal translation applied after the rotation
    time: float  # s


def _rotation(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def place(segment: Trajectory, placement: Placement) -> Trajectory:
    """Return ``segment`` rotated by ``placement.yaw`` about z, shifted, and delayed."""
    ix, iy, ipsi = (segment.coordinates.index(n) for n in ("x", "y", "psi"))
    rot = _rotation(placement.yaw)
    q, dq, ddq = segment.q.copy(), segment.dq.copy(), segment.ddq.copy()
    q[:, [ix, iy]] = q[:, [ix, iy]] @ rot.T + placement.shift
    q[:, ipsi] += placement.yaw
    for arr in (dq, ddq):
        arr[:, [ix, iy]] = arr[:, [ix, iy]] @ rot.T
    grf = segment.grf.copy()
    grf[..., :2] = grf[..., :2] @ rot.T
    return Trajectory(
        robot=segment.robot,
        task=segment.task,
        coordinates=segment.coordinates,
        joints=segment.joints,
        feet=segment.feet,
        t=segment.t + placement.time,
        q=q,
        dq=dq,
        ddq=ddq,
        node_times=segment.node_times + placement.time,
        tau=segment.tau.copy(),
        grf=grf,
        in_contact=segment.in_contact.copy(),
        slipping=segment.slipping.copy(),
        request=segment.request,
        stages=segment.stages,
        problem_size=segment.problem_size,
        verification=segment.verification,
        extras={k: v.copy() for k, v in segment.extras.items()},
    )


def placement_after(previous: Trajectory, segment: Trajectory) -> Placement:
    """The placement that puts ``segment``'s start onto ``previous``'s end in x, y and psi."""
    ix, iy, ipsi = (previous.coordinates.index(n) for n in ("x", "y", "psi"))
    end, start = previous.q[-1], segment.q[0]
    yaw = float(end[ipsi] - start[ipsi])
    shift = end[[ix, iy]] - _rotation(yaw) @ start[[ix, iy]]
    return Placement(yaw=yaw, shift=shift, time=float(previous.t[-1] - segment.t[0]))


def join_gap(previous: Trajectory, placed: Trajectory) -> float:
    """Largest jump of the state (q and dq) between the end of one segment and the next."""
    return float(
        max(
            np.max(np.abs(previous.q[-1] - placed.q[0])),
            np.max(np.abs(previous.dq[-1] - placed.dq[0])),
        )
    )


def _label(index: int, segment: Trajectory) -> str:
    return f"segment {index} ({segment.task})"


def stitch(
    segments: Sequence[Trajectory], join_tolerance: float = DEFAULT_JOIN_TOLERANCE
) -> Trajectory:
    """Concatenate ``segments`` in order into one trajectory; see the module docstring.

    Raises InvalidRequest when there are no segments, when they belong to different robots,
    or when a join's state gap exceeds ``join_tolerance`` (the message names both segments).
    """
    if not segments:
        raise InvalidRequest("segments", "at least one segment is required")
    if join_tolerance <= 0:
        raise InvalidRequest("join_tolerance", f"must be > 0, got {join_tolerance}")
    first = segments[0]
    for index, segment in enumerate(segments[1:], start=1):
        if (segment.robot, segment.coordinates) != (first.robot, first.coordinates):
            raise InvalidRequest(
                "segments",
                f"{_label(index, segment)} is for robot '{segment.robot}', "
                f"{_label(0, first)} for '{first.robot}': all segments need the same robot",
            )

    placed = [first]
    gaps: list[float] = []
    for index, segment in enumerate(segments[1:], start=1):
        previous = placed[-1]
        moved = place(segment, placement_after(previous, segment))
        gap = join_gap(previous, moved)
        if gap > join_tolerance:
            raise InvalidRequest(
                "segments",
                f"{_label(index - 1, segments[index - 1])} and {_label(index, segment)} do not "
                f"join: state gap {gap:.3g} exceeds the tolerance {join_tolerance:.3g}",
            )
        gaps.append(gap)
        placed.append(moved)

    def cat_samples(name: str) -> np.ndarray:
        parts = [getattr(placed[0], name)] + [getattr(p, name)[1:] for p in placed[1:]]
        return np.concatenate(parts)

    def cat_nodes(name: str) -> np.ndarray:
        return np.concatenate([getattr(p, name) for p in placed])

    node_times = np.concatenate([placed[0].node_times] + [p.node_times[1:] for p in placed[1:]])
    shared_extras = set.intersection(*(set(p.extras) for p in placed))
    extras = {
        key: np.concatenate([p.extras[key] for p in placed])
        for key in sorted(shared_extras)
        if all(p.extras[key].shape[:1] == (p.n_nodes,) for p in placed)
        and len({p.extras[key].shape[1:] for p in placed}) == 1
    }
    result = Trajectory(
        robot=first.robot,
        task="stitched",
        coordinates=first.coordinates,
        joints=first.joints,
        feet=first.feet,
        t=cat_samples("t"),
        q=cat_samples("q"),
        dq=cat_samples("dq"),
        ddq=cat_samples("ddq"),
        node_times=node_times,
        tau=cat_nodes("tau"),
        grf=cat_nodes("grf"),
        in_contact=cat_nodes("in_contact"),
        slipping=cat_nodes("slipping"),
        request={"segments": [p.request for p in placed], "join_tolerance": join_tolerance,
                 # each segment's [start, end] time (s) in the stitched trajectory
                 "segment_times": [[float(p.t[0]), float(p.t[-1])] for p in placed]},
        stages=[stage for p in placed for stage in p.stages],
        problem_size={},
        verification={
            "passed": all(bool(p.verification.get("passed", False)) for p in placed),
            "segments": [p.verification for p in placed],
            "join_gaps": gaps,
        },
        extras=extras,
    )
    assert result.q.shape[0] == 1 + COLLOCATION_POINTS * result.n_nodes
    return result
