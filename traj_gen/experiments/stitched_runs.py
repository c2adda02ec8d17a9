"""The long-horizon trajectory of thesis Figure 6.1 from solved experiment folders: each
folder's optimum (results.json ``optimum_file``), except that a steady-state folder gives the
seed whose apex its neighbours (acceleration, turn, deceleration) were solved from
(segment_files), stitched in order (traj_gen/stitch.py),
with its summary (analysis.summarize: the sliding-mass fit of Chapter 5, Figure 5.8), its
figures and an animation, written to one folder:

    traj-gen stitch RUNS/biped_accel_2ms RUNS/biped_steady_2ms RUNS/biped_turn_right45_2ms \\
        RUNS/biped_steady_2ms RUNS/biped_decel_2ms --out RUNS/biped_long_horizon_2ms

``OUT/stitched.npz`` (the Trajectory), ``OUT/stitched.json`` (segments, join gaps, the
summary), ``OUT/figures/*.png`` and ``OUT/animation.gif``. No solve: running it again after
more seeds were solved (``traj-gen run ... --resume``) re-stitches the optima.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from traj_gen.errors import InvalidRequest

INDEX = "stitched.json"


def optimum_of(folder: str | Path) -> tuple[Path, int]:
    """(the optimum's file, its seed) of an experiment folder; InvalidRequest naming the
    folder when it has no solved seed."""
    folder = Path(folder)
    index_path = folder / "results.json"
    if not index_path.is_file():
        raise InvalidRequest("segments", f"{folder}: no results.json (run traj-gen run first)")
    index = json.loads(index_path.read_text())
    name = index.get("optimum_file")
    if not name:
        raise InvalidRequest("segments", f"{folder}: no solved seed to stitch "
                             f"({index.get('success_count', 0)} of "
                             f"{index.get('seed_count', 0)} succeeded)")
    return folder / name, int(index.get("optimum_seed", -1))


def solved_files(folder: str | Path) -> list[tuple[Path, int]]:
    """(file, seed) of every solved seed of an experiment folder (its results.json)."""
    folder = Path(folder)
    index = json.loads((folder / "results.json").read_text())
    return [(folder / r["file"], int(r["seed"])) for r in index.get("seeds", [])
            if r.get("success") and r.get("file")]


def segment_files(folders: Sequence[str | Path]) -> list[tuple[Path, int, str, Any]]:
    """(file, seed, why, Trajectory) per folder: its optimum, or for a steady-state folder
    beside a task that starts or ends at an apex, the seed whose first state is that apex.
    A join fits only there: a steady seed solved later with a lower objective does not move
    the turns already solved from the earlier one's apex."""
    from traj_gen.trajectory import Trajectory

    picked = [(path, seed, "optimum", Trajectory.load(path))
              for path, seed in map(optimum_of, folders)]
    for i, (_path, _seed, _why, seg) in enumerate(list(picked)):
        if seg.task != "steady-state":
            continue
        for j in (i - 1, i + 1):
            params = (picked[j][3].request or {}).get("task_params") or {} \
                if 0 <= j < len(picked) else {}
            if not params.get("apex_q"):
                continue
            match = seed_with_apex(folders[i], params["apex_q"], params["apex_dq"])
            if match is not None:
                path, seed, traj = match
                picked[i] = (path, seed, f"the apex of {Path(folders[j]).name}", traj)
                break
    return picked


def seed_with_apex(folder: str | Path, q: Sequence[float],
                   dq: Sequence[float]) -> tuple[Path, int, Any] | None:
    """(file, seed, Trajectory) of the folder's solved seed that starts at the apex (q, dq),
    or None."""
    import numpy as np

    from traj_gen.trajectory import Trajectory

    for path, seed in solved_files(folder):
        traj = Trajectory.load(path)
        if np.allclose(traj.q[0], q, rtol=0, atol=1e-9) \
                and np.allclose(traj.dq[0], dq, rtol=0, atol=1e-9):
            return path, seed, traj
    return None


def stitch_runs(folders: Sequence[str | Path], out: str | Path, *, animation: bool = True,
                join_tolerance: float | None = None) -> dict[str, Any]:
    """Stitch the segment_files of ``folders`` (in order) into ``out`` (module docstring);
    returns the stitched.json record."""
    from traj_gen.analysis import summarize
    from traj_gen.analysis.plots import plot_heading, plot_speed
    from traj_gen.analysis.speed import rest_start
    from traj_gen.analysis.turning import turn_window
    from traj_gen.model import load_robot
    from traj_gen.stitch import DEFAULT_JOIN_TOLERANCE, stitch

    if not folders:
        raise InvalidRequest("segments", "at least one experiment folder is required")
    picked = segment_files(folders)
    segments = [traj for _path, _seed, _why, traj in picked]
    traj = stitch(segments, join_tolerance or DEFAULT_JOIN_TOLERANCE)
    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    traj.save(out / "stitched.npz")
    robot = load_robot(traj.robot)
    turns = ("turn",) if turn_window(traj) is not None else ()
    summary = summarize(traj, robot, sections=(*turns, "sliding_mass"))
    figures = {"speed": plot_speed(traj, out / "figures" / "speed.png",
                                   v_start=rest_start(traj)),
               "heading": plot_heading(traj, out / "figures" / "heading.png")}
    if animation:
        from traj_gen.analysis.animation import animate

        figures["animation"] = animate(traj, robot, out / "animation.gif")
    record = {
        "segments": [{"folder": str(Path(f)), "file": path.name, "seed": seed,
                      "picked": why, "task": seg.task, "duration_s": seg.duration,
                      "verified": bool(seg.verification.get("passed", False))}
                     for f, (path, seed, why, seg) in zip(folders, picked, strict=True)],
        "join_gaps": traj.verification["join_gaps"],
        "join_tolerance": traj.request["join_tolerance"],
        "duration_s": traj.duration,
        "summary": summary,
        "figures": {k: str(Path(v).relative_to(out)) for k, v in figures.items()},
    }
    (out / INDEX).write_text(json.dumps(record, indent=1, default=float) + "\n")
    return record
