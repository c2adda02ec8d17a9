"""Text for people watching a solve: one line per epsilon stage, the problem-size tally.

Below the command line, the node and the experiments, so none of them reaches up into another
for its log lines, and every front end prints stages the same way.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from traj_gen.trajectory import StageStats

if TYPE_CHECKING:  # the ladder pulls in Pyomo; the printer only reads the fields
    from traj_gen.optimize.ladder import Heartbeat

HEARTBEAT_EVERY_S = 60.0  # a line a minute inside a stage: a 30-min stage 0 is not silent


def say(text: str) -> None:
    """print, flushed: worker processes' lines reach a log as they happen."""
    print(text, flush=True)


def format_stage(s: StageStats, elapsed: float) -> str:
    """One stage as a fixed-width line; ``elapsed`` is s since the caller's solve began."""
    return (f"stage {s.index}  eps {s.eps:8.1e}  {s.objective_name:<10s} "
            f"{s.status:<10s} iter {s.iterations:5d}  obj {s.objective:11.5g}  "
            f"viol {s.constraint_violation:8.1e}  {s.wall_time:6.2f} s  (elapsed {elapsed:6.1f} s)")


def format_problem_size(size: dict[str, int]) -> str:
    """The NLP's size in the rows and wording of the thesis's Table 4.1."""
    rows = [("Total number of variables", "variables"),
            ("Variables with only lower bounds", "variables_only_lower"),
            ("Variables with lower and upper bounds", "variables_lower_and_upper"),
            ("Variables with only upper bounds", "variables_only_upper"),
            ("Total of equality constraints", "equality_constraints"),
            ("Total inequality constraints", "inequality_constraints"),
            ("Lower bound inequality constraints", "inequality_only_lower"),
            ("Upper and lower bound inequality constraints", "inequality_lower_and_upper"),
            ("Upper bound inequality constraints", "inequality_only_upper"),
            ("Complementarities", "complementarities")]
    lines = ["problem size (Table 4.1 tally):"]
    lines += [f"  {label:<46s} {size[key]:>7d}" for label, key in rows if key in size]
    return "\n".join(lines)


def stage_printer(label: str, t0: float,
                  log: Callable[[str], None]) -> Callable[[StageStats], None]:
    """A ``plan(progress=...)`` callback logging ``[label] <stage line>``, timed from ``t0``
    (a ``time.monotonic()`` reading)."""
    return lambda s: log(f"[{label}] {format_stage(s, time.monotonic() - t0)}")


def format_heartbeat(h: Heartbeat) -> str:
    """A running stage as one line, in the columns of format_stage."""
    mesh = f"{h.mesh}: " if h.mesh else ""
    return (f"{mesh}stage {h.stage}  eps {h.eps:8.1e}  {h.objective:<10s} running    "
            f"iter {h.iterations:5d}  inf_pr {h.inf_pr:8.1e}  {h.elapsed:6.1f} s in the stage")


def heartbeat_printer(label: str, log: Callable[[str], None],
                      every_s: float = HEARTBEAT_EVERY_S) -> Callable[[Heartbeat], None]:
    """A ``plan(heartbeat=...)`` callback logging ``[label] <running stage>`` at most once per
    ``every_s`` of a stage (the first line after ``every_s``, none for shorter stages)."""
    last = {"stage": -1, "t": 0.0}

    def beat(h: Heartbeat) -> None:
        if h.stage != last["stage"] or h.elapsed < last["t"]:
            last.update(stage=h.stage, t=0.0)  # a new stage (or its retry's clock)
        if h.elapsed - last["t"] >= every_s:
            last["t"] = h.elapsed
            log(f"[{label}] {format_heartbeat(h)}")

    return beat
