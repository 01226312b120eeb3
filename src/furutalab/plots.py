"""Figures (matplotlib with the Agg back end; nothing opens a window)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._io import atomic_write
from .metrics import wrap_angle
from .model import PHI, THETA

if TYPE_CHECKING:
    from .simulate import SimResult

__all__ = ["plot_results", "save_figure"]

COLORS = {"lq": "tab:blue", "ofsmc": "tab:orange", "ofsmc_do": "tab:green", "lq_do": "tab:purple"}


def _mpl() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path, *, dpi: int = 120) -> Path:
    """Save ``fig`` atomically (format from the suffix)."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    return atomic_write(path, lambda f: fig.savefig(f, format=fmt, dpi=dpi, bbox_inches="tight"))


def plot_results(
    results: Sequence[SimResult],
    *,
    path: str | Path | None = None,
    title: str | None = None,
    labels: Sequence[str] | None = None,
) -> Any:
    """Pendulum angle, arm angle and torque of one or more runs, on shared time axes."""
    plt = _mpl()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True, constrained_layout=True)
    for i, r in enumerate(results):
        lab = labels[i] if labels else (r.controller + (" (full state)" if r.sensor == "full-state" else ""))
        col = COLORS.get(r.controller)
        axes[0].plot(r.t, wrap_angle(r.x[:, PHI]), color=col, label=lab, lw=1.2)
        axes[1].plot(r.t, r.x[:, THETA], color=col, label=lab, lw=1.2)
        axes[2].plot(r.t, r.u, color=col, label=lab, lw=0.9)
    axes[0].set_ylabel("pendulum φ [rad]")
    axes[1].set_ylabel("arm θ [rad]")
    axes[2].set_ylabel("torque u [N m]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.5)
    axes[0].legend(loc="upper right")
    lim = results[0].metadata.get("scenario", {}).get("torque_limit") if results else None
    if lim:
        for s in (-1, 1):
            axes[2].axhline(s * lim, color="tab:red", lw=0.6, ls="--")
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    _ = np  # keep numpy imported for type checkers
    return fig
