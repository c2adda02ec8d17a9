"""One seed of an experiment: its ladder (through ``planning.serve``, without a library:
the experiment's folder is the store), its results.json record and its saved file."""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from traj_gen.errors import SolveFailed
from traj_gen.experiments.records import checkpoint_path, coarse_summary, keep_result
from traj_gen.optimize.checkpoint import read_meta
from traj_gen.planning.progress import heartbeat_printer, say, stage_printer
from traj_gen.planning.serve import serve
from traj_gen.request import PlanRequest
from traj_gen.trajectory import Trajectory


def solve_seed_trajectory(request: PlanRequest, gait: Trajectory | None = None,
                          checkpoint: str | Path | None = None
                          ) -> tuple[dict[str, Any], Trajectory | None]:
    """One seed's ladder (``request.seeds[0]``): its results.json record (``file`` not yet
    set) and its Trajectory (None when no trajectory came out). SolveFailed is a record.
    ``gait``: the apex's gait Trajectory in memory (plan's ``gait``). ``checkpoint``: plan's
    stage checkpoint; the caller removes it once the trajectory is saved (keep_result)."""
    seed = request.seeds[0]
    t0 = time.monotonic()
    record: dict[str, Any] = {"seed": seed, "success": False, "file": None}
    meta = read_meta(checkpoint) if checkpoint is not None and Path(checkpoint).is_file() \
        else None
    if meta is not None and meta.get("stages"):
        last = meta["stages"][-1]
        say(f"[seed {seed}] checkpoint {checkpoint}: stage {last['index']} (eps "
            f"{last['eps']:g}) solved; the ladder goes on from it if it holds this problem "
            "and these settings")
    try:
        printer = stage_printer(f"seed {seed}", t0, say)
        traj = serve(request, progress=lambda stage, _solve: printer(stage),
                     heartbeat=heartbeat_printer(f"seed {seed}", say), gait=gait,
                     checkpoint=checkpoint).trajectory
    except SolveFailed as exc:
        record["wall_time_s"] = time.monotonic() - t0
        record["message"] = str(exc)
        attempts = getattr(exc, "attempts", []) or []
        record["stages"] = [asdict(s) for a in attempts for s in a.stages]
        record["failed_checks"] = [k for a in attempts for k in
                                   (a.verification or {}).get("failed", [])]
        return record, None
    used = (traj.request or {}).get("checkpoint") or {}
    if meta is not None and used.get("ignored"):
        say(f"[seed {seed}] checkpoint not used: {used['ignored']}; solved from the start")
    wall = time.monotonic() - t0
    if used.get("resumed_after_stage") is not None:  # the earlier runs' time counts too
        wall = float(traj.request.get("elapsed_s", wall))
        record["resumed_after_stage"] = used["resumed_after_stage"]
    record.update(success=traj.success, wall_time_s=wall,
                  objective=float(traj.stages[-1].objective), duration_s=traj.duration,
                  stages=[asdict(s) for s in traj.stages],
                  iterations=int(sum(s.iterations for s in traj.stages)),
                  coarse_start=coarse_summary(traj),
                  failed_checks=list(traj.verification.get("failed", [])))
    return record, traj


def solve_seed(request_data: dict[str, Any], out_file: str) -> dict[str, Any]:
    """One seed's ladder, saved to ``out_file``. Returns its results.json record."""
    record, traj = solve_seed_trajectory(PlanRequest.from_dict(request_data),
                                         checkpoint=checkpoint_path(out_file))
    keep_result(record, traj, out_file)
    return record
