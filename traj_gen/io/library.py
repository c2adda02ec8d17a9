"""The trajectory library: one MCAP file per solution, found again by the request's id.

A trajectory id is a stable hash of the canonical request (the task parameters and seeds that
decide the solution; the wall-time limit does not), so a repeated identical request is served
from its file. Files are named ``<task>_<id>.mcap``; ``index.json`` lists them for people
(it is rebuilt from the files when missing, so the files stay the source of truth).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from traj_gen.trajectory import SolverPoint

DEFAULT_FOLDER = Path("~/.local/share/traj_gen/library")
# Fields that do not change the solution and so are not part of the id.
NON_IDENTIFYING = ("time_limit",)
_ID = re.compile(r"^[0-9a-f]{16}$")


def _canonical(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and value.is_integer():
        return int(value) if abs(value) < 2**53 else value
    if isinstance(value, str):
        return value.strip()
    return value


def trajectory_id(request: dict[str, Any]) -> str:
    """16 hex digits identifying the solution a request asks for."""
    canon = {k: v for k, v in _canonical(request).items() if k not in NON_IDENTIFYING}
    text = json.dumps(canon, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def is_id(text: str) -> bool:
    return bool(_ID.match(text))


class Library:
    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder).expanduser()

    def path_for(self, task: str, traj_id: str) -> Path:
        safe = re.sub(r"[^A-Za-z0-9_-]+", "_", task) or "trajectory"
        return self.folder / f"{safe}_{traj_id}.mcap"

    def checkpoint_path(self, task: str, traj_id: str) -> Path:
        """Where a solve of ``traj_id`` keeps its stage checkpoint until it is recorded
        (optimize/checkpoint.py): a subfolder, out of the way of the library's listing."""
        return self.folder / "checkpoints" / self.path_for(task, traj_id).with_suffix(
            ".checkpoint").name

    def point_path(self, path: Path) -> Path:
        """Where the solver point of the trajectory in ``path`` is kept (trajectory.SolverPoint:
        a neighbour start of the same layout starts from it exactly)."""
        return path.with_suffix(".point.npz")

    def point_of(self, path: Path) -> SolverPoint | None:
        """The solver point kept beside ``path``; None when there is none or it is unreadable
        (a start from the trajectory's samples is still possible)."""
        try:
            return SolverPoint.load(self.point_path(path))
        except (OSError, ValueError, KeyError, zipfile.BadZipFile):
            return None

    def find(self, traj_id: str) -> Path | None:
        if not is_id(traj_id) or not self.folder.is_dir():
            return None
        matches = sorted(self.folder.glob(f"*_{traj_id}.mcap"))
        return matches[0] if matches else None

    def find_problem(self, problem_key: str, task: str) -> Path | None:
        """A file whose index entry records ``problem_key`` (planning.keys.request_key: the
        same problem, whatever seeds or spelling of defaults solved it); of several, the one
        with the lowest final objective, as an experiment's optimum. Only entries written with
        a key are found (the index is rebuilt from the files without one)."""
        hits = []
        for tid, entry in self.index().items():
            if not isinstance(entry, dict) or entry.get("request_key") != problem_key:
                continue
            path = self.folder / str(entry.get("file", ""))
            if entry.get("task") == task and is_id(tid) and path.is_file():
                objective = entry.get("objective")
                hits.append((objective if isinstance(objective, (int, float)) else float("inf"),
                             path.name, path))
        return min(hits)[2] if hits else None

    def record(self, traj: Any, traj_id: str, path: Path | None = None, *,
               stamp_ns: int | None = None, namespace: str = "/planner",
               wall_time: float | None = None, records: list | None = None,
               problem_key: str = "", problem: dict[str, Any] | None = None) -> Path:
        """Write ``traj`` to its MCAP file (``path``, default ``path_for``) and index it.
        ``problem_key`` (planning.keys.request_key) lets :meth:`find_problem` find it again;
        ``problem`` (planning.neighbours.describe) lets a neighbouring request start from it."""
        import time

        from traj_gen.io.mcap_io import write_trajectory

        path = path or self.path_for(traj.task, traj_id)
        write_trajectory(path, traj, stamp_ns or time.time_ns(), namespace, traj_id, wall_time,
                         records=records)
        point = getattr(traj, "point", None)
        if point is not None:
            point.save(self.point_path(path))
        else:  # a point left from an earlier solution of this file would start the wrong one
            self.point_path(path).unlink(missing_ok=True)
        info: dict[str, Any] = {"task": traj.task, "robot": traj.robot,
                                "duration": traj.duration, "nodes": traj.n_nodes}
        if problem_key:
            info["request_key"] = problem_key
        if problem:
            info["problem"] = problem
        if traj.stages:
            info["objective"] = float(traj.stages[-1].objective)
        self.add(traj_id, path, info)
        return path

    def add(self, traj_id: str, path: Path, info: dict[str, Any]) -> None:
        """Record a new file in index.json (atomically)."""
        index = self.index()
        index[traj_id] = {"file": path.name, **info}
        self.folder.mkdir(parents=True, exist_ok=True)
        tmp = self.folder / "index.json.tmp"
        tmp.write_text(json.dumps(index, indent=1, sort_keys=True, default=str))
        os.replace(tmp, self.folder / "index.json")

    def index(self) -> dict[str, Any]:
        path = self.folder / "index.json"
        try:
            data = json.loads(path.read_text())
            return data if isinstance(data, dict) else {}
        except (OSError, ValueError):
            found: dict[str, Any] = {}
            for p in sorted(self.folder.glob("*_*.mcap")) if self.folder.is_dir() else []:
                tid = p.stem.rsplit("_", 1)[-1]
                if is_id(tid):
                    found[tid] = {"file": p.name}
            return found
