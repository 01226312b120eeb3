"""Animation of the pendulum (GIF), e.g. of a swing-up run (Fig. 9/13)."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from furutalab._validate import real_scalar
from furutalab.errors import ParameterError
from furutalab.plant.params import PendulumParams

if TYPE_CHECKING:
    from furutalab.sim.simulate import SimResult

__all__ = ["animate"]


def _geometry(p: PendulumParams, theta: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """Arm tip and pendulum tip in 3-D [m]: the pendulum swings in the plane normal to the arm."""
    e_arm = np.array([np.cos(theta), np.sin(theta), 0.0])
    e_tan = np.array([-np.sin(theta), np.cos(theta), 0.0])
    pivot = p.R * e_arm
    tip = pivot + 2 * p.l * (np.sin(phi) * e_tan + np.cos(phi) * np.array([0.0, 0.0, 1.0]))
    return pivot, tip


def _geometry_of(result: SimResult) -> PendulumParams:
    """The pendulum geometry stored with a result (a LinearModel run has none)."""
    meta = result.metadata.get("params")
    if not isinstance(meta, dict) or meta.get("linear") or not meta:
        raise ParameterError(
            "this result holds no pendulum parameters (a LinearModel run, or a file from another tool); "
            "pass the geometry: animate(result, path, params=PendulumParams.preset('paper'))"
        )
    return PendulumParams.from_dict(meta)


def animate(
    result: SimResult,
    path: str | Path,
    *,
    params: PendulumParams | None = None,
    fps: float = 20.0,
    speed: float = 1.0,
    dpi: int = 70,
) -> Path:
    """Write a GIF of ``result`` (arm and pendulum in 3-D, with time, mode and torque), atomically.

    Parameters
    ----------
    result : SimResult
        The run (at least 2 samples).
    path : str or pathlib.Path
        Output ``.gif``.
    params : PendulumParams, optional
        Geometry; default: the run's own parameters from its metadata.
    fps : float
        Frames per second of the GIF.
    speed : float
        Playback speed relative to real time.
    dpi : int
        Resolution of the frames [dots per inch].

    Returns
    -------
    pathlib.Path
        The GIF written.

    Raises
    ------
    ParameterError
        If ``path`` does not end in ``.gif``, ``fps`` or ``speed`` is not positive, the result has fewer than
        2 samples, or it holds no geometry and ``params`` is not given.
    """
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if Path(path).suffix.lower() != ".gif":
        raise ParameterError(f"path must end in .gif, got {str(path)!r}")
    f = real_scalar("fps", fps, positive=True)
    sp = real_scalar("speed", speed, positive=True)
    p = params or _geometry_of(result)
    if result.t.size < 2:
        raise ParameterError(f"the result has {result.t.size} sample(s); an animation needs at least 2")
    dt = float(result.t[1] - result.t[0])
    step = max(1, round(sp / (f * dt)))
    frames = np.arange(0, result.t.size, step)
    span = 1.1 * (p.R + 2 * p.l)
    fig = Figure(figsize=(4.2, 4.2))
    FigureCanvasAgg(fig)  # a canvas of its own: the user's pyplot backend is left alone
    ax = fig.add_subplot(projection="3d")
    ax.set_xlim(-span, span)
    ax.set_ylim(-span, span)
    ax.set_zlim(-span, span)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    ax.plot([0, 0], [0, 0], [-span, 0], color="0.4", lw=3)  # motor shaft
    (arm,) = ax.plot([], [], [], color="tab:blue", lw=4)
    (pen,) = ax.plot([], [], [], color="tab:red", lw=3, marker="o", markevery=[1])
    (trace,) = ax.plot([], [], [], color="tab:red", lw=0.6, alpha=0.4)
    text = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=9)
    mode = result.signals.get("mode")
    tips: list[np.ndarray] = []

    def draw(i: int) -> tuple:
        th, ph = result.x[i, 0], result.x[i, 1]
        pivot, tip = _geometry(p, th, ph)
        arm.set_data_3d([0, pivot[0]], [0, pivot[1]], [0, 0])
        pen.set_data_3d([pivot[0], tip[0]], [pivot[1], tip[1]], [pivot[2], tip[2]])
        tips.append(tip)
        tr = np.array(tips[-40:])
        trace.set_data_3d(tr[:, 0], tr[:, 1], tr[:, 2])
        label = "" if mode is None else (" balance" if mode[i] > 0.5 else " swing-up")
        text.set_text(f"t = {result.t[i]:4.2f} s{label}   u = {result.u[i]:+.2f} N m")
        return arm, pen, trace, text

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(suffix=".gif", dir=target.parent, delete=False) as tmp:
        tmp_path = Path(tmp.name)
    try:
        anim.save(tmp_path, writer=PillowWriter(fps=max(1, round(f))), dpi=dpi)
        from furutalab._io import FILE_MODE

        tmp_path.chmod(FILE_MODE)
        tmp_path.replace(target)
    finally:
        tmp_path.unlink(missing_ok=True)
    return target
