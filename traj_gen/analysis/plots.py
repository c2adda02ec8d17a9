"""PNG figures of a Trajectory. Every function takes the trajectory (+ robot), writes ``path``
and returns it as a Path.

Figures are built on matplotlib's object API with the Agg canvas (no pyplot, no global state,
no display needed), so they are safe to call from any thread or a headless test run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from traj_gen.analysis import contact, gait, speed, turning
from traj_gen.analysis.kinematics import body_weight, foot_kinematics

PYRAMID_45_DEG = 1.0 / np.sqrt(2.0)  # where a 4-sided pyramid clips for 45 deg off-axis motion


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def _shade(ax: Any, intervals: np.ndarray, color: str, label: str | None) -> None:
    for k, (start, end) in enumerate(intervals):
        ax.axvspan(start, end, color=color, alpha=0.25, lw=0, label=label if k == 0 else None)


def plot_foot_contact(traj: Any, robot: Any, path: str | Path, *,
                      contact_height: float = contact.DEFAULT_CONTACT_HEIGHT,
                      load_fraction: float = contact.DEFAULT_LOAD_FRACTION,
                      slip_speed: float = contact.DEFAULT_SLIP_SPEED) -> Path:
    """Per foot: height (cm) with the contact threshold, and the GRF per node (N).

    Contact and slip phases (as defined in contact.py) are shaded.
    """
    kin = foot_kinematics(traj, robot)
    report = contact.contact_phases(
        traj.t, kin.heights, kin.tangential_speeds, traj.node_times, traj.grf[..., 2],
        load_threshold=contact.load_threshold_for(body_weight(robot), load_fraction),
        contact_height=contact_height, slip_speed=slip_speed, feet=traj.feet)
    n_feet = len(traj.feet)
    fig = _figure(8.0, 2.6 * 2 * n_feet)
    axes = fig.subplots(2 * n_feet, 1, sharex=True, squeeze=False)[:, 0]
    for i, foot in enumerate(report.feet):
        ax_h, ax_f = axes[2 * i], axes[2 * i + 1]
        ax_h.plot(traj.t, 100 * kin.heights[:, i], color="C0", label="foot height")
        ax_h.axhline(100 * contact_height, color="k", ls=":", lw=1,
                     label=f"contact height {100 * contact_height:g} cm")
        _shade(ax_h, foot.contact, "C2", "contact")
        _shade(ax_h, foot.slip, "C3", f"slip (> {slip_speed:g} m/s)")
        ax_h.set_ylabel(f"{foot.name}\nheight [cm]")
        ax_h.legend(loc="upper right", fontsize=7)
        lam_t = np.hypot(traj.grf[:, i, 0], traj.grf[:, i, 1])
        ax_f.stairs(traj.grf[:, i, 2], traj.node_times, color="C1", label=r"$\lambda_z$")
        ax_f.stairs(lam_t, traj.node_times, color="C4", label=r"$|\lambda_t|$")
        ax_f.set_ylabel(f"{foot.name}\nGRF [N]")
        ax_f.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{traj.robot} {traj.task}: contact {report.contact_share:.0%} of the time, "
                 f"slip {report.slip_share:.0%} of contact")
    return _save(fig, path)


def plot_effective_friction(traj: Any, robot: Any, path: str | Path, mu: float | None = None,
                            *, load_fraction: float = contact.DEFAULT_LOAD_FRACTION,
                            exclude_impacts: bool = True) -> Path:
    """|lambda_t| / (mu lambda_z) per loaded node and foot, with the cone (1.0) and the
    pyramid's 45-degree clip (0.707) marked; impact nodes left out unless told otherwise."""
    mu = contact.trajectory_mu(traj) if mu is None else mu
    ratio = contact.trajectory_effective_friction(
        traj, robot, mu, load_fraction=load_fraction, exclude_impacts=exclude_impacts)
    mid = 0.5 * (traj.node_times[:-1] + traj.node_times[1:])
    fig = _figure(8.0, 3.5)
    ax = fig.add_subplot()
    for i, foot in enumerate(traj.feet):
        # NaN (unloaded or excluded nodes) breaks the line: stances show as separate runs.
        ax.plot(mid, ratio[:, i], "o-", ms=3, lw=1, color=f"C{i}", label=foot)
        slip = traj.slipping[:, i] & np.isfinite(ratio[:, i])
        ax.plot(mid[slip], ratio[slip, i], "x", ms=6, color="C3",
                label="solver: slipping" if i == 0 else None)
    ax.axhline(1.0, color="k", ls="--", lw=1, label="cone (1.0)")
    ax.axhline(PYRAMID_45_DEG, color="gray", ls=":", lw=1, label="pyramid at 45 deg (0.707)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"$|\lambda_t| / (\mu \lambda_z)$")
    ax.set_ylim(bottom=0.0)
    ax.set_title(f"effective friction, mu = {mu:g}")
    ax.legend(fontsize=7)
    return _save(fig, path)


def heading_figure(traj: Any) -> Figure:
    """System heading psi and path heading atan2(dy, dx) (deg) vs time, with the turn's
    final value, overshoot and initial undershoot marked: turning.trajectory_turn's, the
    numbers of the summary and the report's table, so the figure cannot disagree with them.
    A stitched trajectory's figure spans its turn segment (turning.turn_headings)."""
    t, system, path_h = turning.turn_headings(traj)
    metrics = turning.trajectory_turn(traj)
    fig = _figure(8.0, 3.5)
    ax = fig.add_subplot()
    ax.plot(t, np.rad2deg(system), label=r"system heading $\psi$")
    ax.plot(t, np.rad2deg(path_h), ls="--", label="path heading atan2(dy, dx)")
    ax.axhline(np.rad2deg(metrics.final), color="k", ls=":", lw=1,
               label=f"final heading {np.rad2deg(metrics.final):.1f} deg")
    if metrics.overshoot > 0:
        peak = metrics.final + metrics.direction * metrics.overshoot
        ax.plot(metrics.overshoot_time, np.rad2deg(peak), "v", color="C3",
                label=f"overshoot {np.rad2deg(metrics.overshoot):.1f} deg")
    if metrics.undershoot > 0:
        low = metrics.initial - metrics.direction * metrics.undershoot
        ax.plot(metrics.undershoot_time, np.rad2deg(low), "^", color="C2",
                label=f"initial undershoot {np.rad2deg(metrics.undershoot):.1f} deg")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("heading [deg]")
    ax.legend(fontsize=7)
    return fig


def plot_heading(traj: Any, path: str | Path) -> Path:
    """heading_figure, written to ``path``."""
    return _save(heading_figure(traj), path)


def plot_speed(traj: Any, path: str | Path, *, fit: bool = True,
               v_start: float | None = None) -> Path:
    """Horizontal base speed vs time, with the sliding-mass (bang-coast-bang) fit and R^2."""
    v = speed.trajectory_speed(traj)
    fig = _figure(8.0, 3.5)
    ax = fig.add_subplot()
    ax.plot(traj.t, v, label="base speed |(dx, dy)|")
    if fit:
        model = speed.fit_sliding_mass(traj.t, v, v_start=v_start)
        ax.plot(traj.t, model.predict(traj.t), "k--",
                label=(f"sliding mass: a1 = {model.a_accel:.2f}, a2 = {model.a_decel:.2f} "
                       f"m/s$^2$, R$^2$ = {model.r_squared:.3f}"))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [m/s]")
    ax.legend(fontsize=7)
    return _save(fig, path)


@dataclass(frozen=True)
class SpeedCurve:
    """One line of plot_speed_profiles: times (s), speeds (m/s), its legend and line style."""

    t: np.ndarray
    v: np.ndarray
    label: str
    style: str = "-"


def plot_speed_profiles(panels: Sequence[tuple[str, Sequence[SpeedCurve]]],
                        path: str | Path) -> Path:
    """Horizontal base speed vs time of several trajectories, one panel per (title,
    curves) and one line per curve (Figures 5.6 and 5.7: a speed each, on each surface)."""
    fig = _figure(6.0 * len(panels), 3.6)
    for ax, (title, curves) in zip(fig.subplots(1, len(panels), squeeze=False)[0], panels,
                                   strict=True):
        for curve in curves:
            ax.plot(curve.t, curve.v, lw=1.2, label=curve.label, ls=curve.style)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("speed [m/s]")
        ax.legend(fontsize=7)
    return _save(fig, path)


def plot_phase_portraits(traj: Any, path: str | Path) -> Path:
    """dq_i vs q_i for every coordinate (Figure 5.5), start (o) and end (x) marked; the title
    of each panel gives its phase-curve closure (gait.phase_closure)."""
    n = len(traj.coordinates)
    cols = 4
    rows = int(np.ceil(n / cols))
    fig = _figure(3.0 * cols, 2.6 * rows)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for i, name in enumerate(traj.coordinates):
        ax = axes[i]
        ax.plot(traj.q[:, i], traj.dq[:, i], lw=1)
        ax.plot(traj.q[0, i], traj.dq[0, i], "o", color="C2", ms=4)
        ax.plot(traj.q[-1, i], traj.dq[-1, i], "x", color="C3", ms=6)
        closure = gait.phase_closure(traj.q[:, i], traj.dq[:, i])
        ax.set_title(f"{name} (closure {closure:.2f})", fontsize=8)
        unit = "m" if name in ("x", "y", "z") else "rad"
        ax.set_xlabel(f"{name} [{unit}]", fontsize=7)
        ax.set_ylabel(f"d{name} [{unit}/s]", fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in axes[n:]:
        ax.set_visible(False)
    return _save(fig, path, dpi=90)


def plot_all(traj: Any, robot: Any, directory: str | Path, mu: float | None = None,
             ) -> dict[str, Path]:
    """Every PNG above into ``directory`` (effective friction only if mu is known)."""
    directory = Path(directory)
    out = {
        "foot_contact": plot_foot_contact(traj, robot, directory / "foot_contact.png"),
        "heading": plot_heading(traj, directory / "heading.png"),
        "speed": plot_speed(traj, directory / "speed.png"),
        "phase_portraits": plot_phase_portraits(traj, directory / "phase_portraits.png"),
    }
    try:
        mu = contact.trajectory_mu(traj) if mu is None else mu
    except ValueError:
        return out
    out["effective_friction"] = plot_effective_friction(
        traj, robot, directory / "effective_friction.png", mu)
    return out
