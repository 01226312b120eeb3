"""A figure of a run log."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from furutalab.errors import ParameterError

__all__ = ["plot_log"]


def plot_log(path: str | Path, out: str | Path) -> Path:
    """Angles, commanded and applied torque, and the safety flags and timing of a ``furutalab run`` log."""
    from furutalab.viz.plots import _figure, save_figure

    lines = [ln for ln in Path(path).read_text(encoding="utf-8").splitlines() if ln and not ln.startswith("#")]
    if len(lines) < 2:
        raise ParameterError(f"{str(path)!r} holds no samples")
    head = lines[0].split(",")
    need = ("t", "u", "theta", "phi", "u_cmd", "safety", "compute_us")
    if any(c not in head for c in need):
        raise ParameterError(f"{str(path)!r} is not a furutalab run log (columns {head[:6]}...)")
    a = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    col = {c: a[:, head.index(c)] for c in need}
    fig, ax = _figure(3, 1, (9, 7), sharex=True)
    ax[0].plot(col["t"], col["theta"], label="theta")
    ax[0].plot(col["t"], np.angle(np.exp(1j * col["phi"])), label="phi (wrapped)")
    ax[0].set_ylabel("[rad]")
    ax[1].plot(col["t"], col["u_cmd"], lw=0.6, label="commanded")
    ax[1].plot(col["t"], col["u"], lw=0.8, label="applied")
    ax[1].set_ylabel("torque [N m]")
    ax[2].plot(col["t"], col["compute_us"], lw=0.6, label="compute [us]")
    ax[2].plot(col["t"], 10 * (col["safety"] > 0), lw=0.8, label="safety flag (x10)")
    ax[2].set_xlabel("t [s]")
    for a_ in ax:
        a_.legend(fontsize=8)
        a_.grid(alpha=0.3)
    ax[0].set_title(Path(path).name)
    return save_figure(fig, out)
