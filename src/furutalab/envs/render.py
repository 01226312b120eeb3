"""Frames of the pendulum for ``render_mode="rgb_array"`` (from above and from the side) and a window for
``"human"``; :func:`record` writes an episode as a GIF or MP4."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from furutalab.errors import MissingDependencyError

__all__ = ["draw", "show", "record"]

_WINDOW: dict[str, Any] = {}


def draw(x: np.ndarray, params: Any, size: tuple[int, int] = (480, 240)) -> np.ndarray:
    """An RGB frame of the pendulum: left the view from above, right the view along the arm.

    Parameters
    ----------
    x : array_like
        The state ``[theta, phi, ...]`` [rad] (only the angles are drawn).
    params : PendulumParams
        The plant (its arm length ``R`` and pendulum ``l`` set the drawing).
    size : tuple of int
        The frame's width and height [pixels].

    Returns
    -------
    ndarray, shape (H, W, 3)
        The frame (uint8).

    Examples
    --------
    >>> from furutalab.plant.params import PendulumParams
    >>> draw([0.0, 0.3, 0.0, 0.0], PendulumParams.preset("paper")).shape
    (240, 480, 3)
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    th, ph = float(x[0]), float(x[1])
    R, L = params.R, 2 * params.l
    fig = Figure(figsize=(size[0] / 80, size[1] / 80), dpi=80)
    canvas = FigureCanvasAgg(fig)
    top, side = fig.subplots(1, 2)
    tip = np.array([R * np.cos(th), R * np.sin(th)])
    tang = np.array([-np.sin(th), np.cos(th)])
    bob = tip + L * np.sin(ph) * tang
    top.plot([0, tip[0]], [0, tip[1]], lw=4, color="tab:blue")
    top.plot([tip[0], bob[0]], [tip[1], bob[1]], lw=3, color="tab:red")
    side.plot([-R, R], [0, 0], lw=1, color="0.6")
    side.plot([0, L * np.sin(ph)], [0, L * np.cos(ph)], lw=3, color="tab:red")
    for ax, lim in ((top, R + L), (side, L * 1.1)):
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    top.set_title("above", fontsize=8)
    side.set_title("side", fontsize=8)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


def show(frame: np.ndarray) -> None:
    """Show a frame in a window (matplotlib's interactive backend), replacing the last one.

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3)
        The frame (:func:`draw`).
    """
    import matplotlib.pyplot as plt

    if "im" not in _WINDOW:
        plt.ion()
        fig, ax = plt.subplots()
        ax.axis("off")
        _WINDOW["im"] = ax.imshow(frame)
    else:
        _WINDOW["im"].set_data(frame)
    plt.pause(0.001)


def _ffmpeg() -> str:
    """The ffmpeg binary of imageio-ffmpeg (the ``[gym]`` extra), else one on the PATH."""
    import shutil

    try:
        import imageio_ffmpeg
    except ImportError:
        exe = shutil.which("ffmpeg")
        if exe is None:
            raise MissingDependencyError("MP4 recording needs ffmpeg: pip install 'furutalab[gym]'") from None
        return exe
    return str(imageio_ffmpeg.get_ffmpeg_exe())


def record(env: Any, policy: Any, path: str | Path, *, seed: int = 0, steps: int = 300, fps: float | None = None
           ) -> Path:  # fmt: skip
    """Run a policy on an ``rgb_array`` environment and write its frames as a video.

    The file is written aside and renamed into place.

    Parameters
    ----------
    env : gymnasium.Env
        An environment with ``render_mode="rgb_array"``.
    policy : callable
        ``policy(obs) -> action``.
    path : str or Path
        A ``.gif``, or an ``.mp4`` (ffmpeg from the ``[gym]`` extra's imageio-ffmpeg, else one on the PATH).
    seed : int
        The episode's ``reset(seed=)``.
    steps : int
        At most this many steps (fewer if the episode ends).
    fps : float, optional
        Frames per second; default the env's ``render_fps`` (its agent rate: the video plays in real time).

    Returns
    -------
    Path
        The video written.
    """
    import matplotlib
    from matplotlib.animation import FFMpegWriter, PillowWriter
    from matplotlib.figure import Figure

    p = Path(path)
    rate = float(fps if fps is not None else env.metadata.get("render_fps", 30))
    rc: dict[Any, Any] = {"animation.ffmpeg_path": _ffmpeg()} if p.suffix == ".mp4" else {}
    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(policy(obs))
        frames.append(env.render())
        if term or trunc:
            break
    fig = Figure(figsize=(frames[0].shape[1] / 80, frames[0].shape[0] / 80), dpi=80)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.axis("off")
    im = ax.imshow(frames[0])
    tmp = p.with_name(f".{p.stem}.part{p.suffix}")
    with matplotlib.rc_context(rc):
        writer = FFMpegWriter(fps=rate) if p.suffix == ".mp4" else PillowWriter(fps=rate)  # type: ignore[arg-type]
        with writer.saving(fig, str(tmp), dpi=80):
            for f in frames:
                im.set_data(f)
                writer.grab_frame()
    tmp.replace(p)
    return p
