"""An animated GIF of a Trajectory: links as 3D segments, the ground, GRF arrows, a camera
that follows the base.

Frames are equally spaced in trajectory time and the state is linearly interpolated between
samples, so the playback speed is uniform even though the nodes' time steps vary. The GIF is
written with matplotlib's PillowWriter (no ffmpeg needed).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.animation import PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from traj_gen.analysis.kinematics import body_weight, skeleton

if TYPE_CHECKING:
    from traj_gen.model.robot import Robot

DEFAULT_MAX_FRAMES = 150  # keeps a GIF small (~1-3 MB) and quick to write (~10 s)
DEFAULT_FPS = 20
DEFAULT_SLOWDOWN = 2.0  # playback is this many times slower than real time
GRF_SCALE = 0.2  # m of arrow per body weight of force
VIEW_HALF_WIDTH = 0.6  # m: the camera frames +-this around the base, horizontally
GROUND_SPACING = 0.2  # m between ground grid lines


def frame_times(t0: float, t1: float, *, max_frames: int = DEFAULT_MAX_FRAMES,
                fps: float = DEFAULT_FPS, slowdown: float = DEFAULT_SLOWDOWN) -> np.ndarray:
    """Equally spaced frame times (s): as many as real-time x slowdown at fps asks for, at
    least 2, at most ``max_frames``."""
    wanted = int(np.ceil((t1 - t0) * slowdown * fps)) + 1
    return np.linspace(t0, t1, int(np.clip(wanted, 2, max_frames)))


def _interp_rows(t: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(at, t, values[:, j]) for j in range(values.shape[1])], axis=1)


def animate(traj: Any, robot: Robot, path: str | Path, *, max_frames: int = DEFAULT_MAX_FRAMES,
            fps: float = DEFAULT_FPS, slowdown: float = DEFAULT_SLOWDOWN,
            dpi: int = 80) -> Path:
    """Write a GIF of ``traj`` to ``path`` and return it.

    ``robot`` is the model (``load_robot``): its link frames place the drawn links. The
    number of frames is len(frame_times(...)); GRF arrows start at each foot and are
    GRF_SCALE m long per body weight.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    times = frame_times(float(traj.t[0]), float(traj.t[-1]), max_frames=max_frames, fps=fps,
                        slowdown=slowdown)
    q = _interp_rows(traj.t, traj.q, times)
    skel = skeleton(robot, q)
    node = np.clip(np.searchsorted(traj.node_times, times, side="right") - 1, 0,
                   traj.n_nodes - 1)
    arrows = traj.grf[node] * (GRF_SCALE / body_weight(robot))  # (frames, F, 3) m
    ix, iy = traj.coordinates.index("x"), traj.coordinates.index("y")
    z_top = max(0.8, float(np.max(skel.segments[..., 2])) + 0.1)

    fig = Figure(figsize=(6.0, 5.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    ax.set_box_aspect((2 * VIEW_HALF_WIDTH, 2 * VIEW_HALF_WIDTH, z_top))
    ax.set_zlim(0.0, z_top)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.grid(False)  # the axes' own grid does not move with the world; the ground grid does
    n_grid = int(2 * VIEW_HALF_WIDTH / GROUND_SPACING) + 2
    grid_x = [ax.plot([], [], [], color="0.55", lw=0.7)[0] for _ in range(n_grid)]
    grid_y = [ax.plot([], [], [], color="0.55", lw=0.7)[0] for _ in range(n_grid)]
    trail = ax.plot([], [], [], color="C7", lw=1, ls="--")[0]
    shadows = [ax.plot([], [], [], color="0.6", lw=2)[0] for _ in skel.names]
    links = [ax.plot([], [], [], lw=3, color=f"C{k % 10}", solid_capstyle="round")[0]
             for k in range(len(skel.names))]
    forces = [ax.plot([], [], [], color="C3", lw=2)[0] for _ in traj.feet]
    feet = ax.plot([], [], [], "ko", ms=4)[0]
    title = ax.set_title("")

    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi):
        for k, tk in enumerate(times):
            cx, cy = q[k, ix], q[k, iy]
            ax.set_xlim(cx - VIEW_HALF_WIDTH, cx + VIEW_HALF_WIDTH)
            ax.set_ylim(cy - VIEW_HALF_WIDTH, cy + VIEW_HALF_WIDTH)
            # Ground lines on a fixed world grid, so the ground visibly slides under a moving
            # robot while the camera keeps it centred.
            gx = GROUND_SPACING * np.ceil((cx - VIEW_HALF_WIDTH) / GROUND_SPACING)
            gy = GROUND_SPACING * np.ceil((cy - VIEW_HALF_WIDTH) / GROUND_SPACING)
            ys = [cy - VIEW_HALF_WIDTH, cy + VIEW_HALF_WIDTH]
            xs = [cx - VIEW_HALF_WIDTH, cx + VIEW_HALF_WIDTH]
            for j, (line_x, line_y) in enumerate(zip(grid_x, grid_y, strict=True)):
                xv, yv = gx + j * GROUND_SPACING, gy + j * GROUND_SPACING
                if xv <= xs[1]:
                    line_x.set_data_3d([xv, xv], ys, [0.0, 0.0])
                else:
                    line_x.set_data_3d([], [], [])
                if yv <= ys[1]:
                    line_y.set_data_3d(xs, [yv, yv], [0.0, 0.0])
                else:
                    line_y.set_data_3d([], [], [])
            trail.set_data_3d(q[: k + 1, ix], q[: k + 1, iy], np.zeros(k + 1))
            for s, (line, shadow) in enumerate(zip(links, shadows, strict=True)):
                a, b = skel.segments[k, s]
                line.set_data_3d([a[0], b[0]], [a[1], b[1]], [a[2], b[2]])
                shadow.set_data_3d([a[0], b[0]], [a[1], b[1]], [0.0, 0.0])
            for f, line in enumerate(forces):
                p, d = skel.feet[k, f], arrows[k, f]
                line.set_data_3d([p[0], p[0] + d[0]], [p[1], p[1] + d[1]], [p[2], p[2] + d[2]])
            feet.set_data_3d(skel.feet[k, :, 0], skel.feet[k, :, 1], skel.feet[k, :, 2])
            title.set_text(f"{traj.robot} {traj.task}   t = {tk:.3f} s   "
                           f"(x{1 / slowdown:.2g} speed; red: GRF)")
            writer.grab_frame()
    return path
