"""Sets of time as sorted, disjoint closed intervals: the algebra behind every duration.

A time set is an array of shape (K, 2) of [start, end] pairs in seconds, sorted and disjoint.
Durations are measures of such sets, so they are integrated interval-wise over a variable time
step (never by counting samples), and phases (contact, slip, flight) combine exactly by union,
intersection and complement.
"""

from __future__ import annotations

import numpy as np

EMPTY = np.zeros((0, 2))


def as_set(intervals: np.ndarray | list) -> np.ndarray:
    """Normalise any (K, 2) list of intervals: drop empty ones, sort, merge touching ones."""
    arr = np.asarray(intervals, dtype=float).reshape(-1, 2)
    arr = arr[arr[:, 1] > arr[:, 0]]
    if len(arr) == 0:
        return EMPTY.copy()
    arr = arr[np.argsort(arr[:, 0], kind="stable")]
    merged = [arr[0].copy()]
    for start, end in arr[1:]:
        if start <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append(np.array([start, end]))
    return np.array(merged)


def measure(intervals: np.ndarray) -> float:
    """Total length (s) of a time set."""
    arr = as_set(intervals)
    return float(np.sum(arr[:, 1] - arr[:, 0]))


def union(*sets: np.ndarray) -> np.ndarray:
    return as_set(np.concatenate([np.asarray(s, dtype=float).reshape(-1, 2) for s in sets]))


def intersect(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = as_set(a), as_set(b)
    out, i, j = [], 0, 0
    while i < len(a) and j < len(b):
        start, end = max(a[i, 0], b[j, 0]), min(a[i, 1], b[j, 1])
        if end > start:
            out.append((start, end))
        if a[i, 1] < b[j, 1]:
            i += 1
        else:
            j += 1
    return as_set(out)


def complement(a: np.ndarray, start: float, end: float) -> np.ndarray:
    """[start, end] minus the set ``a``."""
    a = intersect(a, [[start, end]])
    edges = np.concatenate([[start], a.ravel(), [end]])
    return as_set(edges.reshape(-1, 2))


def node_set(node_times: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The union of the node intervals [node_times[n], node_times[n+1]] where ``mask[n]``.

    Per-node quantities (forces, flags) are piecewise constant over their node, so this is the
    exact set on which such a condition holds.
    """
    node_times = np.asarray(node_times, dtype=float)
    mask = np.asarray(mask, dtype=bool)
    return as_set(np.stack([node_times[:-1][mask], node_times[1:][mask]], axis=1))


def level_set(t: np.ndarray, values: np.ndarray, threshold: float, *,
              below: bool = True) -> np.ndarray:
    """Times where the piecewise-linear interpolant of ``values`` is <= (or >) ``threshold``.

    Samples are joined by straight lines, so a crossing between two samples is placed where
    the line meets the threshold rather than at a sample: durations do not depend on where the
    samples happen to fall. NaN samples count as not satisfying the condition.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    if t.shape != v.shape or t.ndim != 1:
        raise ValueError(f"t and values must be 1-D of equal length, got {t.shape}, {v.shape}")
    d = (threshold - v) if below else (v - threshold)  # >= 0 where the condition holds
    d = np.where(np.isnan(d), -np.inf, d)
    out = []
    for k in range(len(t) - 1):
        d0, d1, t0, t1 = d[k], d[k + 1], t[k], t[k + 1]
        if d0 >= 0 and d1 >= 0:
            out.append((t0, t1))
        elif d0 >= 0 or d1 >= 0:
            if not (np.isfinite(d0) and np.isfinite(d1)):
                continue  # a NaN neighbour: nothing to interpolate towards
            tc = t0 + (t1 - t0) * d0 / (d0 - d1)  # where the line crosses the threshold
            out.append((t0, tc) if d0 >= 0 else (tc, t1))
    return as_set(out)


def pieces(intervals: np.ndarray, min_duration: float = 0.0) -> np.ndarray:
    """The intervals of a set that last longer than ``min_duration`` (s)."""
    arr = as_set(intervals)
    return arr[(arr[:, 1] - arr[:, 0]) > min_duration]
