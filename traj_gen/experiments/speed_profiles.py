"""Figures 5.6 and 5.7 from the stitched long horizons that have no turn (an acceleration,
steady periods, a deceleration; experiments/stitched_runs.py): the speed of each, one line per
speed and surface, and a table of their rates against the ranges of Section 5.2.2.

- Figure 5.6a: each acceleration with the steady period after it; 5.6b: the steady period
  before each deceleration, and the deceleration (the thesis: "stitched onto the forward
  velocity profile of their respective steady-state trajectory").
- Figure 5.7: each whole horizon.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

# The line style of each surface; another mu is drawn dotted.
SURFACE_STYLES = {1.0: "-", 0.2: "--"}


@dataclass(frozen=True)
class LongHorizon:
    """A stitched horizon without a turn: its samples' times and speeds, and the times at
    which its segments begin and end (bounds[0] = start, bounds[-1] = end)."""

    name: str
    speed: float  # the steady gait's target speed, m/s
    mu: float
    t: np.ndarray
    v: np.ndarray
    bounds: np.ndarray
    fit: dict[str, float]

    def window(self, start: float, end: float) -> tuple[np.ndarray, np.ndarray]:
        """(t - start, v) of the samples in [start, end]."""
        keep = (self.t >= start - 1e-9) & (self.t <= end + 1e-9)
        return self.t[keep] - start, self.v[keep]

    def rate(self, segment: int) -> float:
        """The net rate (m/s^2) of one segment, as the experiment's own rows give it."""
        from traj_gen.analysis.speed import net_rate

        return net_rate(*self.window(self.bounds[segment], self.bounds[segment + 1]))

    @property
    def label(self) -> str:
        return f"{self.speed:g} m/s, mu {self.mu:g}"

    @property
    def style(self) -> str:
        return SURFACE_STYLES.get(self.mu, ":")


def load_horizon(folder: str | Path) -> LongHorizon | None:
    """The folder's stitched horizon when it runs from an acceleration to a deceleration
    without a turn, else None."""
    from traj_gen.analysis.speed import trajectory_speed
    from traj_gen.experiments.stitched_runs import INDEX
    from traj_gen.trajectory import Trajectory

    folder = Path(folder)
    rec = json.loads((folder / INDEX).read_text())
    tasks = [s["task"] for s in rec["segments"]]
    if len(tasks) < 3 or tasks[0] != "acceleration" or tasks[-1] != "deceleration" \
            or "turn" in tasks:
        return None
    traj = Trajectory.load(folder / "stitched.npz")
    first = traj.request["segments"][0]
    durations = [s["duration_s"] for s in rec["segments"]]
    return LongHorizon(name=folder.name, speed=float(first["target_speed"]),
                       mu=float(first["mu"]), t=traj.t, v=trajectory_speed(traj),
                       bounds=traj.t[0] + np.concatenate([[0.0], np.cumsum(durations)]),
                       fit=rec["summary"].get("sliding_mass") or {})


def _range(values: Sequence[float] | None) -> str:
    return "-" if not values else f"{values[0]:g} to {values[1]:g}"


def plot_figures(horizons: Sequence[LongHorizon], directory: Path) -> list[Path]:
    """figure_5_6.png and figure_5_7.png of ``horizons`` into ``directory``."""
    from traj_gen.analysis.plots import SpeedCurve, plot_speed_profiles

    def curves(span: Any) -> list[SpeedCurve]:
        return [SpeedCurve(*h.window(*span(h)), label=h.label, style=h.style)
                for h in horizons]

    return [plot_speed_profiles(
                [("(a) acceleration from rest, then its gait",
                  curves(lambda h: (h.bounds[0], h.bounds[2]))),
                 ("(b) the gait, then deceleration to rest",
                  curves(lambda h: (h.bounds[-3], h.bounds[-1])))],
                directory / "figure_5_6.png"),
            plot_speed_profiles(
                [("long horizons: acceleration, steady periods, deceleration",
                  curves(lambda h: (h.bounds[0], h.bounds[-1])))],
                directory / "figure_5_7.png")]


def speed_profiles_section(folders: Sequence[str | Path], out_md: Path, refs: dict[str, Any],
                           *, plots: bool = True) -> list[str]:
    """The page's section for Figures 5.6 and 5.7 from the stitched ``folders`` (those with
    a turn are left out); [] when none qualifies."""
    horizons = sorted((h for h in map(load_horizon, folders) if h is not None),
                      key=lambda h: (-h.mu, h.speed))
    if not horizons:
        return []
    accel = (refs.get("acceleration") or {}).get("acceleration_rate_range_m_s2")
    decel = (refs.get("deceleration") or {}).get("deceleration_rate_range_m_s2")
    lines = ["## Figures 5.6 and 5.7: speed profiles of the long horizons", "",
             "Each stitched horizon without a turn (below, `traj-gen stitch`): the "
             "horizontal base speed of its acceleration with the steady period after it "
             "(5.6a), of the steady period before its deceleration and the deceleration "
             "(5.6b), and of the whole horizon (5.7). Solid: mu 1.0; dashed: mu 0.2. Rates "
             "are each segment's net rate, (speed at its end - at its start) / its duration, "
             f"against the ranges of Section 5.2.2 ({_range(accel)} and {_range(decel)} "
             "m/s^2); the sliding-mass fit (5.7) starts from rest.", "",
             "| horizon | v [m/s] | mu | acceleration [ms] | its rate [m/s^2] | "
             "deceleration [ms] | its rate [m/s^2] | fit a1 [m/s^2] | fit a2 [m/s^2] | "
             "fit R^2 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for h in horizons:
        fit = h.fit
        lines.append(
            f"| {h.name} | {h.speed:g} | {h.mu:g} | "
            f"{1e3 * (h.bounds[1] - h.bounds[0]):.0f} | {h.rate(0):.2f} | "
            f"{1e3 * (h.bounds[-1] - h.bounds[-2]):.0f} | {-h.rate(len(h.bounds) - 2):.2f} | "
            + " | ".join(f"{fit[k]:.2f}" if k in fit else "-"
                         for k in ("a_accel", "a_decel", "r_squared")) + " |")
    lines.append("")
    if plots:
        figures = plot_figures(horizons, out_md.parent / f"{out_md.stem}_figures"
                               / "speed_profiles")
        lines += [f"![Figure 5.{6 + i}]({path.relative_to(out_md.parent).as_posix()})"
                  for i, path in enumerate(figures)] + [""]
    return lines
